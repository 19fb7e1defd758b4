<!-- A 4-DoF arm in MuJoCo's MJCF, for tests/test_arms.py: Drake parses
     MJCF, and an arm may come as one. Two joints have <motor> actuators,
     two have none (the station adds them); the fingertip site is the end
     effector. Capsule links, inertias from the geometry. -->
<mujoco model="mjcf_arm">
  <compiler angle="radian"/>
  <worldbody>
    <body name="base" pos="0 0 0">
      <geom type="cylinder" size="0.05 0.03" pos="0 0 0.03"/>
      <body name="link1" pos="0 0 0.06">
        <joint name="yaw" type="hinge" axis="0 0 1" range="-3 3" damping="1"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.03"/>
        <body name="link2" pos="0 0 0.2">
          <joint name="shoulder" type="hinge" axis="0 1 0" range="-2 2" damping="1"/>
          <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.025"/>
          <body name="link3" pos="0.3 0 0">
            <joint name="elbow" type="hinge" axis="0 1 0" range="-2.5 2.5" damping="1"/>
            <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.02"/>
            <body name="link4" pos="0.25 0 0">
              <joint name="wrist" type="hinge" axis="0 1 0" range="-2 2" damping="1"/>
              <geom type="capsule" fromto="0 0 0 0.08 0 0" size="0.015"/>
              <site name="tip" pos="0.1 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="yaw_motor" joint="yaw" ctrlrange="-50 50"/>
    <motor name="shoulder_motor" joint="shoulder" ctrlrange="-80 80"/>
  </actuator>
</mujoco>
