<mujoco model="two_screw_craft">
  <option timestep="0.0005" gravity="0 0 -9.81"/>
  <worldbody>
    <body name="chassis" pos="0 0 0.1">
      <freejoint/>
      <geom type="box" size="0.1 0.05 0.02" mass="1.5"/>
      <body name="screw_left" pos="0 0.06 -0.03">
        <joint name="spin_left" type="hinge" axis="1 0 0"/>
        <geom type="cylinder" size="0.02 0.08" euler="0 90 0" mass="0.2"/>
      </body>
      <body name="screw_right" pos="0 -0.06 -0.03">
        <joint name="spin_right" type="hinge" axis="1 0 0"/>
        <geom type="cylinder" size="0.02 0.08" euler="0 90 0" mass="0.2"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity joint="spin_left" kv="5"/>
    <velocity joint="spin_right" kv="5"/>
  </actuator>
</mujoco>
