<!--
  Turtlebot3-like differential-drive robot for tentarl (burger class, with the authors' padded
  body box x [-0.2, 0.25], y [-0.2, 0.2]).

  Frames: the body "base" is the robot frame R (x forward, y left, z up, origin on the floor
  under the base centre). The base moves in the plane through three joints (world-frame slides
  along x and y, then a hinge about z); the joints carry no z motion, so gravity does not act.

  Drive: three velocity actuators with a *site* transmission on the site "drive" (at the origin
  of R) act in the body frame: "drive_forward" tracks the commanded linear velocity v,
  "drive_yaw" the commanded yaw rate w, and "drive_lateral" (control held at 0) is the wheels'
  side grip. Their force ranges bound the accelerations; tentarl.sim.robots sets gains and
  force ranges from configs/robot/turtlebot3.yaml (the numbers below are only defaults).

  Sensors are sites (x forward, y left, z up): "lidar" (the LDS-01 of the burger, 0.172 m up)
  and "depth_camera" at (-0.05, 0, 0.18) looking along +x.

  Geom groups: 3 = robot (excluded from the ray-cast sensors). Robot geoms collide with
  obstacles and pedestrians (contype 1) but not with each other (conaffinity 0).
-->
<mujoco model="turtlebot3">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" integrator="implicitfast"/>

  <default>
    <default class="robot">
      <geom contype="1" conaffinity="0" group="3" friction="0.5 0.005 0.0001"/>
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
          <!-- collision body: the padded footprint, 0.01 to 0.20 m high, 1 kg -->
          <geom name="body_box" type="box" pos="0.025 0 0.105" size="0.225 0.2 0.095" mass="1.0"
                rgba="0.2 0.2 0.25 0.35"/>
          <!-- visuals of the real burger (0.138 x 0.178 m plates, wheels, LDS) -->
          <geom class="visual" name="plate" type="box" pos="-0.032 0 0.09" size="0.069 0.089 0.07"
                rgba="0.25 0.25 0.3 1"/>
          <geom class="visual" name="wheel_left" type="cylinder" pos="0 0.08 0.033"
                euler="1.5708 0 0" size="0.033 0.009" rgba="0.1 0.1 0.1 1"/>
          <geom class="visual" name="wheel_right" type="cylinder" pos="0 -0.08 0.033"
                euler="1.5708 0 0" size="0.033 0.009" rgba="0.1 0.1 0.1 1"/>
          <geom class="visual" name="lds" type="cylinder" pos="-0.032 0 0.172" size="0.035 0.0125"
                rgba="0.15 0.15 0.15 1"/>
          <geom class="visual" name="camera_housing" type="box" pos="-0.05 0 0.18"
                size="0.0125 0.045 0.0125" rgba="0.5 0.5 0.55 1"/>
          <site name="drive" pos="0 0 0" size="0.01"/>
          <site name="lidar" pos="-0.032 0 0.172" size="0.01"/>
          <site name="depth_camera" pos="-0.05 0 0.18" size="0.01"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="drive_forward" site="drive" gear="1 0 0 0 0 0" kv="50" forcerange="-2.5 2.5"/>
    <velocity name="drive_lateral" site="drive" gear="0 1 0 0 0 0" kv="50" forcerange="-7.8 7.8"/>
    <velocity name="drive_yaw" site="drive" gear="0 0 0 0 0 1" kv="1.5" forcerange="-0.3 0.3"/>
  </actuator>
</mujoco>
