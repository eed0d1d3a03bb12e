"""The RTW slave's MJCF (rtw_arm.xml, the shared training-box parts, scene.xml
and the thin per-target scenes) from the reference geometry of
docs/kinematics.md (../reference_geometry.json, which src/geometry.cc is
built from too): a module of the one generator, tools/generate.py, which
writes every model file (this module's and generate_palpation.py's).

The XML files are the single source of truth for the twin's geometry: rtwin's
C++ code reads every kinematic parameter back from the compiled model by name.
This module only documents (and reproduces) how the numbers were derived; see
../README.md.
"""

import json
import math
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
# The model folder: the inputs (reference geometry, targets) and, by default,
# where tools/generate.py writes.
MODEL_DIR = os.path.dirname(HERE)

# ---- Reference geometry (docs/kinematics.md), metres and radians ----------
# One source for this script and for src/geometry.cc's ReferenceGeometry()
# (through cmake/rtw_reference_geometry.cmake): ../reference_geometry.json.
with open(os.path.join(MODEL_DIR, "reference_geometry.json")) as _f:
  REFERENCE = json.load(_f)
D1, D2, D3, D4 = (REFERENCE[k] for k in ("d1", "d2", "d3", "d4"))
PITCH = REFERENCE["screw_lead"] / (2 * math.pi)  # lead per turn -> m/rad
P_BF = np.array(REFERENCE["p_BF"])     # fulcrum in B, R_BF = I
A = [np.array(p) for p in REFERENCE["p_BoA_B"]]
B = [np.array(p) for p in REFERENCE["p_BoU_B"]]
STROKE = tuple(REFERENCE["stroke"])
SCREW_DIAMETER = 0.010                  # lead-screw mean diameter (m)
SCREW_FRICTION = 0.15                   # thread friction, steel on bronze
LEG_FRICTION = 40.0                     # N, Coulomb friction of the extension
WRIST_TO_TIP = REFERENCE["wrist_to_tip"]
TOOL_RADIUS = 0.0075                    # 15 mm tool
DEG = math.pi / 180
_AS_BUILT = REFERENCE["limits_deg"]["as_built"]
YAW_RANGE = tuple(x * DEG for x in _AS_BUILT["m5"])    # 0..90 deg
ROLL_RANGE = tuple(x * DEG for x in _AS_BUILT["m6"])   # 270 deg
GROSS_RANGE = tuple(x * DEG for x in _AS_BUILT["t6"])  # 720 deg
JAW_TRAVEL = 0.006                      # per jaw: 12 mm opening >= 8 mm
HOME_RETRACT = 0.020                    # home: tool tip 20 mm back along the shaft
# Two-arm scenes: the mirrored tools point at one target from opposite sides,
# so at 20 mm their jaws are 20 mm apart and meet when either arm yaws or
# rolls; 50 mm back they are 50 mm apart and every wrist motion is free.
SCENE_HOME_RETRACT = 0.050

# Nominal wrist coupling: [yaw (rad), roll (rad), grip opening (m)] =
# C [motor1, motor2, motor3] (rad). Yaw and roll are a cable differential of
# motors 1 and 2; the grip cable runs over the roll pulleys, so it picks up
# motors 1 and 2 as well.
COUPLING = np.array([[0.5, 0.5, 0.0],
                     [-0.5, 0.5, 0.0],
                     [0.0004, -0.0004, 0.002]])


def fmt(v):
  return " ".join(f"{x:.10g}" for x in np.atleast_1d(v))


def fmt_exact(v):
  """Round-trip precision (keyframes: equalities satisfied to 1e-15)."""
  return " ".join(f"{x:.17g}" for x in np.atleast_1d(v))


def leg_frame(i):
  """Columns x, y, z of leg frame L_i in B (src/geometry.h LegFrameRotation)."""
  z = (A[i] - B[i]) / np.linalg.norm(A[i] - B[i])
  x = np.cross([0, 0, 1.0], z)
  x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-9 else np.array([1.0, 0, 0])
  return x, np.cross(z, x), z


def quat_from_matrix(R):
  w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
  x = math.copysign(math.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2, R[2, 1] - R[1, 2])
  y = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 2] - R[2, 0])
  z = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[1, 0] - R[0, 1])
  return np.array([w, x, y, z])


def arm_xml(key_qpos=None, probe=None):
  """probe: None for the RTW grasper, or a tool variant (name, body, sensors)
  from tools/generate_palpation.py: the jaws keep their joints (the naming
  contract) but lose their geoms, `body` goes into wrist_roll_link, `sensors`
  after the actuators."""
  legs_bodies = []
  legs_eq = []
  for i in range(3):
    n = i + 1
    x, y, z = leg_frame(i)
    l0 = np.linalg.norm(A[i] - B[i])
    housing_top = B[i] + 0.22 * z
    rod_bottom = A[i] - 0.20 * z
    # Legs 2 and 3 collide. Leg 1 is drawn only: in the reference geometry its
    # base U-joint B_1 lies 0.33 m down the tool axis, beyond the port, so the leg
    # runs inside the body and crosses its own tool shaft 57 mm below the port
    # (README.md, Layout); a physical leg 1 needs refined geometry.
    housing_col = rod_col = ""
    if n != 1:
      housing_col = f"""
          <geom class="collision" type="capsule" size="0.016" fromto="{fmt(B[i])} {fmt(housing_top)}"/>"""
      rod_col = f"""
            <geom class="collision" type="capsule" size="0.006" fromto="{fmt(rod_bottom)} {fmt(A[i])}"/>"""
    legs_bodies.append(f"""
      <!-- Leg {n}: base U-joint at B_{n} (hinges about x and y of L_{n}), lead-screw
           extension along z of L_{n}; qpos of leg{n} is the U-joint distance l_{n}. -->
      <body name="leg{n}_cardan">
        <inertial pos="{fmt(B[i])}" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
        <joint name="leg{n}_u1" class="passive" pos="{fmt(B[i])}" axis="{fmt(x)}"/>
        <body name="leg{n}_housing">
          <inertial pos="{fmt(B[i] + 0.11 * z)}" mass="0.40" diaginertia="1.7e-3 1.7e-3 5e-5"/>
          <joint name="leg{n}_u2" class="passive" pos="{fmt(B[i])}" axis="{fmt(y)}"/>
          <geom class="visual" type="capsule" size="0.016" fromto="{fmt(B[i])} {fmt(housing_top)}" material="leg"/>{housing_col}
          <body name="leg{n}_rod">
            <inertial pos="{fmt(A[i] - 0.10 * z)}" mass="0.15" diaginertia="5e-4 5e-4 1e-5"/>
            <joint name="leg{n}" class="leg" axis="{fmt(z)}" ref="{l0:.10g}"/>
            <geom class="visual" type="capsule" size="0.006" fromto="{fmt(rod_bottom)} {fmt(A[i])}" material="rod"/>{rod_col}
            <site name="leg{n}_top" pos="{fmt(A[i])}" size="0.006"/>
          </body>
        </body>
      </body>""")
    legs_eq.append(
        f'    <connect name="leg{n}_top" class="loop" body1="leg{n}_rod" body2="fourbar_leg" anchor="{fmt(A[i])}"/>')

  holder = np.array([D2, 0, D1])
  wrist = np.array([D2, 0, D1 - D4])
  tip = wrist - np.array([0, 0, WRIST_TO_TIP])
  c = COUPLING
  tendons = []
  for name, joints, row in (("yaw_cable", [("wrist_yaw", 1.0)], 0),
                            ("roll_cable", [("wrist_roll", 1.0)], 1),
                            ("grip_cable", [("jaw_left", 1.0), ("jaw_right", 1.0)], 2)):
    items = "".join(f'\n      <joint joint="{j}" coef="{k:g}"/>' for j, k in joints)
    for m in range(3):
      if c[row, m] != 0:
        items += f'\n      <joint joint="wrist_motor{m + 1}" coef="{-c[row, m]:.10g}"/>'
    tendons.append(f'    <fixed name="{name}">{items}\n    </fixed>')

  jaw_geoms = [f"""                        <geom class="visual" type="box" size="0.004 0.0015 0.013" pos="{fmt(tip + np.array([0, 0.0015, 0.013]))}" material="steel"/>
                        <geom class="jaw" type="box" size="0.004 0.0015 0.013" pos="{fmt(tip + np.array([0, 0.0015, 0.013]))}"/>
""", f"""                        <geom class="visual" type="box" size="0.004 0.0015 0.013" pos="{fmt(tip - np.array([0, 0.0015, -0.013]))}" material="steel"/>
                        <geom class="jaw" type="box" size="0.004 0.0015 0.013" pos="{fmt(tip - np.array([0, 0.0015, -0.013]))}"/>
"""]
  model_name, probe_body, sensors = "rtw_arm", "", ""
  if probe is not None:
    model_name, probe_body, sensors = probe
    jaw_geoms = ["", ""]
  arm_key = ""
  if key_qpos is not None:
    arm_key = f"""

  <keyframe>
    <!-- home: the zero configuration with the tool drawn back {HOME_RETRACT * 1e3:g} mm along its
         shaft (insertion {0.15 - HOME_RETRACT:g} m), so that in the scenes nothing touches;
         every equality satisfied (tools/generate.py, home_qpos); no actuator effort. -->
    <key name="home" qpos="{fmt_exact(key_qpos)}" ctrl="0 0 0 0 0 0 0"/>
  </keyframe>"""
  return f"""<!-- RTW slave arm (one arm) of the UC Berkeley/UCSF Robotic Telesurgical
     Workstation. Generated by tools/generate.py from the reference geometry;
     see README.md for how every number was derived. SI units, radians.
     All bodies are defined at the zero configuration with their frames equal
     to the base frame B; joint anchors and geoms are given in B. -->
<mujoco model="{model_name}">
  <compiler angle="radian" autolimits="true"/>

  <!-- discrete, not implicitfast: MuJoCo 4 integrates flex elasticity
       implicitly only with discrete, the scenes need it for the pad, and an
       attached model with another integrator is an attach conflict. discrete
       also treats joint damping implicitly (what implicitfast is used for).
       Islands off: the arm alone is always one island (one tree closed by
       its loop equalities), so finding islands is pure cost (about 9 % of a
       step, bench/twin_bench). A scene sets its own flags: the scenes keep
       islands on, which their two arms and the pad gain from. -->
  <option integrator="discrete" timestep="0.001">
    <flag island="disable"/>
  </option>

  <default>
    <default class="rtw">
      <!-- Joint limits as stiff as the 1 ms step allows (time constant two
           steps, impedance 0.99-0.999): a limit holds within 2 deg / 1 mm against
           the actuators' full effort (MuJoCo's default 0.02 s lets a yaw
           command of 132 deg reach 112 deg against the 90 deg stop). -->
      <joint damping="0.002" armature="1e-5" solreflimit="0.002 1" solimplimit="0.99 0.999 0.001"/>
      <geom contype="0" conaffinity="0"/>
      <site group="4" rgba="1 0.5 0 1"/>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0"/>
      </default>
      <default class="collision">
        <!-- Arm geoms (contype bits 1 and 2) collide with the world (contype bit 0)
             and with every arm geom (bit 2): the other arm's and their own arm's,
             except parent and child bodies (MuJoCo's filterparent) and the pairs
             that touch by design (<contact><exclude>, below). -->
        <!-- Stiff contact (two time steps), as the pad's: MuJoCo mixes both sides. -->
        <geom group="3" contype="6" conaffinity="5" density="0" condim="3" friction="0.8 0.01 0.001"
              solref="0.002 1" solimp="0.99 0.999 0.001"/>
        <default class="jaw">
          <geom condim="4" friction="1.2 0.02 0.001" solref="0.002 1"/>
        </default>
      </default>
      <default class="passive">
        <joint damping="0.01" armature="1e-5"/>
      </default>
      <default class="leg">
        <!-- Lead screw: motor rotor 1e-6 kg m^2 through a 2 mm lead reflects
             J (2 pi / lead)^2 = 9.87 kg onto the extension. Self-locking: a
             2 mm lead on a {SCREW_DIAMETER * 1e3:g} mm screw has tan(lead angle) = {PITCH * 2 * math.pi / (math.pi * SCREW_DIAMETER):.3f}, below
             the thread friction {SCREW_FRICTION:g} (steel on bronze), so pi f d_m > lead (the
             power-screw self-locking condition, Shigley's Mechanical Engineering
             Design, ch. 8) and an axial load cannot back-drive it. Modelled as
             Coulomb friction {LEG_FRICTION:g} N on the extension (frictionloss, stiff
             so that it does not creep): more than the largest unpowered axial
             load (README.md, Drive train); the servo feeds it forward in motion. -->
        <joint type="slide" damping="40" armature="9.87" range="{STROKE[0]} {STROKE[1]}"
               frictionloss="{LEG_FRICTION:g}" solreffriction="0.002 1" solimpfriction="0.99 0.999 0.001"/>
      </default>
      <default class="wrist_motor">
        <joint damping="1e-4" armature="2e-5"/>
      </default>
    </default>
    <!-- Closed kinematic loops: as stiff as the 1 ms step allows (time constant
         two steps, impedance near 1), so loop residuals stay well below 0.1 mm. -->
    <default class="loop">
      <equality solref="0.002 1" solimp="0.99 0.999 0.0001"/>
    </default>
    <!-- Wrist cables: stiff but compliant; the time constant stands for cable
         stretch (calibrated by rtwin calibrate dynamics). -->
    <default class="cable">
      <equality solref="0.004 1" solimp="0.99 0.999 0.0001"/>
    </default>
  </default>

  <asset>
    <material name="frame" rgba="0.55 0.57 0.6 1"/>
    <material name="leg" rgba="0.25 0.3 0.35 1"/>
    <material name="rod" rgba="0.8 0.8 0.82 1"/>
    <material name="tool" rgba="0.15 0.15 0.17 1"/>
    <material name="steel" rgba="0.85 0.85 0.88 1"/>
  </asset>

  <custom>
    <!-- Lead-screw pitch of the legs (m/rad): the exact leg model's h. -->
    <numeric name="screw_pitch" data="{PITCH:.12g}"/>
    <!-- Nominal wrist coupling C, row-major: [yaw, roll, grip] = C [m1, m2, m3]. -->
    <numeric name="wrist_coupling" data="{fmt(c.flatten())}"/>
  </custom>

  <worldbody>
    <body name="base" childclass="rtw">
      <geom class="visual" type="cylinder" size="0.28 0.01" pos="0.20 0 -0.19" material="frame"/>
      <geom class="visual" type="box" size="0.02 0.02 0.16" pos="0 0 -0.03" material="frame"/>
      <!-- Per-arm view: from beside the base, following the tool. -->
      <camera name="arm_view" pos="0.75 -0.55 0.45" mode="targetbody" target="tool" fovy="40"/>
      <!-- The entry port (frame F); fixed to the base as the robot is mounted. -->
      <body name="port" pos="0 0 0">
        <site name="fulcrum" pos="{fmt(P_BF)}" size="0.004"/>
      </body>
      <!-- Gross stage: t1 (z) and t2 (y) through the origin. -->
      <body name="stage_yaw">
        <inertial pos="0 0 0.05" mass="0.8" diaginertia="4e-3 4e-3 2e-3"/>
        <joint name="t1" class="passive" pos="0 0 0" axis="0 0 1" range="-1.5708 1.5708"/>
        <geom class="visual" type="cylinder" size="0.03 0.04" pos="0 0 0.04" material="frame"/>
        <body name="stage_pitch">
          <inertial pos="0 0 0.15" mass="0.6" diaginertia="5e-3 5e-3 3e-4"/>
          <joint name="t2" class="passive" pos="0 0 0" axis="0 1 0" range="-1.5708 1.5708"/>
          <geom class="visual" type="capsule" size="0.012" fromto="0 0 0 0 0 {D1}" material="frame"/>
          <geom class="collision" type="capsule" size="0.012" fromto="0 0 0 0 0 {D1}"/>
          <!-- Four-bar, tool side: t3 about y through (0, 0, d1), carries the holder. -->
          <body name="fourbar_tool">
            <inertial pos="{fmt(holder / 2 + np.array([0, 0, D1 / 2]))}" mass="0.5" diaginertia="3e-4 3e-3 3e-3"/>
            <joint name="t3" class="passive" pos="0 0 {D1}" axis="0 1 0" range="-1.5708 1.5708"/>
            <geom class="visual" type="capsule" size="0.01" fromto="0 0 {D1} {fmt(holder)}" material="frame"/>
            <geom class="collision" type="capsule" size="0.01" fromto="0 0 {D1} {fmt(holder)}"/>
            <!-- Passive U-joint at the tool holder: t4 about x, t5 about y. -->
            <body name="holder_roll">
              <inertial pos="{fmt(holder)}" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
              <joint name="t4" class="passive" pos="{fmt(holder)}" axis="1 0 0" range="-1.5708 1.5708"/>
              <body name="holder_pitch">
                <inertial pos="{fmt(holder)}" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                <joint name="t5" class="passive" pos="{fmt(holder)}" axis="0 1 0" range="-1.5708 1.5708"/>
                <!-- The tool: gross rotation t6 about the shaft; the wrist motors sit at its outer end. -->
                <body name="tool">
                  <inertial pos="{fmt(holder + np.array([0, 0, 0.03]))}" mass="0.45" diaginertia="2e-4 2e-4 1e-4"/>
                  <joint name="gross_rotation" pos="{fmt(wrist)}" axis="0 0 1" range="{GROSS_RANGE[0]:.10g} {GROSS_RANGE[1]:.10g}" damping="0.005" armature="2e-4"/>
                  <geom class="visual" type="cylinder" size="0.025 0.03" pos="{fmt(holder + np.array([0, 0, 0.03]))}" material="tool"/>
                  <geom class="collision" type="cylinder" size="0.025 0.03" pos="{fmt(holder + np.array([0, 0, 0.03]))}"/>
                  <geom class="visual" type="capsule" size="{TOOL_RADIUS}" fromto="{fmt(holder)} {fmt(wrist + np.array([0, 0, 0.012]))}" material="tool"/>
                  <geom class="collision" type="capsule" size="{TOOL_RADIUS}" fromto="{fmt(holder)} {fmt(wrist + np.array([0, 0, 0.012]))}"/>
                  <body name="wrist_motor1_rotor">
                    <inertial pos="{fmt(holder + np.array([0, 0, 0.04]))}" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
                    <joint name="wrist_motor1" class="wrist_motor" pos="{fmt(holder)}" axis="0 0 1"/>
                  </body>
                  <body name="wrist_motor2_rotor">
                    <inertial pos="{fmt(holder + np.array([0, 0, 0.04]))}" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
                    <joint name="wrist_motor2" class="wrist_motor" pos="{fmt(holder)}" axis="0 0 1"/>
                  </body>
                  <body name="wrist_motor3_rotor">
                    <inertial pos="{fmt(holder + np.array([0, 0, 0.04]))}" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
                    <joint name="wrist_motor3" class="wrist_motor" pos="{fmt(holder)}" axis="0 0 1"/>
                  </body>
                  <!-- Trocar sleeve: slides along the shaft, pinned to the port by an
                       equality constraint, so the port is a passive fulcrum. -->
                  <body name="sleeve">
                    <inertial pos="{fmt(P_BF)}" mass="0.005" diaginertia="1e-7 1e-7 1e-7"/>
                    <joint name="port_slide" class="passive" type="slide" pos="{fmt(P_BF)}" axis="0 0 1"/>
                    <geom class="visual" type="cylinder" size="0.011 0.004" pos="{fmt(P_BF)}" material="steel"/>
                  </body>
                  <!-- Millirobot: yaw (flexion) about x at the wrist centre, then roll about -z. -->
                  <body name="wrist_yaw_link">
                    <inertial pos="{fmt(wrist)}" mass="0.008" diaginertia="2e-7 2e-7 2e-7"/>
                    <joint name="wrist_yaw" pos="{fmt(wrist)}" axis="1 0 0" range="{YAW_RANGE[0]:.10g} {YAW_RANGE[1]:.10g}"/>
                    <geom class="visual" type="sphere" size="{TOOL_RADIUS}" pos="{fmt(wrist)}" material="steel"/>
                    <body name="wrist_roll_link">
                      <inertial pos="{fmt(wrist - np.array([0, 0, 0.02]))}" mass="0.008" diaginertia="1e-6 1e-6 1e-7"/>
                      <joint name="wrist_roll" pos="{fmt(wrist)}" axis="0 0 -1" range="{ROLL_RANGE[0]:.10g} {ROLL_RANGE[1]:.10g}"/>
                      <geom class="visual" type="cylinder" size="0.006 0.012" pos="{fmt(wrist - np.array([0, 0, 0.012]))}" material="tool"/>
                      <geom class="collision" type="capsule" size="0.006" fromto="{fmt(wrist)} {fmt(wrist - np.array([0, 0, 0.024]))}"/>
                      <site name="wrist_center" pos="{fmt(wrist)}" size="0.003"/>
                      <site name="tool_tip" pos="{fmt(tip)}" size="0.002"/>
                      <!-- Two jaws opening along y_E. -->
                      <body name="jaw_left">
                        <inertial pos="{fmt(tip + np.array([0, 0.002, 0.013]))}" mass="0.002" diaginertia="1e-8 1e-8 1e-8"/>
                        <joint name="jaw_left" type="slide" pos="{fmt(tip)}" axis="0 1 0" range="0 {JAW_TRAVEL}" damping="0.5" armature="1e-3"/>
{jaw_geoms[0]}                      </body>
                      <body name="jaw_right">
                        <inertial pos="{fmt(tip + np.array([0, -0.002, 0.013]))}" mass="0.002" diaginertia="1e-8 1e-8 1e-8"/>
                        <joint name="jaw_right" type="slide" pos="{fmt(tip)}" axis="0 -1 0" range="0 {JAW_TRAVEL}" damping="0.5" armature="1e-3"/>
{jaw_geoms[1]}                      </body>{probe_body}
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
          <!-- Four-bar, leg side: b3 about y through (0, 0, d3); the legs attach here. -->
          <body name="fourbar_leg">
            <inertial pos="0.16 0 {D3}" mass="0.5" diaginertia="3e-4 2e-3 2e-3"/>
            <joint name="b3" class="passive" pos="0 0 {D3}" axis="0 1 0"/>
            <geom class="visual" type="capsule" size="0.01" fromto="0 0 {D3} {fmt(A[0])}" material="frame"/>
            <geom class="visual" type="capsule" size="0.008" fromto="{fmt(A[1])} {fmt(A[2])}" material="frame"/>
            <geom class="collision" type="capsule" size="0.01" fromto="0 0 {D3} {fmt(A[0])}"/>
            <geom class="collision" type="capsule" size="0.008" fromto="{fmt(A[1])} {fmt(A[2])}"/>
          </body>
        </body>
      </body>{''.join(legs_bodies)}
    </body>
  </worldbody>

  <!-- Self-collision: only the pairs that touch by design are excluded (parent
       and child bodies are already, by MuJoCo's filterparent): the tool holder
       on the four-bar, the wrist's roll link inside the shaft's end, the closed
       jaws, and the rods of legs 2 and 3 at their top U-joints on the four-bar. -->
  <contact>
    <exclude body1="fourbar_tool" body2="tool"/>
    <exclude body1="tool" body2="wrist_roll_link"/>
    <exclude body1="jaw_left" body2="jaw_right"/>
    <exclude body1="leg2_rod" body2="fourbar_leg"/>
    <exclude body1="leg3_rod" body2="fourbar_leg"/>
  </contact>

  <tendon>
{chr(10).join(tendons)}
  </tendon>

  <equality>
{chr(10).join(legs_eq)}
    <!-- Parallelogram four-bar: th_b3 = th_t3. -->
    <joint name="parallelogram" class="loop" joint1="b3" joint2="t3"/>
    <!-- Fulcrum: the sleeve's centre stays at the port. -->
    <connect name="fulcrum" class="loop" body1="sleeve" body2="port" anchor="{fmt(P_BF)}"/>
    <!-- Wrist cables: joint = C motor, stiff but compliant (solref time constant). -->
    <tendon name="yaw_cable" class="cable" tendon1="yaw_cable"/>
    <tendon name="roll_cable" class="cable" tendon1="roll_cable"/>
    <tendon name="grip_cable" class="cable" tendon1="grip_cable"/>
    <joint name="jaw_symmetry" class="loop" joint1="jaw_right" joint2="jaw_left"/>
  </equality>

  <actuator>
    <!-- Force/torque commands from rtwin's 1 kHz PID servo (twin/servo.h). -->
    <motor name="leg1" joint="leg1" ctrlrange="-200 200"/>
    <motor name="leg2" joint="leg2" ctrlrange="-200 200"/>
    <motor name="leg3" joint="leg3" ctrlrange="-200 200"/>
    <motor name="gross_rotation" joint="gross_rotation" ctrlrange="-0.5 0.5"/>
    <motor name="wrist_motor1" joint="wrist_motor1" ctrlrange="-0.25 0.25"/>
    <motor name="wrist_motor2" joint="wrist_motor2" ctrlrange="-0.25 0.25"/>
    <motor name="wrist_motor3" joint="wrist_motor3" ctrlrange="-0.1 0.1"/>
  </actuator>{sensors}{arm_key}
</mujoco>
"""


def port_frame(sign):
  """X_SF of the left (sign -1) or right (+1) port (src/training_box.cc): the
  right arm is the left one turned 180 deg about the vertical through the
  target, so that the arms stand mirrored on opposite sides of the box."""
  p = np.array([sign * 0.2 * math.sin(math.pi / 6), 0.0, 0.2 * math.cos(math.pi / 6)])
  z = p / np.linalg.norm(p)
  x = np.cross([0, 1.0, 0], z) if sign < 0 else np.cross(z, [0, 1.0, 0])
  x /= np.linalg.norm(x)
  R = np.column_stack([x, np.cross(z, x), z])
  return R, p


def _look_at_matrix(eye, target, up=(0, 0, 1.0)):
  f = np.asarray(target, float) - np.asarray(eye, float)
  f /= np.linalg.norm(f)
  x = np.cross(f, up)
  x /= np.linalg.norm(x)
  y = np.cross(x, f)
  return np.column_stack([x, y, -f])


def look_at(eye, target, up=(0, 0, 1.0)):
  """Camera quaternion: the camera looks along its -z, y up."""
  return quat_from_matrix(_look_at_matrix(eye, target, up))


# The laparoscope: a 10 mm, 30 deg angled scope through its own port in the box
# top, in front of the tools' ports (thesis 3.3.1: stationary, the target at the
# centre of the field of view). Its shaft is LAP_SHAFT_TILT from vertical, leaning
# away from the surgeon (+y); the optics look LAP_ANGLE further from vertical, so
# the view meets the target 50 deg below the horizontal from LAP_DISTANCE. Box
# top at BOX_TOP (the ports' height).
BOX_TOP = 0.2 * math.cos(math.pi / 6)
LAP_ANGLE = 30 * DEG
LAP_SHAFT_TILT = 10 * DEG
LAP_DISTANCE = 0.14
LAP_RADIUS = 0.005
LAP_OUTSIDE = 0.15  # shaft length above the port


def laparoscope_frame():
  """(tip, port, R_W,lap): the scope's body frame sits at its port, z out of the
  box along the shaft (as F for the tools); the tip is inside the box."""
  elevation = math.pi / 2 - LAP_SHAFT_TILT - LAP_ANGLE  # of the view, below horizontal
  tip = LAP_DISTANCE * np.array([0.0, -math.cos(elevation), math.sin(elevation)])
  into = np.array([0.0, math.sin(LAP_SHAFT_TILT), -math.cos(LAP_SHAFT_TILT)])  # shaft, inwards
  depth = (BOX_TOP - tip[2]) / -into[2]
  port = tip - depth * into
  z = -into
  x = np.array([1.0, 0, 0])
  return tip, port, np.column_stack([x, np.cross(z, x), z]), depth


def laparoscope_xml():
  tip, port, R, depth = laparoscope_frame()
  # Camera orientation in the scope's body frame (the camera looks along -z).
  q_cam = quat_from_matrix(R.T @ _look_at_matrix(tip, [0, 0, 0]))
  return f"""    <!-- 30 deg laparoscope through its own port (README.md, Layout): shaft
         {LAP_SHAFT_TILT / DEG:g} deg from vertical, {depth * 1e3:.0f} mm of it inside the box; the camera at
         its tip looks {LAP_ANGLE / DEG:g} deg off the shaft, at the target, from {LAP_DISTANCE * 1e3:g} mm. -->
    <body name="laparoscope" pos="{fmt(port)}" quat="{fmt(quat_from_matrix(R))}">
      <site name="laparoscope_port" pos="0 0 0" size="0.004" group="1" rgba="0 0.6 1 1"/>
      <geom name="laparoscope_port_ring" type="cylinder" size="0.009 0.003" contype="0" conaffinity="0"
            group="1" rgba="0.35 0.35 0.38 1"/>
      <geom name="laparoscope_shaft" class="box" type="capsule" size="{LAP_RADIUS}"
            fromto="0 0 {LAP_OUTSIDE:.10g} 0 0 {-depth:.10g}" rgba="0.2 0.2 0.22 1"/>
      <site name="laparoscope_tip" pos="0 0 {-depth:.10g}" size="0.002" group="1" rgba="0 0.6 1 1"/>
      <camera name="laparoscope" pos="0 0 {-depth:.10g}" quat="{fmt(q_cam)}" fovy="70"/>
    </body>
"""


# The six suturing targets, defined once for this script and for
# replay/synthetic_trial.cc (TargetSurfaceFrame): ../suturing_targets.json.
with open(os.path.join(MODEL_DIR, "suturing_targets.json")) as _f:
  TARGETS = {t["target"]: t for t in json.load(_f)["targets"]}


def target_rotation(target):
  """R_SG of suturing target 1..6: the site `target` (frame G) in the box
  frame S (= W, docs/kinematics.md, Suturing targets).

  The JSON gives the surface frame P, R_SP = (Rz(turn) Rx(tilt)) Rz(incision):
  z_P the normal, x_P the incision, y_P the stitch from entry to exit. The
  site's frame is P turned -90 deg about the normal, R_PG = Rz(-90 deg)
  (x_G = -y_P, y_G = x_P), so R_SG = Rz(turn) Rx(tilt) Rz(incision - 90 deg):
  odd targets (incision along the optical axis) have G = S on the
  horizontal, even ones G turned 90 deg."""
  def rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])

  def rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])

  t = TARGETS[target]
  return rz(t["turn_deg"] * DEG) @ rx(t["tilt_deg"] * DEG) @ rz((t["incision_deg"] - 90) * DEG)


# The suturing pad (80 x 80 x 10 mm). Tools work around the target: there the
# pad is a flex patch (PATCH x PATCH, quadratic dofs on CELLS background cells:
# 27-node cells, nodes every 3.3 mm, 1.25 mm surface vertices), bonded to its
# base and to the rigid surround (four static boxes) at its sides. Quadratic
# rather than trilinear cells: at nu = 0.45 the trilinear cell locks (8 x 8 x 1
# trilinear cells, 147 dofs, indented 1.9x the layer at 1 mm), while 3 x 3 x 1
# quadratic cells with as many dofs (150) indent 1.5x, and step twice as fast
# as the 8 x 8 x 2 trilinear patch they replace (294 dofs, 1.5x). Mass scaling: MuJoCo's contact
# softness acts in acceleration space, so the penetration a contact needs to
# carry a force scales with 1 / (node mass); at the real density (1094 kg/m^3)
# the penetration is most of a 1 mm indentation. The patch's nodes carry a
# density of 1e4 kg/m^3 (9x): penetration < 10% of the depth, its sag under
# gravity 41 um (mjcf/rtw/README.md, Tissue).
PAD = dict(size=0.08, thickness=0.01, patch=0.020, cells=(3, 3, 1), count=(17, 17, 3), dof="quadratic",
           young=6.0e4, poisson=0.45, damping=0.01, density=1.0e4,
           solref="0.002 1", solimp="0.99 0.999 0.001")
NEEDLE_RADIUS = 0.026 / math.pi


def pad_xml(R):
  """The pad: a flex patch around the target and a rigid surround."""
  t, size, patch = PAD["thickness"], PAD["size"], PAD["patch"]
  n, c = PAD["count"], PAD["cells"]
  # The pins' gridrange counts nodes: 2 per cell and axis for quadratic dofs.
  g = [2 * x for x in c] if PAD["dof"] == "quadratic" else list(c)
  spacing = [patch / (n[0] - 1), patch / (n[1] - 1), t / (n[2] - 1)]
  center = R @ np.array([0, 0, -t / 2])
  quat = fmt(quat_from_matrix(R))
  mass = PAD["density"] * patch * patch * t
  # Bottom and the four sides of the node grid are pinned (bonded).
  pins = [f"0 0 0 {g[0]} {g[1]} 0", f"0 0 0 0 {g[1]} {g[2]}", f"{g[0]} 0 0 {g[0]} {g[1]} {g[2]}",
          f"0 0 0 {g[0]} 0 {g[2]}", f"0 {g[1]} 0 {g[0]} {g[1]} {g[2]}"]
  pin_xml = "".join(f'\n        <pin gridrange="{g}"/>' for g in pins)
  # Surround: two boxes along x_S (full width) and two along y_S (patch width).
  w = (size - patch) / 4  # half-width of a surround strip
  boxes = []
  for name, pos, half in (("pad_front", (0, -(patch / 2 + w)), (size / 2, w)),
                          ("pad_back", (0, patch / 2 + w), (size / 2, w)),
                          ("pad_left", (-(patch / 2 + w), 0), (w, patch / 2)),
                          ("pad_right", (patch / 2 + w, 0), (w, patch / 2))):
    p = R @ np.array([pos[0], pos[1], -t / 2])
    boxes.append(f'      <geom name="{name}" class="pad_surround" pos="{fmt(p)}" quat="{quat}" '
                 f'size="{fmt([half[0], half[1], t / 2])}"/>')
  return f"""    <!-- The suturing pad, latex over gauze, 8 x 8 x 1 cm. Around the target a
         flex patch {patch * 1e3:g} x {patch * 1e3:g} mm: {PAD['dof']} dofs on {c[0]} x {c[1]} x {c[2]} cells ({patch / g[0] * 1e3:.3g} mm
         nodes), {n[0]} x {n[1]} x {n[2]} vertices ({patch / (n[0] - 1) * 1e3:g} mm), bonded at its bottom and sides;
         the rest of the pad is rigid (README.md, Tissue). -->
    <body name="pad_surround">
{chr(10).join(boxes)}
    </body>
    <!-- The patch's frame: the flexcomp itself is unrotated in it. MuJoCo 4.0.1
         applies a flexcomp's own quat before matching the pins' gridrange, and
         a turn about the normal pinned extra nodes (10 of the 98 free ones
         of the former trilinear patch at targets 5 and 6). -->
    <body name="pad_frame" pos="{fmt(center)}" quat="{quat}">
      <flexcomp name="pad" type="grid" dim="3" count="{n[0]} {n[1]} {n[2]}"
                spacing="{fmt(spacing)}" pos="0 0 0"
                radius="0.00005" mass="{mass:.6g}" dof="{PAD['dof']}" cellcount="{c[0]} {c[1]} {c[2]}"
                rgba="0.93 0.8 0.7 1">
        <edge equality="false"/>
        <elasticity young="{PAD['young']:g}" poisson="{PAD['poisson']}" damping="{PAD['damping']}"/>
        <contact condim="3" solref="{PAD['solref']}" solimp="{PAD['solimp']}" selfcollide="none"
                 contype="1" conaffinity="2"/>{pin_xml}
      </flexcomp>
    </body>
"""


# The training-box scenes are thin (as MuJoCo Menagerie's scene files): the
# parts every scene shares are written once, and each scene_*.xml includes
# them and holds only what depends on its suturing target. MuJoCo assembles
# the includes into one document before parsing (an included file's root
# element is dropped, its children inserted in place of the <include>; each
# file at most once per model; names relative to the main file's folder), so
# every scene compiles to the same mjModel as the single file it replaces,
# element order included (tools/compare_models.py checks that).
WORLD_FILE = "world.xml"               # every scene's: render settings, lights, floor
BOX_FILE = "training_box.xml"          # options, defaults, lights, floor
BOX_WALLS_FILE = "training_box_walls.xml"  # the box's geoms (inside its body)
BOX_ARMS_FILE = "training_box_arms.xml"    # laparoscope, overview camera, both arms
DEFAULT_SCENE = "scene.xml"            # the default scene: target 1 with both arms


def scene_name(target):
  return "scene_training_box.xml" if target == 1 else f"scene_training_box_target{target}.xml"


def training_box_xml():
  """The shared head of every training-box scene."""
  return f"""<!-- The training box's shared setting, included by every scene_training_box*.xml
     and scene_bimanual.xml, first: options, defaults, and world.xml (render
     settings, lights, floor).
     Generated by tools/generate.py; see README.md. SI units, radians. -->
<mujoco model="rtw_training_box">
  <compiler angle="radian" autolimits="true"/>
  <!-- discrete: flex elasticity is integrated implicitly (MuJoCo 4). -->
  <option timestep="0.001" integrator="discrete" cone="elliptic" impratio="1"/>

  <default>
    <default class="box">
      <geom type="box" contype="1" conaffinity="2" rgba="0.9 0.9 0.85 1" group="1"/>
    </default>
    <default class="pad_surround">
      <geom type="box" contype="1" conaffinity="2" rgba="0.93 0.8 0.7 1" group="1"/>
    </default>
    <default class="needle">
      <!-- Contact as stiff as the pad's: MuJoCo mixes the two geoms' solref and
           solimp, and the default (0.02 s) let a 0.1 g needle pressed with 0.6 N
           sink through the patch's surface. -->
      <geom type="capsule" size="0.00035" contype="1" conaffinity="3" condim="4"
            solref="0.002 1" solimp="0.99 0.999 0.001"
            friction="1.0 0.02 0.001" density="7900" rgba="0.75 0.75 0.8 1"/>
    </default>
  </default>

  <include file="{WORLD_FILE}"/>
</mujoco>
"""


def world_xml():
  """What every scene shares (the training box's and the palpation's):
  off-screen render size, shadows, the floor and the two lights."""
  return """<!-- The world every rtwin scene shares, included by training_box.xml and
     palpation_block.xml: the off-screen render size and shadow quality, the
     floor (0.45 m below the origin) with its texture, and the two lights.
     Generated by tools/generate.py; see README.md. SI units. -->
<mujoco>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.3 0.32 0.35" rgb2="0.25 0.27 0.3" width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.05"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.2 -0.4 0.8" dir="-0.2 0.4 -0.8" directional="true" diffuse="0.7 0.7 0.7"/>
    <light name="lamp" pos="0 -0.1 0.16" dir="0 0.3 -1" cutoff="60" diffuse="0.6 0.6 0.55"/>
    <geom name="floor" type="plane" size="1 1 0.01" pos="0 0 -0.45" material="floor" contype="1" conaffinity="2"/>
  </worldbody>
</mujoco>
"""


def training_box_walls_xml():
  """The box's geoms, included inside the scenes' body `box` (which also
  carries the target's sites)."""
  return """<!-- The training box, 30 x 24 cm, 5 mm walls: the geoms of the body `box`
     (included inside it by the scenes, which add the target's sites). The top
     cover with the ports is drawn but does not collide (the tools pass
     through its ports). Generated by tools/generate.py; see README.md. -->
<mujoco>
  <geom name="box_floor" class="box" size="0.15 0.12 0.0025" pos="0 0 -0.0145"/>
  <geom name="box_wall_back" class="box" size="0.15 0.0025 0.095" pos="0 0.12 0.078"/>
  <geom name="box_wall_front" class="box" size="0.15 0.0025 0.03" pos="0 -0.12 0.013" rgba="0.9 0.9 0.85 0.4"/>
  <geom name="box_wall_left" class="box" size="0.0025 0.12 0.03" pos="-0.15 0 0.013"/>
  <geom name="box_wall_right" class="box" size="0.0025 0.12 0.03" pos="0.15 0 0.013"/>
  <geom name="box_top" type="box" size="0.15 0.12 0.002" pos="0 0 0.1732" contype="0" conaffinity="0"
        group="1" rgba="0.6 0.6 0.6 0.15"/>
</mujoco>
"""


def training_box_arms_xml():
  """The laparoscope, the overview camera and both arms at their ports: the
  same for every target (the ports are fixed in W)."""
  arms = []
  for name, sign in (("left", -1), ("right", 1)):
    R_SF, p_SF = port_frame(sign)
    p_SB = p_SF - R_SF @ P_BF
    arms.append(f"""    <body name="{name}_mount" pos="{fmt(p_SB)}" quat="{fmt(quat_from_matrix(R_SF))}">
      <attach model="rtw_arm" body="base" prefix="{name}_"/>
    </body>""")
  eye_over = np.array([0.35, -0.55, 0.40])
  return f"""<!-- The training box's laparoscope, overview camera and both RTW slave arms
     (rtw_arm.xml attached with the prefixes left_ and right_) at their ports,
     X_WB = X_WF X_BF^-1 (README.md, Training box): the same for every target.
     Included by the scenes after their target-dependent bodies.
     Generated by tools/generate.py; see README.md. SI units, radians. -->
<mujoco>
  <worldbody>
{laparoscope_xml()}    <camera name="overview" pos="{fmt(eye_over)}" quat="{fmt(look_at(eye_over, [0, 0, 0.03]))}" fovy="45"/>
{chr(10).join(arms)}
  </worldbody>
</mujoco>
"""


def scene_xml(target, key_qpos=None, pad=True, default=False):
  """A thin scene: the shared files included, the target's sites, pad and
  needle posed on the target frame S, and the home keyframe. default: the
  header of scene.xml, the default scene (target 1; the same model as
  scene_training_box.xml: it cannot include that file, see the arm's asset)."""
  R = target_rotation(target)
  # Needle: a 26 mm semicircle of capsules, lying on the pad beside the target.
  segs = []
  k = 8
  for j in range(k):
    a0, a1 = math.pi * j / k, math.pi * (j + 1) / k
    p0 = [NEEDLE_RADIUS * math.cos(a0), NEEDLE_RADIUS * math.sin(a0), 0]
    p1 = [NEEDLE_RADIUS * math.cos(a1), NEEDLE_RADIUS * math.sin(a1), 0]
    segs.append(f'        <geom class="needle" fromto="{fmt(p0)} {fmt(p1)}"/>')
  # Beside the target on the pad's surround, along y_G: behind it on
  # horizontal targets, on the upper side of tilted ones where y_G climbs
  # the slope (the lower side is inside the box floor), else on -y_G.
  needle_side = 0.02 if target in (1, 2) or R[2, 1] > 1e-9 else -0.02
  needle_pos = R @ np.array([0.0, needle_side, 0.0006])
  pad_block = pad_xml(R) if pad else ""
  key = ""
  if key_qpos is not None:
    key = f"""
  <keyframe>
    <!-- home: both arms with the tool tips {SCENE_HOME_RETRACT * 1e3:g} mm back from the target
         along the port axes (nothing touches, the wrists move freely), every equality
         constraint satisfied; no actuator effort. -->
    <key name="home" qpos="{fmt_exact(key_qpos)}" ctrl="{' '.join(['0'] * 14)}"/>
  </keyframe>"""
  what = "the target's sites, the pad and the needle" if pad else "the target's sites and the needle (no pad)"
  title = f"Training box with both RTW slave arms, suturing target {target}{'' if pad else ', without the pad'}."
  if default:
    title = (f"The default scene (as MuJoCo Menagerie's scene.xml), loaded by rtwin's commands\n"
             f"     when none is given: the training box with both RTW slave arms at suturing\n"
             f"     target {target}, the same model as {scene_name(target)}.")
  return f"""<!-- {title}
     Generated by tools/generate.py; see README.md. SI units, radians.
     World frame W: target 1 at the origin, z up, x from the left port to the
     right port, y away from the laparoscope.
     The shared parts are included: {BOX_FILE} (options, defaults,
     lights, floor), {BOX_WALLS_FILE} (the box), {BOX_ARMS_FILE}
     (laparoscope, cameras, both arms at their ports). This file holds what
     depends on the target: {what},
     posed on the target (site target, frame G: docs/kinematics.md, Suturing
     targets), and the home keyframe. -->
<mujoco model="rtw_training_box_target{target}">
  <include file="{BOX_FILE}"/>

  <!-- The arm, attached twice by {BOX_ARMS_FILE}. Declared here, in the main
       file: MuJoCo 4.0.1 resolves the file of a <model> inside an included
       file against the main file's folder twice, which breaks relative paths. -->
  <asset>
    <model name="rtw_arm" file="rtw_arm.xml"/>
  </asset>

  <worldbody>
    <body name="box">
      <include file="{BOX_WALLS_FILE}"/>
      <site name="target" pos="0 0 0" quat="{fmt(quat_from_matrix(R))}" size="0.0015" group="1" rgba="1 0 0 1"/>
      <site name="entry" pos="{fmt(R @ [0.005, 0, 0])}" size="0.0015" group="1" rgba="0 0 1 1"/>
      <site name="exit" pos="{fmt(R @ [-0.005, 0, 0])}" size="0.0015" group="1" rgba="0 0 1 1"/>
    </body>
{pad_block}    <body name="needle" pos="{fmt(needle_pos)}" quat="{fmt(quat_from_matrix(R))}">
      <freejoint name="needle"/>
{chr(10).join(segs)}
    </body>
  </worldbody>

  <include file="{BOX_ARMS_FILE}"/>{key}
</mujoco>
"""


def write(path, text):
  tmp = path + ".tmp"
  with open(tmp, "w") as f:
    f.write(text)
  os.replace(tmp, path)
  print("wrote", os.path.relpath(path))


def home_qpos(mujoco, model, retract=HOME_RETRACT):
  """qpos of the arm alone with the grasper tip `retract` up the shaft from
  the zero configuration (the shaft keeps its direction through the port),
  every equality satisfied: Gauss-Newton on the equality residuals and the tip
  position over the arm's joints, wrist, jaws and motors held at zero."""
  data = mujoco.MjData(model)
  data.qpos[:] = model.qpos0
  tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tool_tip")
  mujoco.mj_forward(model, data)
  target = data.site_xpos[tip] + np.array([0, 0, retract])
  held = {"gross_rotation", "wrist_yaw", "wrist_roll", "jaw_left", "jaw_right",
          "wrist_motor1", "wrist_motor2", "wrist_motor3"}
  free = [model.jnt_dofadr[j] for j in range(model.njnt) if model.joint(j).name not in held]
  assert model.nq == model.nv  # hinges and slides only
  jac = np.zeros((3, model.nv))
  for _ in range(50):
    mujoco.mj_forward(model, data)
    rows = data.efc_type[:data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    J_eq = data.efc_J[:data.nefc * model.nv].reshape(data.nefc, model.nv)[rows]
    r_eq = data.efc_pos[:data.nefc][rows]
    mujoco.mj_jacSite(model, data, jac, None, tip)
    J = np.vstack([J_eq, jac])[:, free]
    r = np.concatenate([r_eq, data.site_xpos[tip] - target])
    if np.abs(r).max() < 1e-15:
      break
    data.qpos[free] -= np.linalg.lstsq(J, r, rcond=None)[0]
  assert np.abs(r).max() < 1e-12, r
  return data.qpos.copy()


def scene_home(mujoco, scene, arm, arm_home):
  """Scene qpos0 with both arms at `arm_home` (joints matched by name)."""
  q = scene.qpos0.copy()
  for prefix in ("left_", "right_"):
    for j in range(arm.njnt):
      k = mujoco.mj_name2id(scene, mujoco.mjtObj.mjOBJ_JOINT, prefix + arm.joint(j).name)
      q[scene.jnt_qposadr[k]] = arm_home[arm.jnt_qposadr[j]]
  return q


def write_all(out):
  """Writes this module's model files into the folder `out`."""
  import mujoco  # only for the keyframes
  arm_path = os.path.join(out, "rtw_arm.xml")
  write(arm_path, arm_xml())
  arm = mujoco.MjModel.from_xml_path(arm_path)
  arm.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
  arm_home = home_qpos(mujoco, arm)
  write(arm_path, arm_xml(key_qpos=arm_home))
  scene_arm_home = home_qpos(mujoco, arm, SCENE_HOME_RETRACT)
  write(os.path.join(out, WORLD_FILE), world_xml())
  write(os.path.join(out, BOX_FILE), training_box_xml())
  write(os.path.join(out, BOX_WALLS_FILE), training_box_walls_xml())
  write(os.path.join(out, BOX_ARMS_FILE), training_box_arms_xml())
  for target in range(1, 7):
    path = os.path.join(out, scene_name(target))
    write(path, scene_xml(target))
    model = mujoco.MjModel.from_xml_path(path)
    write(path, scene_xml(target, key_qpos=scene_home(mujoco, model, arm, scene_arm_home)))
    if target == 1:
      write(os.path.join(out, DEFAULT_SCENE), scene_xml(
          target, key_qpos=scene_home(mujoco, model, arm, scene_arm_home), default=True))
  # Both arms without the pad (benchmarks and tests that do not need tissue).
  path = os.path.join(out, "scene_bimanual.xml")
  write(path, scene_xml(1, pad=False))
  model = mujoco.MjModel.from_xml_path(path)
  write(path, scene_xml(1, key_qpos=scene_home(mujoco, model, arm, scene_arm_home), pad=False))
