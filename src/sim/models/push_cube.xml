<!-- push_cube: the point end-effector (blue sphere, 3 cm radius) moves in a plane just
     above the table (slide joints x, y; position servos) and pushes a red 7 cm cube
     (free joint, 0.1 kg, friction 0.5 with the table plane) by physically simulated contact.
     Effector-cube contact is frictionless (effector priority). No goal marker: a goal image
     is the scene in the goal state. Straight-down "top" camera. -->
<mujoco model="push_cube">
  <compiler autolimits="true" angle="degree"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="Euler">
    <flag warmstart="disable"/>
  </option>
  <visual>
    <global offwidth="256" offheight="256"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
    <quality shadowsize="0" offsamples="0"/>
  </visual>
  <asset>
    <material name="table" rgba="0.86 0.84 0.78 1" specular="0" shininess="0"/>
    <material name="effector" rgba="0.10 0.30 0.95 1" specular="0.1" shininess="0.1"/>
    <material name="cube" rgba="0.90 0.12 0.10 1" specular="0.1" shininess="0.1"/>
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 2" dir="0.3 0.4 -1" diffuse="0.4 0.4 0.4" specular="0 0 0" castshadow="false"/>
    <geom name="table" type="plane" pos="0 0 0" size="0.4 0.4 0.02" material="table" friction="0.5 0.005 0.0001"/>
    <camera name="top" pos="0 0 1.25" xyaxes="1 0 0 0 1 0" fovy="29"/>
    <body name="effector" pos="0 0 0.035">
      <joint name="ee_x" type="slide" axis="1 0 0" damping="16"/>
      <joint name="ee_y" type="slide" axis="0 1 0" damping="16"/>
      <geom name="effector" type="sphere" size="0.03" mass="0.1" material="effector" contype="2" conaffinity="2" condim="1" priority="1" solref="0.005 1"/>
    </body>
    <body name="cube" pos="0 0 0.035">
      <freejoint name="cube"/>
      <geom name="cube" type="box" size="0.035 0.035 0.035" mass="0.1" material="cube" contype="3" conaffinity="3" friction="0.5 0.005 0.0001"/>
    </body>
  </worldbody>
  <actuator>
    <position name="ee_x" joint="ee_x" kp="640"/>
    <position name="ee_y" joint="ee_y" kp="640"/>
  </actuator>
</mujoco>
