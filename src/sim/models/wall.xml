<!-- wall: a 2-D point agent (blue sphere, radius 5.5 cm) in a 1 m x 1 m arena split by a
     wall at x = 0 with one door (y in [0.12, 0.38]). Slide joints x, y with position
     servos; agent and walls collide (contype/conaffinity bit 2), the floor does not touch
     anything. Top-down "top" camera. -->
<mujoco model="wall">
  <compiler autolimits="true" angle="degree"/>
  <option timestep="0.002" gravity="0 0 0" integrator="Euler">
    <flag warmstart="disable"/>
  </option>
  <visual>
    <global offwidth="256" offheight="256"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
    <quality shadowsize="0" offsamples="0"/>
  </visual>
  <default>
    <geom solref="0.005 1" contype="2" conaffinity="2" condim="1"/>
  </default>
  <asset>
    <material name="table" rgba="0.86 0.84 0.78 1" specular="0" shininess="0"/>
    <material name="agent" rgba="0.10 0.30 0.95 1" specular="0.1" shininess="0.1"/>
    <material name="wall" rgba="0.25 0.25 0.27 1" specular="0" shininess="0"/>
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 2" dir="0.3 0.4 -1" diffuse="0.4 0.4 0.4" specular="0 0 0" castshadow="false"/>
    <geom name="table" type="box" pos="0 0 -0.02" size="0.56 0.56 0.02" material="table" contype="0" conaffinity="0"/>
    <camera name="top" pos="0 0 3" xyaxes="1 0 0 0 1 0" fovy="21"/>
    <geom name="wall_left" type="box" pos="-0.525 0 0.05" size="0.025 0.55 0.05" material="wall"/>
    <geom name="wall_right" type="box" pos="0.525 0 0.05" size="0.025 0.55 0.05" material="wall"/>
    <geom name="wall_bottom" type="box" pos="0 -0.525 0.05" size="0.5 0.025 0.05" material="wall"/>
    <geom name="wall_top" type="box" pos="0 0.525 0.05" size="0.5 0.025 0.05" material="wall"/>
    <geom name="divider_low" type="box" pos="0 -0.19 0.05" size="0.025 0.31 0.05" material="wall"/>
    <geom name="divider_high" type="box" pos="0 0.44 0.05" size="0.025 0.06 0.05" material="wall"/>
    <body name="agent" pos="0 0 0.055">
      <joint name="agent_x" type="slide" axis="1 0 0" damping="16"/>
      <joint name="agent_y" type="slide" axis="0 1 0" damping="16"/>
      <geom name="agent" type="sphere" size="0.055" mass="0.1" material="agent"/>
    </body>
  </worldbody>
  <actuator>
    <position name="agent_x" joint="agent_x" kp="640"/>
    <position name="agent_y" joint="agent_y" kp="640"/>
  </actuator>
</mujoco>
