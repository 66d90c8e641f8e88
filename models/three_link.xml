<!--
  A planar three-link arm in the horizontal plane (all hinges about the world z axis),
  redundant for a 2D position task: links 0.4, 0.35 and 0.25 m. The hinges have
  joint limits (range, enforced by MuJoCo as constraints); the wrist's is narrow, so a
  redundancy resolution that ignores it runs into it on the paper's path
  (scenarios/three_link_redundant.yaml avoids it in the null space).
  Velocity servos as in two_link.xml.
-->
<mujoco model="three_link">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast">
    <flag contact="disable"/>
  </option>

  <default>
    <joint type="hinge" axis="0 0 1" armature="0.001" damping="0"/>
    <geom type="capsule" contype="0" conaffinity="0"/>
  </default>

  <worldbody>
    <light pos="0 0 2" dir="0 0 -1"/>
    <geom name="base" type="cylinder" pos="0 0 -0.04" size="0.06 0.04" rgba="0.3 0.3 0.35 1" mass="5"/>
    <body name="link1">
      <joint name="shoulder" range="-1.2 1.2"/>
      <geom name="link1" fromto="0 0 0 0.4 0 0" size="0.03" mass="1.0" rgba="0.2 0.45 0.8 1"/>
      <body name="link2" pos="0.4 0 0">
        <joint name="elbow" range="0 2.4"/>
        <geom name="link2" fromto="0 0 0 0.35 0 0" size="0.025" mass="0.7" rgba="0.95 0.6 0.15 1"/>
        <body name="link3" pos="0.35 0 0">
          <joint name="wrist" range="0.85 1.25"/>
          <geom name="link3" fromto="0 0 0 0.25 0 0" size="0.02" mass="0.4" rgba="0.3 0.7 0.4 1"/>
          <site name="end_effector" pos="0.25 0 0" size="0.015" rgba="0.9 0.1 0.1 1"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="shoulder_servo" joint="shoulder" kv="2000"/>
    <velocity name="elbow_servo" joint="elbow" kv="1000"/>
    <velocity name="wrist_servo" joint="wrist" kv="400"/>
  </actuator>
</mujoco>
