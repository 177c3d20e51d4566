<!-- UR3 built from its standard DH table (see dmsnn/robots/ur3.py):
     body link{i} sits at frame {i-1} and turns about its z axis (joint j{i});
     link{i+1} is placed at (a_i, 0, d_i) and rotated by Rx(alpha_i).
     Joints are driven by velocity servos; gravity is compensated on every link (the
     real UR3 controller tracks joint-velocity commands), contacts are off. The camera world
     (dmsnn/worlds/camera/rendered_arm.py) adds the tracked marker at the tool point, flange + robot.tool_offset_m. -->
<mujoco model="ur3">
  <compiler angle="radian"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <visual>
    <quality offsamples="0" shadowsize="0"/>
    <global offwidth="1280" offheight="960"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>
  <default>
    <joint damping="0.5" armature="0.05" range="-6.2832 6.2832" limited="true"/>
    <geom contype="0" conaffinity="0" rgba="0.7 0.72 0.75 1"/>
    <velocity kv="200" ctrlrange="-3.14 3.14" ctrllimited="true"/>
  </default>
  <worldbody>
    <light pos="0.5 -1.5 2.5" dir="-0.2 0.5 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="3 3 0.01" pos="0 0 -0.8" rgba="0.35 0.35 0.4 1"/>
    <geom name="pedestal" type="cylinder" size="0.07 0.4" pos="0 0 -0.4" rgba="0.25 0.25 0.28 1"/>
    <body name="link1" pos="0 0 0" gravcomp="1">
      <joint name="j1" axis="0 0 1"/>
      <inertial pos="0 0 0.07" mass="2.0" diaginertia="0.005 0.005 0.004"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.1519" size="0.045"/>
      <body name="link2" pos="0 0 0.1519" quat="0.70710678 0.70710678 0 0" gravcomp="1">
        <joint name="j2" axis="0 0 1"/>
        <inertial pos="-0.12 0 0.1" mass="3.42" diaginertia="0.003 0.02 0.02"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.12" size="0.045"/>
        <geom type="capsule" fromto="0 0 0.12 -0.24365 0 0.12" size="0.04"/>
        <body name="link3" pos="-0.24365 0 0" gravcomp="1">
          <joint name="j3" axis="0 0 1"/>
          <inertial pos="-0.1 0 0.03" mass="1.26" diaginertia="0.002 0.008 0.008"/>
          <geom type="capsule" fromto="0 0 0.03 -0.21325 0 0.03" size="0.035"/>
          <body name="link4" pos="-0.21325 0 0" gravcomp="1">
            <joint name="j4" axis="0 0 1"/>
            <inertial pos="0 0 0.08" mass="0.8" diaginertia="0.001 0.001 0.001"/>
            <geom type="capsule" fromto="0 0 0.03 0 0 0.11235" size="0.032"/>
            <body name="link5" pos="0 0 0.11235" quat="0.70710678 0.70710678 0 0" gravcomp="1">
              <joint name="j5" axis="0 0 1"/>
              <inertial pos="0 0 0.05" mass="0.8" diaginertia="0.001 0.001 0.001"/>
              <geom type="capsule" fromto="0 0 0 0 0 0.06" size="0.032"/>
              <body name="link6" pos="0 0 0.08535" quat="0.70710678 -0.70710678 0 0" gravcomp="1">
                <joint name="j6" axis="0 0 1"/>
                <inertial pos="0 0 0.06" mass="0.35" diaginertia="0.0002 0.0002 0.0002"/>
                <geom type="cylinder" fromto="0 0 0 0 0 0.07" size="0.03"/>
                <site name="flange" pos="0 0 0.0819" size="0.005"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="v1" joint="j1"/>
    <velocity name="v2" joint="j2"/>
    <velocity name="v3" joint="j3"/>
    <velocity name="v4" joint="j4"/>
    <velocity name="v5" joint="j5"/>
    <velocity name="v6" joint="j6"/>
  </actuator>
</mujoco>
