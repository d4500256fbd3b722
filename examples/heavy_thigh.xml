<!-- A robot as built: a 30 kg body (8 kg m^2 about y), the hip 0.15 m below and 0.05 m behind its centre of
     mass, a 4 kg thigh (0.08 kg m^2 about its own centre of mass, 0.2 m down the leg and 0.01 m off it) and a
     3 kg lower leg (0.02 kg m^2) whose centre of mass is on the leg axis 0.45 m from the hip at l = 0.
     The leg points down (-z) at psi = 0, so "along" is -z and "across" is -x: Robot.from_mjcf reads
     hip = (0.15, 0.05), thigh_com = (0.2, 0.01), upper_leg = 0.45. The hip turns within +-1 rad. -->
<mujoco model="heavy_thigh">
  <compiler angle="radian"/>
  <option timestep="2e-4"/>
  <worldbody>
    <body name="base">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="30" diaginertia="6 8 5"/>
      <body name="thigh" pos="-0.05 0 -0.15">
        <joint name="hip" type="hinge" axis="0 1 0" range="-1 1"/>
        <inertial pos="-0.01 0 -0.2" mass="4" diaginertia="0.08 0.08 0.02"/>
        <body name="shank">
          <joint name="leg" type="slide" axis="0 0 -1" range="0 0.5"/>
          <inertial pos="0 0 -0.45" mass="3" diaginertia="0.02 0.02 0.004"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
