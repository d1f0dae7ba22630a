<!-- reach: a point end-effector (blue sphere) moved by bounded 3-D delta-position
     actions above a light table. Three slide joints driven by stiff, critically damped
     position servos: the effector follows its commanded position within one control step.
     No gravity (the effector floats). Its drop shadow on the table is drawn by the renderer
     (visual only) so that height is visible in the oblique "top" camera. -->
<mujoco model="reach">
  <compiler autolimits="true" angle="degree"/>
  <option timestep="0.002" gravity="0 0 0" integrator="Euler">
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
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 2" dir="0.3 0.4 -1" diffuse="0.4 0.4 0.4" specular="0 0 0" castshadow="false"/>
    <geom name="table" type="box" pos="0 0.1 -0.02" size="0.6 0.6 0.02" material="table" contype="0" conaffinity="0"/>
    <camera name="top" pos="0 -0.842 1.288" xyaxes="1 0 0 0 0.8192 0.5736" fovy="24"/>
    <body name="effector" pos="0 0 0">
      <joint name="ee_x" type="slide" axis="1 0 0" damping="16"/>
      <joint name="ee_y" type="slide" axis="0 1 0" damping="16"/>
      <joint name="ee_z" type="slide" axis="0 0 1" damping="16"/>
      <geom name="effector" type="sphere" size="0.035" mass="0.1" material="effector" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <actuator>
    <position name="ee_x" joint="ee_x" kp="640"/>
    <position name="ee_y" joint="ee_y" kp="640"/>
    <position name="ee_z" joint="ee_z" kp="640"/>
  </actuator>
</mujoco>
