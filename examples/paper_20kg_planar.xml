<!-- examples/paper_20kg.xml with a planar root instead of a free one: the body slides in x and z and turns
     about y, so the robot cannot leave the x-z plane whatever it does. -->
<mujoco model="paper_20kg_planar">
  <option timestep="2e-4"/>
  <worldbody>
    <body name="base">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_z" type="slide" axis="0 0 1"/>
      <joint name="root_pitch" type="hinge" axis="0 1 0"/>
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
