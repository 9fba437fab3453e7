# Stretch-like robot (Hello Robot Stretch class): low base LiDAR, depth camera on a pan-tilt head.
# Mirrored by tentarl.sim.robots.RobotConfig (unknown keys are refused).
name: stretch
asset: stretch             # tentarl/assets/robots/stretch.xml
preset: stretch            # tentarl.primitives.ROBOT_PRESETS
drive:
  max_linear_acceleration: 1.0    # m/s^2
  max_angular_acceleration: 4.0   # rad/s^2
  lateral_grip: 0.8
  time_constant: 0.05
lidar:
  site: lidar                     # 0.19 m up on the base
  num_beams: 360
  fov: 6.283185307179586
  range_min: 0.15
  range_max: 6.0
  noise_std: 0.01
  drop_prob: 0.0
depth_camera:
  site: depth_camera              # on the head's tilt link, about 1.34 m up
  width: 32
  height: 24
  h_fov: 1.01                     # a D435 mounted portrait, as on Stretch: 58 deg across
  v_fov: 1.52                     # 87 deg high
  range_min: 0.3
  range_max: 6.0
  floor_z: 0.05
  noise_std: 0.0
joints:
  head_pan: 0.0                   # rad, about z
  head_tilt: 0.6                  # rad, positive looks down
