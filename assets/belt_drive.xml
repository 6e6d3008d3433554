<!--
  belt_drive.xml: the mechanism of an ECP Model 220 class belt-drive positioning servo.

  Mechanism only (no floor, light or cameras: see scene.xml). Loadable on its own with the
  nominal values; twin/builder.py loads it through mujoco.MjSpec, writes every parameter from
  twin/parameters.py by element name and switches the physical effects (see README.md here).
  The numbers below are the builder's nominal case (J_d* and J_l at their minimum, paper sec. 4)
  and are overwritten at build time: twin/parameters.py is the one source of truth.

  Kinematics: four hinges about the vertical z axis (gravity along the axes exerts no torque).
    drive   drive disc + 12-tooth pinion                        (theta_d, rad)
    idler   idler hub: 24-tooth pulley + backlash mechanism    (theta_i, rad)
    slack   36-tooth pulley relative to the idler hub; the backlash gap (limited hinge)
    load    load disc + 72-tooth pulley                         (theta_l, rad)
  Belts: fixed tendons (spatial tendons would not turn the pulleys). Their lengths are
  stretches in rad at the shaft named, L = sum coef_i q_i, with springlength 0 (relaxed belt
  at qpos0 = 0):
    drive_belt  L = theta_d / g_di - theta_i                      (idler side; g_di = 24/12)
    load_belt   L = (theta_i + slack) / g_il - theta_l            (load side;  g_il = 72/36)
  With the idler rigid and the slack closed, load_belt = theta_d / g_dl - theta_l, the
  stretch on which the paper's K_L acts (eq. 8), so its stiffness is K_L itself.
  Units: SI, angles in rad (compiler angle="radian").
-->
<mujoco model="belt_drive">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>

  <!-- timestep: twin.scenario.Scenario.physics_timestep (assumed 1e-4 s). implicitfast integrates
       the joint and tendon damping implicitly (MuJoCo XMLreference, option/integrator). -->
  <option timestep="0.0001" integrator="implicitfast"/>

  <default>
    <default class="belt_drive">
      <joint type="hinge" axis="0 0 1" damping="0"/>
      <tendon width="0.002"/>
      <default class="visual">
        <geom type="cylinder" contype="0" conaffinity="0" group="2" material="frame"/>
        <default class="disc">
          <geom material="disc"/>
        </default>
        <default class="pulley">
          <geom material="pulley"/>
        </default>
        <default class="marker">
          <geom type="box" material="marker"/>
        </default>
        <default class="belt">
          <geom type="capsule" size="0.0015" material="belt"/>
        </default>
      </default>
      <!-- The backlash gap: unilateral limit of the slack hinge, +-alpha g_il at the idler
           (alpha = 0.021 rad load side, paper 2.2). Contact softness: assumed, see
           twin/parameters.py PlantParams.backlash_timeconst / backlash_restitution /
           backlash_impedance; penetration bound in assets/README.md. -->
      <default class="slack">
        <joint limited="true" range="-0.042 0.042" solreflimit="0.0005 1"
               solimplimit="0.99 0.99 0.001 0.5 2"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="frame" rgba="0.55 0.57 0.6 1"/>
    <material name="disc" rgba="0.72 0.6 0.3 1"/>
    <material name="pulley" rgba="0.3 0.32 0.36 1"/>
    <material name="marker" rgba="0.85 0.15 0.1 1"/>
    <material name="belt" rgba="0.08 0.08 0.08 1"/>
  </asset>

  <!-- Geometry is visual only (no contacts: nothing in the mechanism touches anything it does not
       model). Pulley radii are pitch radii N p / (2 pi) for an assumed 5 mm tooth pitch; shaft
       spacing 0.12 m (drive-idler) and 0.22 m (idler-load) and the disc radii are drawing choices.
       Masses are those of uniform discs of the drawn radius with the inertia given,
       m = 2 J / r^2; about a fixed vertical axis through the centre of mass they have no effect. -->
  <worldbody>
    <geom name="base_plate" class="visual" type="box" pos="0.17 0 -0.004" size="0.26 0.1 0.004"/>
    <geom name="drive_shaft" class="visual" pos="0 0 0.05" size="0.004 0.05"/>
    <geom name="idler_shaft" class="visual" pos="0.12 0 0.05" size="0.004 0.05"/>
    <geom name="load_shaft" class="visual" pos="0.34 0 0.05" size="0.004 0.05"/>
    <!-- Belt path: straight spans between the external tangent points, and the belt wrapped on
         each pulley (rotationally symmetric, so drawn static). Drawing only: no force. -->
    <geom name="drive_belt_upper" class="belt" fromto="-0.00076 0.00952 0.07 0.11848 0.01904 0.07"/>
    <geom name="drive_belt_lower" class="belt" fromto="-0.00076 -0.00952 0.07 0.11848 -0.01904 0.07"/>
    <geom name="load_belt_upper" class="belt" fromto="0.11627 0.02840 0.09 0.33254 0.05681 0.09"/>
    <geom name="load_belt_lower" class="belt" fromto="0.11627 -0.02840 0.09 0.33254 -0.05681 0.09"/>
    <geom name="drive_belt_on_pinion" class="belt" type="cylinder" pos="0 0 0.07" size="0.01105 0.003"/>
    <geom name="drive_belt_on_idler" class="belt" type="cylinder" pos="0.12 0 0.07" size="0.02060 0.003"/>
    <geom name="load_belt_on_idler" class="belt" type="cylinder" pos="0.12 0 0.09" size="0.03015 0.003"/>
    <geom name="load_belt_on_load" class="belt" type="cylinder" pos="0.34 0 0.09" size="0.05880 0.003"/>

    <body name="drive_disc" childclass="belt_drive" pos="0 0 0">
      <!-- J_d* - J_p / g_di^2 = 4.0e-4 - 7.7e-5 / 4 (paper eq. 29 lower bound; ECP 220 idler) -->
      <inertial pos="0 0 0" mass="0.30460" diaginertia="1.90375e-4 1.90375e-4 3.8075e-4"/>
      <!-- c_d = 0.004 N m s/rad (ECP 220) -->
      <joint name="drive" damping="0.004"/>
      <geom name="drive_disc_geom" class="disc" pos="0 0 0.03" size="0.05 0.006"/>
      <geom name="drive_disc_marker" class="marker" pos="0.025 0 0.037" size="0.025 0.003 0.001"/>
      <geom name="pinion_geom" class="pulley" pos="0 0 0.07" size="0.00955 0.005"/>
      <geom name="pinion_marker" class="marker" pos="0.0048 0 0.0755" size="0.0048 0.0012 0.0005"/>
    </body>

    <body name="idler_hub" childclass="belt_drive" pos="0.12 0 0">
      <!-- 24-tooth pulley 8e-6 + backlash mechanism 3.1e-5 kg m^2 (ECP 220); the mechanism is
           assigned to the 24-tooth side of the gap (assumed). -->
      <inertial pos="0 0 0" mass="0.21383" diaginertia="1.95e-5 1.95e-5 3.9e-5"/>
      <joint name="idler"/>
      <geom name="idler_bottom_geom" class="pulley" pos="0 0 0.07" size="0.01910 0.005"/>
      <geom name="idler_bottom_marker" class="marker" pos="0.0095 0 0.0755" size="0.0095 0.0015 0.0005"/>
      <geom name="backlash_mechanism_geom" class="visual" pos="0 0 0.08" size="0.012 0.004"/>

      <body name="idler_top" pos="0 0 0">
        <!-- 36-tooth pulley 3.8e-5 kg m^2 (ECP 220) -->
        <inertial pos="0 0 0" mass="0.09260" diaginertia="1.9e-5 1.9e-5 3.8e-5"/>
        <joint name="slack" class="slack"/>
        <geom name="idler_top_geom" class="pulley" pos="0 0 0.09" size="0.02865 0.005"/>
        <geom name="idler_top_marker" class="marker" pos="0.0143 0 0.0955" size="0.0143 0.0015 0.0005"/>
      </body>
    </body>

    <body name="load_disc" childclass="belt_drive" pos="0.34 0 0">
      <!-- J_l = 6.5e-3 kg m^2 (paper eq. 30 lower bound) -->
      <inertial pos="0 0 0" mass="2.31111" diaginertia="3.25e-3 3.25e-3 6.5e-3"/>
      <!-- c_l = 0.05 N m s/rad (ECP 220) -->
      <joint name="load" damping="0.05"/>
      <geom name="load_disc_geom" class="disc" pos="0 0 0.03" size="0.075 0.006"/>
      <geom name="load_disc_marker" class="marker" pos="0.0375 0 0.037" size="0.0375 0.004 0.001"/>
      <geom name="load_pulley_geom" class="pulley" pos="0 0 0.09" size="0.05730 0.005"/>
      <geom name="load_pulley_marker" class="marker" pos="0.0286 0 0.0955" size="0.0286 0.002 0.0005"/>
    </body>
  </worldbody>

  <tendon>
    <!-- Drive belt 12T -> 24T: K = 200 N m/rad, c = 0.01 N m s/rad on the idler-side stretch
         (assumed: a short stiff belt, PlantParams.K_drive_belt / c_drive_belt). coef 1/g_di. -->
    <fixed name="drive_belt" class="belt_drive" stiffness="200" damping="0.01" springlength="0">
      <joint joint="drive" coef="0.5"/>
      <joint joint="idler" coef="-1"/>
    </fixed>
    <!-- Load belt 36T -> 72T: K_L = 8.45 N m/rad, c_12 = 0.017 N m s/rad (ECP 220) on the
         load-side stretch; coef 1/g_il on the 36-tooth pulley's absolute angle idler + slack. -->
    <fixed name="load_belt" class="belt_drive" stiffness="8.45" damping="0.017" springlength="0">
      <joint joint="idler" coef="0.5"/>
      <joint joint="slack" coef="0.5"/>
      <joint joint="load" coef="-1"/>
    </fixed>
  </tendon>

  <equality>
    <!-- Rigid drive belt (drive_belt_compliance off): the drive belt's stretch held at zero.
         Inactive here; the builder keeps it only when the effect is off, and then sets its
         timeconst to two physics timesteps (the stiffest the integrator resolves). -->
    <tendon name="drive_belt_rigid" tendon1="drive_belt" active="false" polycoef="0 0 0 0 0"
            solref="0.0002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>

  <actuator>
    <!-- Motor torque at the drive disc, limited to PlantParams.torque_limit = 0.5 N m (assumed). -->
    <motor name="motor" joint="drive" gear="1" forcelimited="true" forcerange="-0.5 0.5"/>
    <!-- LuGre friction (MuJoCo native, Stribeck exponent 2): passive dcmotors, no input, no
         electrical branch (motorconst 0; resistance must be positive and is then unused).
         lugre = "sigma0 sigma1 F_c F_s v_s" (PlantParams.lugre_drive / lugre_load, assumed). -->
    <dcmotor name="friction_drive" joint="drive" input="none" motorconst="0" resistance="1"
             lugre="10 0.01 0.01 0.015 0.02"/>
    <dcmotor name="friction_load" joint="load" input="none" motorconst="0" resistance="1"
             lugre="50 0.05 0.05 0.07 0.02"/>
  </actuator>

  <sensor>
    <!-- Encoders (16000 counts/rev, ECP 220): exact angles here; twin/encoders.py quantizes. -->
    <jointpos name="encoder_drive" joint="drive"/>
    <jointpos name="encoder_load" joint="load"/>
    <!-- Ground truth for logging. -->
    <jointvel name="drive_velocity" joint="drive"/>
    <jointvel name="load_velocity" joint="load"/>
    <jointpos name="slack_angle" joint="slack"/>
    <tendonpos name="load_belt_stretch" tendon="load_belt"/>
    <tendonvel name="load_belt_stretch_rate" tendon="load_belt"/>
    <actuatorfrc name="motor_torque" actuator="motor"/>
    <actuatorfrc name="friction_drive_torque" actuator="friction_drive"/>
    <actuatorfrc name="friction_load_torque" actuator="friction_load"/>
  </sensor>

  <keyframe>
    <!-- At rest: every angle zero, belts relaxed, the slack centred in its gap. -->
    <key name="rest"/>
  </keyframe>
</mujoco>
