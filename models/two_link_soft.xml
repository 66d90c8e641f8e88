<!--
  The paper's two-link arm (see two_link.xml: same links, masses and joints) with
  soft velocity servos: kv = 3 and 0.9 N m s/rad, about 700 times softer than
  two_link.xml, so each joint lags its command by a time constant I/kv of roughly
  0.1 s. The kinematic controller assumes q_dot = u; this lag pushes the tracking
  error out of the prescribed envelope within the first second of the paper's path
  (scenarios/soft_servo.yaml).
-->
<mujoco model="two_link_soft">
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
    <velocity name="shoulder_servo" joint="shoulder" kv="3"/>
    <velocity name="elbow_servo" joint="elbow" kv="0.9"/>
  </actuator>
</mujoco>
