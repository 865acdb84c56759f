<!--
  Design (nominal) model of a Musashi-like left arm on a fixed torso.

  Frames: torso frame = world frame at the shoulder centre; x forward, y left (lateral for the
  left arm), z up. At theta = 0 the arm hangs straight down (-z). Units: m, kg, rad.
  Joint signs: S-r > 0 abducts (hand to +y), S-p < 0 flexes (hand forward), S-y about the upper-arm
  axis, E-p < 0 flexes the elbow, E-y about the forearm axis.

  Pinocchio loader traps: only the first body under <worldbody> is parsed and
  that body's pos and sites are dropped, so everything hangs below an empty `base` body at the
  origin; one hinge per body; intermediate bodies carry a small <inertial>.

  Muscles are spatial tendons: origin site -> via sites -> insertion site. The wrap geoms (group 3)
  exist in the body; the geometric model (olfc.geometric) sees only the sites, as a human designer
  would. Muscle elasticity, friction and manufacturing errors are applied by olfc.sim.arm.
-->
<mujoco model="left_arm">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" noslip_iterations="30" gravity="0 0 -9.81"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="0"/>
  </visual>
  <default>
    <site group="4" size="0.004"/>
    <geom contype="0" conaffinity="0"/>
    <default class="bone">
      <geom type="capsule" rgba="0.85 0.82 0.75 1"/>
    </default>
    <default class="wrap">
      <geom group="3" rgba="0.5 0.5 0.9 0.3" mass="0"/>
    </default>
    <default class="muscle">
      <tendon width="0.003" rgba="0.8 0.2 0.2 1"/>
    </default>
  </default>

  <worldbody>
    <body name="base">
      <inertial pos="0 0 0" mass="0.01" diaginertia="1e-5 1e-5 1e-5"/>
      <body name="torso">
        <inertial pos="-0.02 -0.15 -0.15" mass="10" diaginertia="0.2 0.2 0.1"/>
        <geom name="torso_geom" type="box" pos="-0.02 -0.17 -0.15" size="0.10 0.12 0.22" rgba="0.6 0.6 0.65 1" mass="0"/>
        <!-- muscle origins on the torso / scapula -->
        <site name="delt_ant_o" pos="0.045 0.035 0.040"/>
        <site name="delt_post_o" pos="-0.045 0.035 0.040"/>
        <site name="delt_lat_o" pos="0.000 0.052 0.042"/>
        <site name="lat_o" pos="-0.060 -0.080 -0.160"/>
        <site name="pec_o" pos="0.070 -0.080 -0.060"/>
        <site name="infra_o" pos="-0.080 -0.010 -0.010"/>
        <site name="biceps_o" pos="0.030 0.022 0.030"/>
        <site name="triceps_o" pos="-0.030 0.010 -0.035"/>
        <!-- humeral head: the deltoids wrap over it -->
        <geom name="shoulder_wrap" class="wrap" type="sphere" pos="0 0 0" size="0.040"/>
        <site name="shoulder_side_lat" pos="0 0.06 0.01"/>
        <site name="shoulder_side_ant" pos="0.05 0.035 0.01"/>
        <site name="shoulder_side_post" pos="-0.05 0.035 0.01"/>

        <body name="shoulder_roll_link">
          <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
          <joint name="S-r" type="hinge" axis="1 0 0" range="-20 90"/>
          <body name="shoulder_pitch_link">
            <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
            <joint name="S-p" type="hinge" axis="0 1 0" range="-110 40"/>
            <body name="upper_arm">
              <joint name="S-y" type="hinge" axis="0 0 1" range="-70 70"/>
              <inertial pos="0 0 -0.14" mass="1.6" diaginertia="0.0110 0.0110 0.0013"/>
              <geom name="upper_arm_geom" class="bone" fromto="0 0 -0.02 0 0 -0.26" size="0.035" mass="0"/>
              <site name="delt_ant_i" pos="0.008 0.030 -0.120"/>
              <site name="delt_post_i" pos="-0.008 0.030 -0.120"/>
              <site name="delt_lat_i" pos="0.000 0.028 -0.130"/>
              <site name="lat_i" pos="-0.015 -0.005 -0.080"/>
              <site name="pec_i" pos="0.026 0.020 -0.070"/>
              <site name="infra_i" pos="-0.010 0.040 -0.010"/>
              <site name="biceps_v" pos="0.028 0.000 -0.200"/>
              <site name="triceps_v" pos="-0.028 0.000 -0.200"/>
              <!-- forearm rotators from the epicondyles, which lie on the elbow-pitch axis: elbow flexion
                   leaves their lengths unchanged, so they stay antagonists of E-y at every elbow angle -->
              <site name="pron_o" pos="0.000 0.035 -0.280"/>
              <site name="sup_o" pos="0.000 -0.035 -0.280"/>
              <!-- distal humerus (elbow): the triceps wraps around it in deep flexion -->
              <geom name="elbow_wrap" class="wrap" type="cylinder" pos="0 0 -0.28" zaxis="0 1 0" size="0.018 0.03"/>
              <site name="elbow_side_post" pos="-0.03 0 -0.28"/>

              <body name="elbow_pitch_link" pos="0 0 -0.28">
                <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                <joint name="E-p" type="hinge" axis="0 1 0" range="-135 5"/>
                <!-- olecranon (ulna): does not turn with the forearm yaw -->
                <site name="triceps_i" pos="-0.024 0.000 0.022"/>
                <body name="forearm">
                  <joint name="E-y" type="hinge" axis="0 0 1" range="-80 80"/>
                  <inertial pos="0 0 -0.12" mass="1.2" diaginertia="0.0065 0.0065 0.0008"/>
                  <geom name="forearm_geom" class="bone" fromto="0 0 -0.02 0 0 -0.23" size="0.03" mass="0"/>
                  <site name="biceps_i" pos="0.020 0.000 -0.045"/>
                  <site name="pron_i" pos="0.030 0.000 -0.030"/>
                  <site name="sup_i" pos="0.030 0.000 -0.030"/>
                  <body name="hand" pos="0 0 -0.25">
                    <inertial pos="0 0 -0.03" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                    <geom name="hand_geom" type="box" pos="0 0 -0.03" size="0.02 0.04 0.04" rgba="0.85 0.82 0.75 1" mass="0"/>
                    <site name="hand_site" pos="0 0 -0.03"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <spatial name="deltoid_anterior" class="muscle">
      <site site="delt_ant_o"/><geom geom="shoulder_wrap" sidesite="shoulder_side_ant"/><site site="delt_ant_i"/>
    </spatial>
    <spatial name="deltoid_posterior" class="muscle">
      <site site="delt_post_o"/><geom geom="shoulder_wrap" sidesite="shoulder_side_post"/><site site="delt_post_i"/>
    </spatial>
    <spatial name="deltoid_lateral" class="muscle">
      <site site="delt_lat_o"/><geom geom="shoulder_wrap" sidesite="shoulder_side_lat"/><site site="delt_lat_i"/>
    </spatial>
    <spatial name="latissimus" class="muscle">
      <site site="lat_o"/><site site="lat_i"/>
    </spatial>
    <spatial name="pectoralis" class="muscle">
      <site site="pec_o"/><site site="pec_i"/>
    </spatial>
    <spatial name="infraspinatus" class="muscle">
      <site site="infra_o"/><site site="infra_i"/>
    </spatial>
    <spatial name="biceps" class="muscle">
      <site site="biceps_o"/><site site="biceps_v"/><site site="biceps_i"/>
    </spatial>
    <spatial name="triceps" class="muscle">
      <site site="triceps_o"/><site site="triceps_v"/><geom geom="elbow_wrap" sidesite="elbow_side_post"/><site site="triceps_i"/>
    </spatial>
    <spatial name="pronator" class="muscle">
      <site site="pron_o"/><site site="pron_i"/>
    </spatial>
    <spatial name="supinator" class="muscle">
      <site site="sup_o"/><site site="sup_i"/>
    </spatial>
  </tendon>
</mujoco>
