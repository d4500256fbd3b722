<!-- A leg with a knee: a 6 kg body, a hip hinge carrying a thigh, and a knee hinge at the thigh's end carrying
     the shank and foot (nearly every modern leg). Two hinges about y below the free root, both limited. -->
<mujoco model="knee_leg">
  <compiler angle="radian"/>
  <option timestep="2e-4" gravity="0 0 0"/>
  <worldbody>
    <body name="body">
      <freejoint name="root"/>
      <geom type="box" size="0.15 0.08 0.06" mass="6"/>
      <body name="thigh" pos="0 0 -0.06">
        <joint name="hip" type="hinge" axis="0 1 0" range="-1.2 1.2"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.22" size="0.025" mass="1.0"/>
        <body name="shank" pos="0 0 -0.22">
          <joint name="knee" type="hinge" axis="0 1 0" range="-2.2 0"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.22" size="0.018" mass="0.5"/>
          <geom type="sphere" pos="0 0 -0.22" size="0.025" mass="0.2"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
