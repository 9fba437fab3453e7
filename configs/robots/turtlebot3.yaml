# Turtlebot3-like robot (burger class). Sensor numbers: REFERENCE-SETUP "Sensors (Turtlebot3)".
# Mirrored by tentarl.sim.robots.RobotConfig (unknown keys are refused).
name: turtlebot3
asset: turtlebot3          # tentarl/assets/robots/turtlebot3.xml
preset: turtlebot3         # tentarl.primitives.ROBOT_PRESETS: primitives, boxes, footprint
drive:
  max_linear_acceleration: 2.5    # m/s^2 (0 -> 0.5 m/s in 0.2 s)
  max_angular_acceleration: 10.0  # rad/s^2 (-2 -> 2 rad/s in 0.4 s)
  lateral_grip: 0.8               # wheel side-grip friction coefficient
  time_constant: 0.02             # s, velocity tracking below saturation
lidar:
  site: lidar
  num_beams: 360
  fov: 6.283185307179586          # full circle, beam 0 straight ahead, counter-clockwise
  range_min: 0.12
  range_max: 3.5
  noise_std: 0.01
  drop_prob: 0.0
depth_camera:
  site: depth_camera              # (-0.05, 0, 0.18) in R, looking forward
  width: 32                       # modest on purpose: ray cost dominates a step (docs/environment.md)
  height: 24
  h_fov: 1.59
  v_fov: null                     # square pixels: 1.305 rad
  range_min: 0.3
  range_max: 6.0
  floor_z: 0.05                   # points at z <= 0.05 m in R are dropped as floor
  noise_std: 0.0
joints: {}
