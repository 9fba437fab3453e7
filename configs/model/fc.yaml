# Two fully connected layers [400, 300] (ReLU) for policy and value (REFERENCE-SETUP).
kind: fc
hidden: [400, 300]
activation: relu
