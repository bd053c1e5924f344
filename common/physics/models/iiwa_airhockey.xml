<!--
  Air hockey cell: KUKA LBR iiwa 14 R820 with striker, passive universal joint and mallet; the
  table (surface, rims, goals) and the puck. Written for this project from the public facts sheet
  (shared/reference/airhockey-facts.md). MuJoCo 2.2 MJCF.

  Units: metres, kilograms, seconds, radians. World frame = table frame: origin at the table
  centre, x along the long axis towards the opponent, z up, playing surface at z = 0.
  The robot base stands at (-1.51, 0, -0.1).

  Collisions: every geom has contype = conaffinity = 0; the only contacts are the explicit pairs at
  the end (puck-rim, puck-mallet). The puck collides as a sphere of the puck's radius whose centre
  sits at the puck's mid-height: the puck only slides in the plane (slide x, slide y, hinge z), so a
  sphere against the vertical rim faces and the vertical mallet capsule gives the same planar
  contact geometry as a disc, with analytic (fast, exact) collision functions.

  The numbers that the profiles change at run time (puck damping, friction, restitution, joint
  damping and friction) are set here to the "nominal" values and overwritten by physics::Profile.
-->
<mujoco model="iiwa_airhockey">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81" cone="pyramidal"/>
  <size nconmax="50" njmax="200"/>

  <default>
    <geom contype="0" conaffinity="0" rgba="0.7 0.7 0.7 1"/>
    <joint limited="false"/>
    <default class="iiwa">
      <joint type="hinge" axis="0 0 1" limited="true"/>
    </default>
  </default>

  <worldbody>
    <!-- Table: surface (visual only), rims (long rims along x, short rims split by the goals). -->
    <geom name="table_surface" type="box" pos="0 0 -0.01" size="1.074 0.619 0.01" rgba="0.9 0.9 0.95 1"/>
    <geom name="rim_left" type="box" pos="0 0.569 0.02" size="1.074 0.05 0.02"/>
    <geom name="rim_right" type="box" pos="0 -0.569 0.02" size="1.074 0.05 0.02"/>
    <!-- short rims: inner face at |x| = 0.974, from |y| = 0.125 (goal post) to the long rims -->
    <geom name="rim_home_left" type="box" pos="-1.024 0.372 0.02" size="0.05 0.247 0.02"/>
    <geom name="rim_home_right" type="box" pos="-1.024 -0.372 0.02" size="0.05 0.247 0.02"/>
    <geom name="rim_away_left" type="box" pos="1.024 0.372 0.02" size="0.05 0.247 0.02"/>
    <geom name="rim_away_right" type="box" pos="1.024 -0.372 0.02" size="0.05 0.247 0.02"/>
    <site name="goal_home" pos="-0.974 0 0" size="0.01"/>
    <site name="goal_away" pos="0.974 0 0" size="0.01"/>

    <!-- Puck: radius 0.03165, height 0.01, mass 0.01; its frame at mid-height (z = 0.005). -->
    <body name="puck" pos="0 0 0.005">
      <inertial pos="0 0 0" mass="0.01" diaginertia="2.588e-6 2.588e-6 5.009e-6"/>
      <joint name="puck_x" type="slide" axis="1 0 0" damping="0.005"/>
      <joint name="puck_y" type="slide" axis="0 1 0" damping="0.005"/>
      <joint name="puck_yaw" type="hinge" axis="0 0 1" damping="2e-6"/>
      <geom name="puck_collision" type="sphere" size="0.03165"/>
      <geom name="puck_visual" type="cylinder" size="0.03165 0.005" rgba="0.9 0.1 0.1 1"/>
    </body>

    <!-- Armature: rotor inertia reflected through the gears. Not in the facts sheet: an assumed
         order of magnitude for a geared arm. Without it the facts' PD gains are unstable at 1 kHz
         where joints 1 and 3 align (q2 near 0: the internal mode has almost no inertia). -->
    <!-- iiwa 14: link frame i rotates with joint i about its own z axis; the fixed rotations are
         Rz(pi)Rx(pi/2) (quat 0 0 1 1) and Rx(pi/2) (quat 1 1 0 0), so that a positive joint 2
         angle leans the arm towards +x. Masses, centres of mass and inertias per link frame. -->
    <body name="iiwa_base" pos="-1.51 0 -0.1">
      <body name="iiwa_link_1" pos="0 0 0.1575">
        <inertial pos="4.0e-06 -0.033936 0.122467" mass="8.240527"
                  fullinertia="0.021981 0.022182 0.008234 -2.9e-07 6.3e-07 0.003285"/>
        <joint name="iiwa_joint_1" class="iiwa" armature="0.4" range="-2.96706 2.96706" damping="0.330" frictionloss="0.384"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.07"/>
        <body name="iiwa_link_2" pos="0 0 0.2025" quat="0 0 1 1">
          <inertial pos="0.003402 0.034792 0.046725" mass="6.357896"
                    fullinertia="0.015565 0.005180 0.015484 -4.1e-06 1.19e-05 0.002538"/>
          <joint name="iiwa_joint_2" class="iiwa" armature="0.4" range="-2.0944 2.0944" damping="0.212" frictionloss="0.496"/>
          <geom type="capsule" fromto="0 0 0 0 0.2045 0" size="0.07"/>
          <body name="iiwa_link_3" pos="0 0.2045 0" quat="0 0 1 1">
            <inertial pos="-0.001452 0.031526 0.133584" mass="4.042756"
                      fullinertia="0.010914 0.010381 0.003139 -3.5e-06 -9.1e-06 -0.002128"/>
            <joint name="iiwa_joint_3" class="iiwa" armature="0.2" range="-2.96706 2.96706" damping="0.1" frictionloss="0.174"/>
            <geom type="capsule" fromto="0 0 0 0 0 0.2155" size="0.065"/>
            <body name="iiwa_link_4" pos="0 0 0.2155" quat="1 1 0 0">
              <inertial pos="-0.002527 0.053508 0.037205" mass="3.642249"
                        fullinertia="0.007536 0.002538 0.007206 -5.7e-06 2.8e-06 0.001256"/>
              <joint name="iiwa_joint_4" class="iiwa" armature="0.2" range="-2.0944 2.0944" damping="0.219" frictionloss="0.375"/>
              <geom type="capsule" fromto="0 0 0 0 0.1845 0" size="0.065"/>
              <body name="iiwa_link_5" pos="0 0.1845 0" quat="0 0 1 1">
                <inertial pos="0.001855 0.024573 0.080131" mass="2.580896"
                          fullinertia="0.005201 0.004488 0.002242 1.1e-07 9.0e-07 -0.001613"/>
                <joint name="iiwa_joint_5" class="iiwa" armature="0.1" range="-2.96706 2.96706" damping="0.186" frictionloss="0.481"/>
                <geom type="capsule" fromto="0 0 0 0 0 0.2155" size="0.06"/>
                <body name="iiwa_link_6" pos="0 0 0.2155" quat="1 1 0 0">
                  <inertial pos="-0.001739 -0.001973 -0.002502" mass="2.760564"
                            fullinertia="0.002534 0.001821 0.002393 -1.3e-06 9.5e-07 0.000134"/>
                  <joint name="iiwa_joint_6" class="iiwa" armature="0.05" range="-2.0944 2.0944" damping="0.1" frictionloss="0.196"/>
                  <geom type="capsule" fromto="0 0 0 0 0.081 0" size="0.06"/>
                  <body name="iiwa_link_7" pos="0 0.081 0" quat="0 0 1 1">
                    <inertial pos="0.000735 0.000387 0.026460" mass="1.285417"
                              fullinertia="0.000151 0.000150 0.000187 -7.2e-08 2.0e-06 -3.4e-07"/>
                    <joint name="iiwa_joint_7" class="iiwa" armature="0.05" range="-3.05433 3.05433" damping="0.1" frictionloss="0.299"/>
                    <!-- flange and striker rod along z7 to the universal joint, 0.585 m from the
                         joint 7 frame. PhysicsCore places the rod and the joint from the striker
                         block of configs/atacom/airhockey_constraints.yaml at load time, so the
                         0.585 here is only what a plain MuJoCo viewer shows. -->
                    <geom name="striker_rod" type="capsule" fromto="0 0 0 0 0 0.585" size="0.015"/>
                    <!-- passive universal joint at the end of the striker: hinge about x, then y -->
                    <body name="striker_joint_link" pos="0 0 0.585">
                      <inertial pos="0 0 0" mass="0.1" diaginertia="0.001 0.001 0.001"/>
                      <joint name="striker_joint_1" type="hinge" axis="1 0 0" limited="true"
                             range="-1.5707963 1.5707963" damping="0.05"/>
                      <body name="striker_mallet">
                        <inertial pos="0 0 0.068" mass="0.283" diaginertia="0.005 0.005 0.005"/>
                        <joint name="striker_joint_2" type="hinge" axis="0 1 0" limited="true"
                               range="-1.5707963 1.5707963" damping="0.05"/>
                        <!-- the mallet hangs along +z of this frame; tip 0.0645 from the joint -->
                        <geom name="mallet_collision" type="capsule" fromto="0 0 0.02 0 0 0.0645"
                              size="0.04815"/>
                        <geom name="mallet_visual" type="cylinder" fromto="0 0 0.0445 0 0 0.0645"
                              size="0.04815" rgba="0.1 0.1 0.6 1"/>
                        <site name="mallet_tip" pos="0 0 0.0645" size="0.005"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- restitution through the damping ratio of the contact (set per profile at run time);
         condim 3: normal force plus tangential friction (the puck spins off the rims). -->
    <pair name="puck_rim_left" geom1="puck_collision" geom2="rim_left" condim="3"
          friction="0.1418 0.1418" solref="0.004 0.1" solimp="0.95 0.95 0.001"/>
    <pair name="puck_rim_right" geom1="puck_collision" geom2="rim_right" condim="3"
          friction="0.1418 0.1418" solref="0.004 0.1" solimp="0.95 0.95 0.001"/>
    <pair name="puck_rim_home_left" geom1="puck_collision" geom2="rim_home_left" condim="3"
          friction="0.1418 0.1418" solref="0.004 0.1" solimp="0.95 0.95 0.001"/>
    <pair name="puck_rim_home_right" geom1="puck_collision" geom2="rim_home_right" condim="3"
          friction="0.1418 0.1418" solref="0.004 0.1" solimp="0.95 0.95 0.001"/>
    <pair name="puck_rim_away_left" geom1="puck_collision" geom2="rim_away_left" condim="3"
          friction="0.1418 0.1418" solref="0.004 0.1" solimp="0.95 0.95 0.001"/>
    <pair name="puck_rim_away_right" geom1="puck_collision" geom2="rim_away_right" condim="3"
          friction="0.1418 0.1418" solref="0.004 0.1" solimp="0.95 0.95 0.001"/>
    <pair name="puck_mallet" geom1="puck_collision" geom2="mallet_collision" condim="3"
          friction="0.1 0.1" solref="0.004 0.1" solimp="0.95 0.95 0.001"/>
  </contact>

  <actuator>
    <!-- joint torque motors, limited to the torque limits [N m] -->
    <motor name="iiwa_motor_1" joint="iiwa_joint_1" ctrllimited="true" ctrlrange="-320 320"/>
    <motor name="iiwa_motor_2" joint="iiwa_joint_2" ctrllimited="true" ctrlrange="-320 320"/>
    <motor name="iiwa_motor_3" joint="iiwa_joint_3" ctrllimited="true" ctrlrange="-176 176"/>
    <motor name="iiwa_motor_4" joint="iiwa_joint_4" ctrllimited="true" ctrlrange="-176 176"/>
    <motor name="iiwa_motor_5" joint="iiwa_joint_5" ctrllimited="true" ctrlrange="-110 110"/>
    <motor name="iiwa_motor_6" joint="iiwa_joint_6" ctrllimited="true" ctrlrange="-40 40"/>
    <motor name="iiwa_motor_7" joint="iiwa_joint_7" ctrllimited="true" ctrlrange="-40 40"/>
  </actuator>
</mujoco>
