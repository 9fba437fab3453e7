# The held-out family: 20 generated `patrol` worlds at test seeds 1,000,000 .. 1,000,019
# (bunches of walkers pacing lines across the route, as M5's six agents do). The `worlds`
# training protocol never draws this family, so the suite measures a policy on a kind of
# world it did not train on. World k has difficulty difficulties[k % 4]; 5 episodes per world.
name: patrol
description: 20 test worlds of the held-out patrol family (walkers pacing lines across the route, as in M5).
episodes: 5
worlds:
  families: [patrol]
  first_seed: 1000000
  seeds: 20
  difficulties: [0.25, 0.5, 0.75, 1.0]
