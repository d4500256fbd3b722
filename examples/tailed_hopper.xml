<!-- A tailed hopper: a 4 kg body, a hip below it carrying a thigh and a prismatic lower leg, and a tail that
     swings about a hinge at the body's rear (as on tailed jumping robots). Three joints below the free root:
     hip (hinge about y), leg (slide along the leg, -z at qpos0), tail (hinge about y). Geoms carry the masses,
     so MuJoCo infers the inertias. -->
<mujoco model="tailed_hopper">
  <compiler angle="radian"/>
  <option timestep="2e-4" gravity="0 0 0"/>
  <worldbody>
    <body name="body">
      <freejoint name="root"/>
      <geom type="box" size="0.12 0.05 0.06" mass="4"/>
      <body name="thigh" pos="0.02 0 -0.06">
        <joint name="hip" type="hinge" axis="0 1 0" range="-0.8 0.8"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.18" size="0.02" mass="0.6"/>
        <body name="shank">
          <joint name="leg" type="slide" axis="0 0 -1" range="0 0.12"/>
          <geom type="capsule" fromto="0 0 -0.12 0 0 -0.3" size="0.015" mass="0.3"/>
        </body>
      </body>
      <body name="tail" pos="-0.12 0 0">
        <joint name="tail" type="hinge" axis="0 1 0" range="-1.5 1.5"/>
        <geom type="capsule" fromto="0 0 0 -0.25 0 0" size="0.008" mass="0.1"/>
        <geom type="sphere" pos="-0.25 0 0" size="0.03" mass="0.4"/>
      </body>
    </body>
  </worldbody>
</mujoco>
