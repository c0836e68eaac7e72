<!--
  The sensory-motor model's humanoid: a fixed torso with two 7-DOF arms of adult human
  proportions (upper arm 0.30 m / 2.0 kg, forearm 0.27 m / 1.2 kg, hand 0.08 m / 0.45 kg;
  segment masses about 2.7 %, 1.6 % and 0.6 % of a 75 kg body).

  Frame: z up, x forward, y to the subject's left; metres, kilograms, radians.
  Per arm (prefix r_ / l_): shoulder flexion, abduction and internal rotation, elbow flexion,
  forearm pronation, wrist flexion and ulnar deviation; positive angles are the same anatomical
  motion on both sides (axes mirrored). Ranges are the usual active ranges of motion, the
  elbow flexion to 2.75 rad (157 degrees, its passive range: a tennis serve cocks the arm
  past the 2.5 rad of the active range).
  The tracked point is the site <side>_wrist, on the pronation axis, so only the shoulder and
  the elbow move it; <side>_hand marks the hand's direction. <side>_workspace is the ball
  that retargeting fits a captured path into. Motors are torque sources whose ctrlrange is the
  joint's torque limit in each direction (N m, near adult isometric strength; the shoulder
  adducts with twice the torque it abducts with, extends with 5/4 of its flexion torque and
  rotates inwards with 3/2 of its outward torque, the ratios of normal shoulders in
  "Isokinetic testing of shoulder strength: normal values", Arch Phys Med Rehabil 1985,
  66(6):384-386, PubMed 4004537). Armature stands for the
  reflected inertia of the muscles and keeps stiff PD control stable at the 2 ms step.
  The segments do not collide (no contacts): the controller, not contact, keeps them apart.
-->
<mujoco model="smm_humanoid">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <visual>
    <quality shadowsize="0" numslices="16" numstacks="8" offsamples="0"/>
    <global offwidth="640" offheight="480"/>
  </visual>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.86 0.72 0.62 1"/>
    <joint type="hinge"/>
    <default class="shoulder"><joint damping="0.5" armature="0.02"/></default>
    <default class="elbow"><joint damping="0.3" armature="0.01"/></default>
    <default class="forearm"><joint damping="0.1" armature="0.005"/></default>
    <default class="wrist"><joint damping="0.05" armature="0.005"/></default>
  </default>
  <worldbody>
    <light pos="1.5 -1.0 3.0" dir="-0.4 0.3 -1" directional="true"/>
    <geom name="floor" type="plane" size="3 3 0.1" rgba="0.92 0.92 0.92 1"/>
    <body name="torso">
      <geom name="pelvis" type="capsule" fromto="0 -0.09 0.95 0 0.09 0.95" size="0.12"/>
      <geom name="chest" type="box" pos="0 0 1.2" size="0.1 0.16 0.22" rgba="0.35 0.45 0.6 1"/>
      <geom name="neck" type="capsule" fromto="0 0 1.42 0 0 1.5" size="0.045"/>
      <geom name="head" type="sphere" pos="0 0 1.61" size="0.1"/>
      <geom name="r_leg" type="capsule" fromto="0 -0.1 0.9 0 -0.11 0.06" size="0.06"/>
      <geom name="l_leg" type="capsule" fromto="0 0.1 0.9 0 0.11 0.06" size="0.06"/>
      <site name="r_workspace" type="sphere" pos="0.3 -0.19 1.22" size="0.15"
            rgba="0 0 0 0" group="5"/>
      <site name="l_workspace" type="sphere" pos="0.3 0.19 1.22" size="0.15"
            rgba="0 0 0 0" group="5"/>

      <body name="r_upper_arm" pos="0 -0.19 1.4">
        <joint name="r_shoulder_flex" class="shoulder" axis="0 -1 0" range="-1.0 3.0"/>
        <joint name="r_shoulder_abd" class="shoulder" axis="-1 0 0" range="-0.5 3.0"/>
        <joint name="r_shoulder_rot" class="shoulder" axis="0 0 1" range="-1.5 1.2"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.045" mass="2.0"/>
        <body name="r_forearm" pos="0 0 -0.3">
          <joint name="r_elbow" class="elbow" axis="0 -1 0" range="0 2.75"/>
          <joint name="r_pronation" class="forearm" axis="0 0 1" range="-1.4 1.4"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.27" size="0.035" mass="1.2"/>
          <body name="r_hand" pos="0 0 -0.27">
            <site name="r_wrist" size="0.012" rgba="0.2 0.3 0.9 1"/>
            <joint name="r_wrist_flex" class="wrist" axis="0 -1 0" range="-1.2 1.2"/>
            <joint name="r_wrist_dev" class="wrist" axis="1 0 0" range="-0.35 0.5"/>
            <geom type="box" pos="0 0 -0.04" size="0.012 0.042 0.04" mass="0.45"/>
            <site name="r_hand" pos="0 0 -0.08" size="0.006"/>
          </body>
        </body>
      </body>

      <body name="l_upper_arm" pos="0 0.19 1.4">
        <joint name="l_shoulder_flex" class="shoulder" axis="0 -1 0" range="-1.0 3.0"/>
        <joint name="l_shoulder_abd" class="shoulder" axis="1 0 0" range="-0.5 3.0"/>
        <joint name="l_shoulder_rot" class="shoulder" axis="0 0 -1" range="-1.5 1.2"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.045" mass="2.0"/>
        <body name="l_forearm" pos="0 0 -0.3">
          <joint name="l_elbow" class="elbow" axis="0 -1 0" range="0 2.75"/>
          <joint name="l_pronation" class="forearm" axis="0 0 -1" range="-1.4 1.4"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.27" size="0.035" mass="1.2"/>
          <body name="l_hand" pos="0 0 -0.27">
            <site name="l_wrist" size="0.012" rgba="0.2 0.3 0.9 1"/>
            <joint name="l_wrist_flex" class="wrist" axis="0 -1 0" range="-1.2 1.2"/>
            <joint name="l_wrist_dev" class="wrist" axis="-1 0 0" range="-0.35 0.5"/>
            <geom type="box" pos="0 0 -0.04" size="0.012 0.042 0.04" mass="0.45"/>
            <site name="l_hand" pos="0 0 -0.08" size="0.006"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="r_shoulder_flex" joint="r_shoulder_flex" ctrlrange="-75 60"/>
    <motor name="r_shoulder_abd" joint="r_shoulder_abd" ctrlrange="-110 55"/>
    <motor name="r_shoulder_rot" joint="r_shoulder_rot" ctrlrange="-35 52.5"/>
    <motor name="r_elbow" joint="r_elbow" ctrlrange="-60 60"/>
    <motor name="r_pronation" joint="r_pronation" ctrlrange="-8 8"/>
    <motor name="r_wrist_flex" joint="r_wrist_flex" ctrlrange="-10 10"/>
    <motor name="r_wrist_dev" joint="r_wrist_dev" ctrlrange="-8 8"/>
    <motor name="l_shoulder_flex" joint="l_shoulder_flex" ctrlrange="-75 60"/>
    <motor name="l_shoulder_abd" joint="l_shoulder_abd" ctrlrange="-110 55"/>
    <motor name="l_shoulder_rot" joint="l_shoulder_rot" ctrlrange="-35 52.5"/>
    <motor name="l_elbow" joint="l_elbow" ctrlrange="-60 60"/>
    <motor name="l_pronation" joint="l_pronation" ctrlrange="-8 8"/>
    <motor name="l_wrist_flex" joint="l_wrist_flex" ctrlrange="-10 10"/>
    <motor name="l_wrist_dev" joint="l_wrist_dev" ctrlrange="-8 8"/>
  </actuator>

  <keyframe>
    <!-- rest: upper arm a little forward and out, elbow bent, forearm and wrist neutral -->
    <key name="rest" qpos="0.5 0.2 0 1.3 0 0 0  0.5 0.2 0 1.3 0 0 0"/>
  </keyframe>
</mujoco>
