<!--
  Stretch-like robot for tentarl (Hello Robot Stretch class: a 0.34 x 0.33 m base, a mast and a
  pan-tilt head carrying a depth camera about 1.3 m up).

  Frames: the body "base" is the robot frame R (x forward, y left, z up, origin on the floor
  under the drive axle). The base moves in the plane (slides along world x and y, hinge about z).
  The head has two real hinge joints, "head_pan" (about z) and "head_tilt" (about y, positive
  looks down), held by position actuators at the targets of configs/robot/stretch.yaml.

  Drive: velocity actuators with a site transmission on "drive" (body frame): "drive_forward"
  (v), "drive_yaw" (w), "drive_lateral" (side grip, control 0). tentarl.sim.robots sets gains and
  force ranges (the acceleration limits) from the config.

  Sensors are sites (x forward, y left, z up): "lidar" low on the base (0.19 m up) and
  "depth_camera" on the tilt link of the head.

  Geom groups: 3 = robot (excluded from the ray-cast sensors); robot geoms collide with the world
  (contype 1) but not with each other (conaffinity 0).
-->
<mujoco model="stretch">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" integrator="implicitfast"/>

  <default>
    <default class="robot">
      <geom contype="1" conaffinity="0" group="3" friction="0.5 0.005 0.0001"/>
      <joint damping="0"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" mass="0" group="3"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="planar_x" childclass="robot">
      <inertial pos="0 0 0" mass="0.001" diaginertia="1e-6 1e-6 1e-6"/>
      <joint name="slide_x" type="slide" axis="1 0 0"/>
      <body name="planar_y">
        <inertial pos="0 0 0" mass="0.001" diaginertia="1e-6 1e-6 1e-6"/>
        <joint name="slide_y" type="slide" axis="0 1 0"/>
        <body name="base">
          <joint name="yaw" type="hinge" axis="0 0 1"/>
          <!-- base: x [-0.25, 0.09], y [-0.165, 0.165], 0.01 to 0.19 m high, 18 kg -->
          <geom name="base_box" type="box" pos="-0.08 0 0.10" size="0.17 0.165 0.09" mass="18"
                rgba="0.15 0.15 0.15 0.6"/>
          <!-- mast: 1.1 m column at the back left of the base, 3 kg -->
          <geom name="mast" type="box" pos="-0.07 0.12 0.74" size="0.045 0.035 0.55" mass="3"
                rgba="0.6 0.6 0.65 1"/>
          <geom class="visual" name="lidar_housing" type="cylinder" pos="-0.0 0 0.19"
                size="0.035 0.015" rgba="0.1 0.1 0.1 1"/>
          <site name="drive" pos="0 0 0" size="0.01"/>
          <site name="lidar" pos="0.0 0 0.19" size="0.01"/>
          <body name="head_pan_link" pos="-0.03 0.1 1.29">
            <joint name="head_pan" type="hinge" axis="0 0 1" range="-3.9 1.5" damping="0.2"
                   armature="0.01"/>
            <geom name="head_neck" type="box" pos="0 0 0.02" size="0.03 0.03 0.02" mass="0.3"
                  rgba="0.2 0.2 0.2 1"/>
            <body name="head_tilt_link" pos="0.01 0 0.04">
              <joint name="head_tilt" type="hinge" axis="0 1 0" range="-0.5 1.6" damping="0.2"
                     armature="0.01"/>
              <geom name="head" type="box" pos="0.02 0 0.01" size="0.025 0.09 0.02" mass="0.4"
                    rgba="0.3 0.3 0.35 1"/>
              <site name="depth_camera" pos="0.045 0 0.01" size="0.01"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="drive_forward" site="drive" gear="1 0 0 0 0 0" kv="1000" forcerange="-21 21"/>
    <velocity name="drive_lateral" site="drive" gear="0 1 0 0 0 0" kv="1000" forcerange="-160 160"/>
    <velocity name="drive_yaw" site="drive" gear="0 0 0 0 0 1" kv="50" forcerange="-6 6"/>
    <position name="head_pan" joint="head_pan" kp="20" kv="1" ctrlrange="-3.9 1.5"/>
    <position name="head_tilt" joint="head_tilt" kp="20" kv="1" ctrlrange="-0.5 1.6"/>
  </actuator>
</mujoco>
