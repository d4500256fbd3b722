<!-- A sagittal quadruped: a 10 kg torso with a front and a rear leg (the two legs of each pair swung
     together, one leg each in the plane), each with a hip and a knee hinge about y: four joints below the free
     root, pitching the torso in flight. -->
<mujoco model="quadruped">
  <compiler angle="radian"/>
  <option timestep="2e-4" gravity="0 0 0"/>
  <worldbody>
    <body name="torso">
      <freejoint name="root"/>
      <geom type="box" size="0.25 0.1 0.05" mass="10"/>
      <body name="front_thigh" pos="0.22 0 -0.05">
        <joint name="front_hip" type="hinge" axis="0 1 0" range="-1.0 1.0"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.025" mass="1.2"/>
        <body name="front_shank" pos="0 0 -0.2">
          <joint name="front_knee" type="hinge" axis="0 1 0" range="-2.4 0"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.015" mass="0.4"/>
        </body>
      </body>
      <body name="rear_thigh" pos="-0.22 0 -0.05">
        <joint name="rear_hip" type="hinge" axis="0 1 0" range="-1.0 1.0"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.025" mass="1.2"/>
        <body name="rear_shank" pos="0 0 -0.2">
          <joint name="rear_knee" type="hinge" axis="0 1 0" range="0 2.4"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.2" size="0.015" mass="0.4"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
