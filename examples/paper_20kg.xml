<!-- The paper's robot (Sec. 5: I = 16.66 kg m^2, m = 10 kg, d = 0.5 m) with a real body of 20 kg, free in flight.
     The foot is a point-like 10 kg mass on the leg axis at d + l below the hip; the hip is at the body's centre
     of mass. MuJoCo refuses a massless body with a joint, so the thigh weighs 1e-9 kg (inertia 1e-12 kg m^2) and
     the foot's inertia is 1e-9 kg m^2: both are read back as they are, and change no digit that matters.
     The plane of motion is x-z; the body turns about +y. The leg points down (-z) at psi = 0.
     Robot.from_mjcf("examples/paper_20kg.xml") -->
<mujoco model="paper_20kg">
  <option timestep="2e-4"/>
  <worldbody>
    <body name="base">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="20" diaginertia="16.66 16.66 16.66"/>
      <body name="thigh">
        <joint name="hip" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
        <body name="foot">
          <joint name="leg" type="slide" axis="0 0 -1" range="0 0.5"/>
          <inertial pos="0 0 -0.5" mass="10" diaginertia="1e-9 1e-9 1e-9"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
