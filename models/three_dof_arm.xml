<!--
  A spatial three-joint arm for kinematics: mjcf (ppc_mujoco/chain.py reads its
  structure from this file): a turret turning about the vertical (base_yaw), a
  shoulder and an elbow pitching about the turret's horizontal y axis. Shoulder 0.3 m
  above the base, upper arm 0.5 m, forearm 0.4 m to the end-effector site; at q = 0
  the arm points along +x.

  The controller estimates L2 = 0.5 m and L3 = 0.4 m; the shoulder height h1 = 0.3 m
  lies along the base_yaw axis, cannot affect the Jacobian and is reported as
  unidentifiable. Gravity acts on the pitch joints: the velocity servos (kv in
  N m s/rad) hold the commanded velocity against it with a small lag that the
  outer loop corrects.
-->
<mujoco model="three_dof_arm">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <default>
    <joint type="hinge" armature="0.002" damping="0"/>
    <geom type="capsule" contype="0" conaffinity="0"/>
  </default>

  <worldbody>
    <light pos="0 0 2.5" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="1 1 0.01" rgba="0.85 0.85 0.85 1"/>
    <body name="turret" pos="0 0 0">
      <joint name="base_yaw" axis="0 0 1"/>
      <geom name="column" type="cylinder" fromto="0 0 0 0 0 0.3" size="0.05" mass="3" rgba="0.3 0.3 0.35 1"/>
      <body name="upper_arm" pos="0 0 0.3">
        <joint name="shoulder" axis="0 1 0"/>
        <geom name="upper_arm" fromto="0 0 0 0.5 0 0" size="0.03" mass="1.0" rgba="0.2 0.45 0.8 1"/>
        <body name="forearm" pos="0.5 0 0">
          <joint name="elbow" axis="0 1 0"/>
          <geom name="forearm" fromto="0 0 0 0.4 0 0" size="0.022" mass="0.5" rgba="0.95 0.6 0.15 1"/>
          <site name="end_effector" pos="0.4 0 0" size="0.015" rgba="0.9 0.1 0.1 1"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="base_yaw_servo" joint="base_yaw" kv="3000"/>
    <velocity name="shoulder_servo" joint="shoulder" kv="3000"/>
    <velocity name="elbow_servo" joint="elbow" kv="1000"/>
  </actuator>
</mujoco>
