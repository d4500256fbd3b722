<!-- A diver-like chain of three links on a planar root: the torso (the base), the arms on a shoulder hinge at
     its top and the legs on a hip hinge at its bottom, swung to turn the body in the air. -->
<mujoco model="diver">
  <compiler angle="radian"/>
  <option timestep="2e-4" gravity="0 0 0"/>
  <worldbody>
    <body name="torso">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_z" type="slide" axis="0 0 1"/>
      <joint name="root_pitch" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 -0.3 0 0 0.3" size="0.12" mass="35"/>
      <body name="arms" pos="0 0 0.3">
        <joint name="shoulder" type="hinge" axis="0 -1 0" range="-3.0 0.3"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.6" size="0.05" mass="8"/>
      </body>
      <body name="legs" pos="0 0 -0.3">
        <joint name="hip" type="hinge" axis="0 1 0" range="-2.5 0.5"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.9" size="0.08" mass="25"/>
      </body>
    </body>
  </worldbody>
</mujoco>
