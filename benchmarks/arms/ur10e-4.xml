<!-- A 4-joint arm written from Universal Robots' published standard DH table for the UR10e (its joints 1-4:
     d1 = 0.1807, a2 = -0.6127, a3 = -0.57155, d4 = 0.17415, alpha = 90, 0, 0, 90 deg), the tool point at the
     wrist-2 centre (d5 = 0.11985 along wrist 1's axis). Body link{i} sits at frame {i-1} and turns about its z
     axis (joint j{i}); link{i+1} is placed at (a_i, 0, d_i) and rotated by Rx(alpha_i). No arm dmsnn was tuned
     on: the held-out arm of the "auto" layout's measurement (docs/layouts.md). Capsules stand in for the links,
     masses are rough. -->
<mujoco model="ur10e-4">
  <compiler angle="radian"/>
  <default>
    <joint damping="0.5" armature="0.05" range="-6.2832 6.2832" limited="true"/>
    <geom contype="0" conaffinity="0" rgba="0.7 0.72 0.75 1"/>
  </default>
  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint name="j1" axis="0 0 1"/>
      <inertial pos="0 0 0.09" mass="7.4" diaginertia="0.03 0.03 0.02"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.1807" size="0.075"/>
      <body name="link2" pos="0 0 0.1807" quat="0.70710678 0.70710678 0 0">
        <joint name="j2" axis="0 0 1"/>
        <inertial pos="-0.3 0 0.17" mass="12.7" diaginertia="0.04 0.4 0.4"/>
        <geom type="capsule" fromto="0 0 0 -0.6127 0 0" size="0.07"/>
        <body name="link3" pos="-0.6127 0 0">
          <joint name="j3" axis="0 0 1" range="-3.1416 3.1416"/>
          <inertial pos="-0.28 0 0.05" mass="4.3" diaginertia="0.01 0.12 0.12"/>
          <geom type="capsule" fromto="0 0 0 -0.57155 0 0" size="0.055"/>
          <body name="link4" pos="-0.57155 0 0">
            <joint name="j4" axis="0 0 1"/>
            <inertial pos="0 0 0.1" mass="2.0" diaginertia="0.004 0.004 0.004"/>
            <geom type="capsule" fromto="0 0 0 0 0 0.17415" size="0.045"/>
            <body name="link5" pos="0 0 0.17415" quat="0.70710678 0.70710678 0 0">
              <inertial pos="0 0 0.06" mass="2.0" diaginertia="0.004 0.004 0.004"/>
              <geom type="capsule" fromto="0 0 0 0 0 0.11985" size="0.045"/>
              <site name="tool" pos="0 0 0.11985" size="0.005"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <keyframe>
    <key name="home" qpos="0 -1.5707963267948966 1.5707963267948966 -1.5707963267948966"/>
  </keyframe>
</mujoco>
