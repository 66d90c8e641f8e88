<!--
  Planar two-link arm of the paper (Razmgiri, Selim, Tatlicioglu), moving in the
  horizontal plane: both hinges turn about the world z axis, so gravity does no
  work on the joints. Link lengths 0.6 m and 0.4 m (shoulder at the origin, elbow
  at 0.6 m along link 1, end-effector site 0.4 m along link 2), so that at q = 0
  the arm lies along +x and the site is at f(q) of eq. 23.

  Each joint is driven by a velocity servo: force = kv (ctrl - qvel). kv (2000 and
  600 N m s/rad, time constants I/kv of about 0.25 and 0.05 ms) is chosen
  with the implicit-fast integrator so that the joint follows the command within a
  few milliseconds (time constant I/kv); see the README for the measured gap
  between this physics run and the ideal kinematic run.
-->
<mujoco model="two_link">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast">
    <flag contact="disable"/>
  </option>

  <default>
    <joint type="hinge" axis="0 0 1" armature="0.001" damping="0"/>
    <geom type="capsule" contype="0" conaffinity="0"/>
  </default>

  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>

  <worldbody>
    <light pos="0 0 2" dir="0 0 -1"/>
    <geom name="base" type="cylinder" pos="0 0 -0.04" size="0.06 0.04" rgba="0.3 0.3 0.35 1" mass="5"/>
    <body name="link1" pos="0 0 0">
      <joint name="shoulder"/>
      <!-- aluminium tube, 1.2 kg -->
      <geom name="link1" fromto="0 0 0 0.6 0 0" size="0.03" mass="1.2" rgba="0.2 0.45 0.8 1"/>
      <body name="link2" pos="0.6 0 0">
        <joint name="elbow"/>
        <geom name="link2" fromto="0 0 0 0.4 0 0" size="0.022" mass="0.6" rgba="0.95 0.6 0.15 1"/>
        <site name="end_effector" pos="0.4 0 0" size="0.015" rgba="0.9 0.1 0.1 1"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="shoulder_servo" joint="shoulder" kv="2000"/>
    <velocity name="elbow_servo" joint="elbow" kv="600"/>
  </actuator>
</mujoco>
