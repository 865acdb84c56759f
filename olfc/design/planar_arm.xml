<!--
  Design (nominal) model of a planar two-joint arm on a fixed torso: shoulder pitch and elbow pitch,
  six muscles, among them a biarticular pair (biceps and the long head of the triceps cross both joints).

  Frames: torso frame = world frame at the shoulder centre; x forward, y left, z up. At theta = 0 the
  arm hangs straight down (-z); both hinges turn about y, so the arm moves in the x-z plane.
  Units: m, kg, deg (ranges). Joint signs as the left arm's: S-p < 0 flexes the shoulder (hand
  forward), E-p < 0 flexes the elbow.

  Pinocchio loader traps (see left_arm.xml): everything hangs below an empty `base` body at the
  origin; one hinge per body.

  Muscles are spatial tendons: origin site -> via sites -> insertion site. The wrap geoms (group 3)
  exist in the body; the geometric model (olfc.geometric) sees only the sites. Muscle elasticity,
  friction and manufacturing errors are applied by olfc.sim.arm (olfc/design/planar_arm.json).
-->
<mujoco model="planar_arm">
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
        <site name="flex_o" pos="0.050 0.030 0.040"/>
        <site name="ext_o" pos="-0.060 0.030 -0.020"/>
        <site name="biceps_o" pos="0.030 0.030 0.030"/>
        <site name="tri_long_o" pos="-0.030 0.030 -0.035"/>
        <!-- humeral head: the shoulder flexor wraps over it -->
        <geom name="shoulder_wrap" class="wrap" type="sphere" pos="0 0.03 0" size="0.035"/>
        <site name="shoulder_side_ant" pos="0.05 0.03 0.01"/>

        <body name="upper_arm">
          <joint name="S-p" type="hinge" axis="0 1 0" range="-100 40"/>
          <inertial pos="0 0.03 -0.14" mass="1.6" diaginertia="0.0110 0.0110 0.0013"/>
          <geom name="upper_arm_geom" class="bone" fromto="0 0.03 -0.02 0 0.03 -0.26" size="0.035" mass="0"/>
          <site name="flex_i" pos="0.012 0.030 -0.120"/>
          <site name="ext_i" pos="-0.012 0.030 -0.110"/>
          <site name="brach_o" pos="0.020 0.030 -0.150"/>
          <site name="tri_lat_o" pos="-0.020 0.030 -0.140"/>
          <site name="biceps_v" pos="0.028 0.030 -0.200"/>
          <site name="tri_long_v" pos="-0.028 0.030 -0.200"/>
          <!-- distal humerus (elbow): the triceps heads wrap around it in deep flexion -->
          <geom name="elbow_wrap" class="wrap" type="cylinder" pos="0 0.03 -0.28" zaxis="0 1 0" size="0.018 0.03"/>
          <site name="elbow_side_post" pos="-0.03 0.03 -0.28"/>

          <body name="forearm" pos="0 0 -0.28">
            <joint name="E-p" type="hinge" axis="0 1 0" range="-135 5"/>
            <inertial pos="0 0.03 -0.12" mass="1.2" diaginertia="0.0065 0.0065 0.0008"/>
            <geom name="forearm_geom" class="bone" fromto="0 0.03 -0.02 0 0.03 -0.23" size="0.03" mass="0"/>
            <!-- olecranon: the triceps insertion behind and above the elbow axis -->
            <site name="tri_i" pos="-0.024 0.030 0.022"/>
            <site name="brach_i" pos="0.018 0.030 -0.040"/>
            <site name="biceps_i" pos="0.020 0.030 -0.045"/>
            <body name="hand" pos="0 0 -0.25">
              <inertial pos="0 0.03 -0.03" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
              <geom name="hand_geom" type="box" pos="0 0.03 -0.03" size="0.02 0.04 0.04" rgba="0.85 0.82 0.75 1" mass="0"/>
              <site name="hand_site" pos="0 0.03 -0.03"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <spatial name="shoulder_flexor" class="muscle">
      <site site="flex_o"/><geom geom="shoulder_wrap" sidesite="shoulder_side_ant"/><site site="flex_i"/>
    </spatial>
    <spatial name="shoulder_extensor" class="muscle">
      <site site="ext_o"/><site site="ext_i"/>
    </spatial>
    <spatial name="brachialis" class="muscle">
      <site site="brach_o"/><site site="brach_i"/>
    </spatial>
    <spatial name="triceps_lateral" class="muscle">
      <site site="tri_lat_o"/><geom geom="elbow_wrap" sidesite="elbow_side_post"/><site site="tri_i"/>
    </spatial>
    <spatial name="biceps" class="muscle">
      <site site="biceps_o"/><site site="biceps_v"/><site site="biceps_i"/>
    </spatial>
    <spatial name="triceps_long" class="muscle">
      <site site="tri_long_o"/><site site="tri_long_v"/><geom geom="elbow_wrap" sidesite="elbow_side_post"/><site site="tri_i"/>
    </spatial>
  </tendon>
</mujoco>
