<!-- A planar hopper on a floor, gravity on: a 10 kg body (0.4 kg m^2 about y) on a planar root (slide x,
     slide z, hinge y), a hip at the body's centre of mass carrying a 1 kg thigh and a 1 kg lower leg that slides
     along the leg (-z at qpos0). The slide is the leg's spring: 6000 N/m about a rest length of l = 0.15 m
     (springref), so the leg is a pogo stick that a motor in parallel can push (stance) or drive (flight).
     Only the foot, a sphere of 3 cm at 0.4 + l m from the hip, touches the floor.
     Robot.from_mjcf reads its flight phase: upper_leg = 0.4, hip within +-1 rad, leg within [0, 0.25] m. -->
<mujoco model="hopper">
  <compiler angle="radian"/>
  <option timestep="2.5e-4"/>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.4 0.5 0.7 1"/>
  </default>
  <worldbody>
    <light pos="0 -2 3" dir="0 1 -1"/>
    <geom name="floor" type="plane" size="20 2 0.1" contype="1" conaffinity="1" friction="1.5 0.005 0.0001"
          rgba="0.85 0.85 0.8 1"/>
    <body name="body" pos="0 0 0.6">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_z" type="slide" axis="0 0 1"/>
      <joint name="root_pitch" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="10" diaginertia="0.4 0.4 0.4"/>
      <geom type="box" size="0.2 0.06 0.06"/>
      <body name="thigh">
        <joint name="hip" type="hinge" axis="0 1 0" range="-1 1"/>
        <inertial pos="0 0 -0.15" mass="1" diaginertia="0.01 0.01 0.001"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.025"/>
        <body name="shank">
          <joint name="leg" type="slide" axis="0 0 -1" range="0 0.15" stiffness="6000" springref="0.15" solreflimit="0.004 1"
                 damping="5"/>
          <inertial pos="0 0 -0.4" mass="1" diaginertia="0.005 0.005 0.0005"/>
          <geom type="capsule" fromto="0 0 -0.15 0 0 -0.4" size="0.015"/>
          <geom name="foot" type="sphere" pos="0 0 -0.4" size="0.03" contype="1" conaffinity="1"
                rgba="0.2 0.2 0.2 1"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="hip" joint="hip"/>
    <motor name="leg" joint="leg"/>
  </actuator>
</mujoco>
