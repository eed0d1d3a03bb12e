#!/usr/bin/env python3
"""Writes the palpation experiment's MJCF files (thesis 4.6, spec teleop.md
section 7): rtw_arm_probe.xml (the RTW arm with a 20 mm hemisphere probe and a
6-axis force/torque sensor between probe and tool) and the gel scenes
scene_palpation_{8,10,12,14}.xml (+ scene_palpation.xml, the 10 mm sample).

A module of the one generator, tools/generate.py (run that): it takes the arm
(arm_xml(probe=probe_xml())) and the keyframe solver from arm_and_box.py. The
XML files are the source of truth at run time (twin/palpation.h reads the gel,
rod and probe geometry back from the compiled model by name); this module
documents how every number was derived.
"""

import math
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import arm_and_box as g  # noqa: E402

# ---- Probe (thesis 4.6.1: "a rigid plastic hemisphere of 2 cm diameter") -----
PROBE_RADIUS = 0.010
PROBE_MASS = 0.0025          # kg, 2.1 cm^3 of plastic (1200 kg/m^3)
PROBE_FRICTION = 0.3         # plastic on the latex skin (a choice)
SENSOR_ABOVE_TIP = 2 * PROBE_RADIUS  # sensor flange: the hemisphere's flat face

# ---- Gel sample (spec teleop.md 7, thesis 4.6.1) ------------------------------
GEL_LENGTH, GEL_WIDTH, GEL_DEPTH = 0.120, 0.045, 0.018
ROD_RADIUS = 0.00635 / 2     # 1/4 inch rod
ROD_FROM_WALL = 0.030        # rod axis from the end wall at -x (rod in the -x half)
ROD_DEPTHS_MM = (8, 10, 12, 14)
DEFAULT_DEPTH_MM = 10
# Modulus: the thesis gives none for GE RTV 6166; its control design uses the
# nominal environment stiffness K_e = 0.35 N/mm (eq. 4.50, spec teleop.md 4),
# the stiffness of these gel samples as the slave probe feels them. The gel's
# Young's modulus is the one for which the bonded elastic layer (Hertz with
# the thin-layer correction of Dimitriadis et al. 2002, experiments/indentation.h),
# indented by the 10 mm radius probe to NOMINAL_DEPTH, has that tangent
# stiffness dF/dd. Poisson ratio 0.45 as the pad's (trilinear cells lock at
# 0.5). Damping: Rayleigh (stiffness-proportional) 0.002 s: the scenes use
# the semi-implicit Euler integrator (less than half the discrete
# integrator's cost per step, docs/palpation.md), under which the flex's elasticity and
# damping are explicit; 0.01 s already diverged at 1 ms. The B_e = 0.05 s of
# Z_e = K_e (B_e s + 1) (eq. 4.50) is therefore not in the gel.
NOMINAL_STIFFNESS = 350.0    # N/m
NOMINAL_DEPTH = 0.003        # m
GEL_POISSON = 0.45
GEL_DAMPING = 0.002
# Discretisation: quadratic dofs on 8 x 2 x 1 background cells (15 x 22.5 x
# 18 mm; nodes = vertices 17 x 5 x 3, of which the bottom and the four walls
# are pinned: 15 x 3 x 2 free nodes, 270 dofs; 3.75 mm along the scan line).
# Few dofs on purpose: a 10 s trial at 1 ms must run faster than real time
# with the arm (docs/palpation.md). Quadratic cells lock far less at nu =
# 0.45 than trilinear ones: the force's growth with depth is the bonded
# layer's (x1.45-1.52 of it at 1-3 mm with the modulus itself, where 16 x 2 x
# 4 trilinear cells gave x2.2-3.2, 16 x 6 x 4 x1.3-1.8 at 5x the cost, and
# finer quadratic grids diverged under Euler at 1 ms).
CELLS = (8, 2, 1)
COUNT = (17, 5, 3)
DOF = "quadratic"
# The coarse cells' residual stiffening is taken out of the flex's element
# modulus: flex_young() indents the gel (mocap sphere of the probe's radius,
# away from the rod) and scales the modulus by the geometric mean of the
# bonded layer's force over the flex's at CALIBRATION_DEPTHS. The material's
# modulus (numeric gel_material, the bonded layer's) stays gel_modulus().
CALIBRATION_DEPTHS = (0.001, 0.002, 0.003)
_FLEX_YOUNG = []  # flex_young(), computed once
# Mass scaling as the pad's (generate.py PAD): 1e4 kg/m^3 on the nodes keeps
# the contact penetration a small part of the indentation.
GEL_DENSITY = 1.0e4
CONTACT = dict(solref="0.002 1", solimp="0.99 0.999 0.001")
# The gel's own contact with the probe (priority over the probe geom's, so
# MuJoCo does not mix the two). At CONTACT's values (a two-step time
# constant, impedance 0.99 from zero penetration) the equilibrium penetration
# was a few micrometres: a probe sliding in static friction over the
# tetrahedra drifted out of it, lost contact for one step and made up for it
# with twice the force in the next (18 % of the scan's steps under 0.05 N at
# 28 mm/s, 58 % at 164 mm/s). A 15 ms time constant and an impedance rising
# from 0.5 at touch to 0.999 at 0.1 mm keep every scan step in contact at
# both speeds, at about 0.09 mm of contact penetration: the force at 3 mm is
# 4 % lower (docs/palpation.md).
GEL_CONTACT = dict(solref="0.015 1", solimp="0.5 0.999 0.0001", priority="1")
BLOCK_MARGIN = 0.02          # wax block around the well (m)
PORT_HEIGHT = 0.20           # fulcrum above the gel surface centre (m)


def bonded_layer_force(young, nu, radius, h, depth):
  """haptics/contact_mechanics.cc BondedLayerForce (same formula, for the modulus)."""
  a0 = -(1.2876 - 1.4678 * nu + 1.3442 * nu * nu) / (1 - nu)
  b0 = (0.6387 - 1.0277 * nu + 1.5164 * nu * nu) / (1 - nu)
  chi = math.sqrt(radius * depth) / h
  pi = math.pi
  c = (1 - 2 * a0 / pi * chi + 4 * a0 * a0 / pi ** 2 * chi ** 2
       - 8 / pi ** 3 * (a0 ** 3 + 4 * pi ** 2 * b0 / 15) * chi ** 3
       - 16 * a0 / pi ** 4 * (a0 ** 3 + 3 * pi ** 2 * b0 / 5) * chi ** 4)
  return 4 / 3 * young / (1 - nu * nu) * math.sqrt(radius) * depth ** 1.5 * c


def gel_modulus():
  """E with dF/dd = NOMINAL_STIFFNESS at NOMINAL_DEPTH (F is linear in E)."""
  h = 1e-7
  slope = (bonded_layer_force(1.0, GEL_POISSON, PROBE_RADIUS, GEL_DEPTH, NOMINAL_DEPTH + h)
           - bonded_layer_force(1.0, GEL_POISSON, PROBE_RADIUS, GEL_DEPTH, NOMINAL_DEPTH - h)) / (2 * h)
  return NOMINAL_STIFFNESS / slope


def indent_gel(flex_young, depths=CALIBRATION_DEPTHS, x=None, rod_mm=DEFAULT_DEPTH_MM):
  """Forces (N) of a mocap sphere of the probe's radius pressed at 5 mm/s into
  the gel with the element modulus flex_young, held 0.2 s at each depth, at x
  (default: the mirror point of the rod)."""
  import mujoco
  _, bodies, flex, tendons, eqs, x_r, _ = gel_xml(rod_mm, flex_young=flex_young)
  x = -x_r if x is None else x
  xml = f"""<mujoco><option timestep="0.001" integrator="Euler" cone="elliptic"/><worldbody>
    <body name="probe" mocap="true" pos="{x:.10g} 0 {PROBE_RADIUS + 5e-4:.10g}">
      <geom name="probe" type="sphere" size="{PROBE_RADIUS}" contype="3" conaffinity="3"/></body>
{bodies}
  </worldbody><deformable>{flex}</deformable><tendon>{tendons}</tendon><equality>{eqs}</equality>
  <sensor><contact geom1="probe" data="force" reduce="netforce" num="1"/></sensor></mujoco>"""
  m = mujoco.MjModel.from_xml_string(xml)
  d = mujoco.MjData(m)
  z, out = 5e-4, []
  for depth in depths:
    while z > -depth + 1e-12:
      z = max(z - 0.005 * m.opt.timestep, -depth)
      d.mocap_pos[0] = [x, 0, PROBE_RADIUS + z]
      mujoco.mj_step(m, d)
    for _ in range(200):
      mujoco.mj_step(m, d)
    out.append(float(np.linalg.norm(d.sensordata[:3])))
  return out


def flex_young_calibrated():
  """The flex's element modulus: gel_modulus() over the cells' stiffening
  (module comment, CALIBRATION_DEPTHS), two fixed-point passes."""
  e = young = gel_modulus()
  want = [bonded_layer_force(young, GEL_POISSON, PROBE_RADIUS, GEL_DEPTH, t) for t in CALIBRATION_DEPTHS]
  for _ in range(2):
    got = indent_gel(e)
    e *= math.exp(np.mean(np.log(np.array(want) / np.array(got))))
  return float(f"{e:.6g}")


def gel_xml_flex_young():
  if not _FLEX_YOUNG:
    _FLEX_YOUNG.append(flex_young_calibrated())
  return _FLEX_YOUNG[0]


def probe_xml(tip=np.array([g.D2, 0, g.D1 - g.D4 - g.WRIST_TO_TIP])):
  """The probe body (child of wrist_roll_link, welded: no joint) and the
  sensors. The hemisphere's lowest point is the tool_tip site, so the arm's
  kinematics (wrist to tip 50 mm) is unchanged; the sensor site sits on its
  flat face, between probe and tool."""
  fmt = g.fmt
  center = tip + np.array([0, 0, PROBE_RADIUS])
  flange = tip + np.array([0, 0, SENSOR_ABOVE_TIP])
  inertia = 2 / 5 * PROBE_MASS * PROBE_RADIUS ** 2
  body = f"""
                      <!-- Palpation probe: a rigid plastic hemisphere of {2 * PROBE_RADIUS * 1e3:g} mm diameter
                           (thesis 4.6.1) on a 6-axis force/torque sensor. Its own body, so that
                           the force and torque sensors at probe_sensor measure what the tool
                           transmits to it. Collision: a sphere whose lower half is the
                           hemisphere (the upper half is inside the probe's mount). -->
                      <body name="probe" pos="{fmt(flange)}">
                        <inertial pos="{fmt(center - flange)}" mass="{PROBE_MASS:g}" diaginertia="{inertia:.4g} {inertia:.4g} {inertia:.4g}"/>
                        <site name="probe_sensor" pos="0 0 0" size="0.003"/>
                        <site name="probe_center" pos="{fmt(center - flange)}" size="0.002"/>
                        <geom class="visual" type="sphere" size="{PROBE_RADIUS}" pos="{fmt(center - flange)}" rgba="0.9 0.9 0.95 1"/>
                        <geom class="visual" type="cylinder" size="0.006 0.005" pos="0 0 0.005" material="steel"/>
                        <geom name="probe" class="collision" type="sphere" size="{PROBE_RADIUS}" pos="{fmt(center - flange)}"
                              friction="{PROBE_FRICTION} 0.005 0.0001"/>
                      </body>"""
  sensors = """

  <sensor>
    <!-- 6-axis force/torque sensor between probe and tool (thesis 4.6.1), in
         the frame of the site probe_sensor (axes of the tool frame E): what
         the tool exerts on the probe body (its weight and inertia included).
         The sensor's sampling (540 Hz), delay (6 ms), quantisation and noise
         are the teleop layer's signal model, not MuJoCo's. -->
    <force name="probe_force" site="probe_sensor"/>
    <torque name="probe_torque" site="probe_sensor"/>
    <!-- MuJoCo 4.0.1 leaves flex contacts out of the bodies' external forces
         (cfrc_ext), so probe_force does not see the gel; this contact sensor
         measures the net force of every contact on the probe geom (world
         frame, on the probe's contact partners), which ProbeForce adds back
         (twin/palpation.h). -->
    <contact name="probe_contact" geom1="probe" data="found force" reduce="netforce" num="1"/>
  </sensor>"""
  return "rtw_arm_probe", body, sensors


EULER = """  <!-- Euler, not discrete (the grasper arm's integrator): the palpation scenes
       integrate their gel explicitly (tools/generate_palpation.py), and an
       attached model with another integrator is an attach conflict. Euler
       treats joint damping implicitly too. -->
  <option integrator="Euler" timestep="0.001"/>"""


def probe_arm_xml(key_qpos=None):
  """generate.arm_xml with the probe, and the Euler integrator."""
  text = g.arm_xml(key_qpos=key_qpos, probe=probe_xml())
  start = text.index("  <!-- discrete, not implicitfast")
  end = text.index("</option>", text.index('<option integrator="discrete"', start))
  end += len("</option>")
  return text[:start] + EULER + text[end:]


def node_joint_name(i, j, k, axis):
  return f"gel_{i}_{j}_{k}_{'xyz'[axis]}"


def gel_xml(depth_mm, flex_young=None):
  """The gel flex, expanded (node bodies with named joints) so that the rod
  constraint can name the node joints, and the rod's tendons and equalities."""
  L, W, H = GEL_LENGTH, GEL_WIDTH, GEL_DEPTH
  cx, cy, cz = CELLS
  spacing = [L / (COUNT[0] - 1), W / (COUNT[1] - 1), H / (COUNT[2] - 1)]
  mass = GEL_DENSITY * L * W * H
  order = {"trilinear": 1, "quadratic": 2}[DOF]
  nx, ny, nz = order * cx, order * cy, order * cz  # last node index per axis
  pins = [f"0 0 0 {nx} {ny} 0", f"0 0 0 0 {ny} {nz}", f"{nx} 0 0 {nx} {ny} {nz}",
          f"0 0 0 {nx} 0 {nz}", f"0 {ny} 0 {nx} {ny} {nz}"]
  pin_xml = "".join(f'<pin gridrange="{p}"/>' for p in pins)
  young = gel_modulus()
  if flex_young is None:
    if not _FLEX_YOUNG:
      _FLEX_YOUNG.append(flex_young_calibrated())
    flex_young = _FLEX_YOUNG[0]
  e_flex = flex_young
  src = f"""<mujoco><option timestep="0.001" integrator="discrete"/><worldbody>
    <flexcomp name="gel" type="grid" dim="3" count="{COUNT[0]} {COUNT[1]} {COUNT[2]}"
              spacing="{g.fmt(spacing)}" pos="0 0 {-H / 2:.10g}" radius="0.00005" mass="{mass:.6g}"
              dof="{DOF}" cellcount="{cx} {cy} {cz}" rgba="0.75 0.85 0.95 0.85">
      <edge equality="false"/>
      <elasticity young="{e_flex:.6g}" poisson="{GEL_POISSON}" damping="{GEL_DAMPING}"/>
      <contact condim="3" friction="{PROBE_FRICTION} 0.005 0.0001" solref="{GEL_CONTACT['solref']}"
               solimp="{GEL_CONTACT['solimp']}" priority="{GEL_CONTACT['priority']}" selfcollide="none"
               contype="1" conaffinity="2"/>{pin_xml}
    </flexcomp></worldbody></mujoco>"""
  import mujoco
  spec = mujoco.MjSpec.from_string(src)
  spec.compile()
  root = ET.fromstring(spec.to_xml())
  bodies = root.find("worldbody").findall("body")
  for b in bodies:
    # The gel's rest shape is its moulded shape under gravity: the nodes'
    # weight is carried (gravcomp), so the scaled mass does not sag it.
    b.set("gravcomp", "1")
    _, i, j, k = b.get("name").split("_")
    joints = b.findall("joint")
    assert len(joints) == 3
    for a, jt in enumerate(joints):
      jt.set("name", node_joint_name(int(i), int(j), int(k), a))
  flex = root.find("deformable").find("flex")
  free = {tuple(int(x) for x in b.get("name").split("_")[1:]) for b in bodies}

  # Rod: across the width (y) at x_r, its top at depth_mm. The rigid, bonded
  # rod holds the gel's material line along its top still: per displacement
  # component, the trilinear interpolation of the node displacements at the
  # rod's top line (y = 0: with two cells across the width the line's
  # displacement is the centre node's, tapered to the pinned walls) is held
  # at zero by a tendon equality over the node joints.
  d = depth_mm * 1e-3
  x_r = -L / 2 + ROD_FROM_WALL

  def weights(f, n):
    """Node indices and shape-function weights (Lagrange of the dofs' order)
    at the fractional cell coordinate f on an axis of n cells."""
    c = min(int(math.floor(f + 1e-9)), n - 1)
    t = f - c
    if order == 1:
      return [(c, 1 - t), (c + 1, t)]
    return [(2 * c, 2 * (t - 0.5) * (t - 1)), (2 * c + 1, -4 * t * (t - 1)),
            (2 * c + 2, 2 * t * (t - 0.5))]

  j = ny // 2  # the node line y = 0
  terms = {}
  for i, wi in weights((x_r + L / 2) / (L / cx), cx):
    for k, wk in weights((H - d) / (H / cz), cz):
      w = wi * wk
      if abs(w) > 1e-12 and (i, j, k) in free:
        terms[(i, j, k)] = w
  assert terms, "the rod's top line has no free node"
  tendons, eqs = [], []
  for a in range(3):
    items = "".join(f'\n      <joint joint="{node_joint_name(*n, a)}" coef="{w:.10g}"/>'
                    for n, w in sorted(terms.items()))
    tendons.append(f'    <fixed name="rod_top_{"xyz"[a]}">{items}\n    </fixed>')
    eqs.append(f'    <tendon name="rod_top_{"xyz"[a]}" tendon1="rod_top_{"xyz"[a]}" '
               f'solref="{CONTACT["solref"]}" solimp="0.99 0.999 0.0001"/>')

  def text(e):
    ET.indent(e, space="  ")
    return ET.tostring(e, encoding="unicode")

  body_xml = "\n".join("    " + text(b).replace("\n", "\n    ") for b in bodies)
  flex_xml = "    " + text(flex).replace("\n", "\n    ")
  return young, body_xml, flex_xml, "\n".join(tendons), "\n".join(eqs), x_r, d


def block_xml():
  """The wax block around the well: a bottom slab and four walls, rigid."""
  L, W, H, m = GEL_LENGTH, GEL_WIDTH, GEL_DEPTH, BLOCK_MARGIN
  boxes = [("block_bottom", (0, 0, -H - 0.005), (L / 2 + m, W / 2 + m, 0.005)),
           ("block_wall_xneg", (-(L / 2 + m / 2), 0, -H / 2), (m / 2, W / 2 + m, H / 2)),
           ("block_wall_xpos", (L / 2 + m / 2, 0, -H / 2), (m / 2, W / 2 + m, H / 2)),
           ("block_wall_yneg", (0, -(W / 2 + m / 2), -H / 2), (L / 2, m / 2, H / 2)),
           ("block_wall_ypos", (0, W / 2 + m / 2, -H / 2), (L / 2, m / 2, H / 2))]
  return "\n".join(f'      <geom name="{n}" class="block" pos="{g.fmt(p)}" size="{g.fmt(s)}"/>'
                   for n, p, s in boxes)


# The palpation scenes are thin, as the training box's (generate.py): what
# every depth shares is written once and included; each scene holds its rod,
# the rod's constraint on the gel and the keyframe. The order of the elements
# (and so the compiled model) is the single file's that this replaces.
BLOCK_FILE = "palpation_block.xml"  # options, defaults, lights, floor, gel_top, wax block
GEL_FILE = "palpation_gel.xml"      # the gel's node bodies and flex


def block_file_xml():
  """The shared head of the palpation scenes."""
  L, W, H = GEL_LENGTH, GEL_WIDTH, GEL_DEPTH
  return f"""<!-- The palpation experiment's shared setting (thesis 4.6, spec teleop.md 7),
     included first by every scene_palpation*.xml: options, defaults,
     world.xml (render settings, lights, floor), the gel's top (site gel_top)
     and the wax block with the well.
     Generated by tools/generate_palpation.py; see docs/palpation.md.
     SI units, radians. World frame W: origin at the centre of the gel's top
     surface (site gel_top), z up, x along the 120 mm long axis, y across the
     width. -->
<mujoco model="rtw_palpation">
  <compiler angle="radian" autolimits="true"/>
  <!-- Euler (semi-implicit, joint damping implicit): the gel's few stiff-enough
       cells are stable explicitly at 1 ms, at less than half the cost of discrete
       (docs/palpation.md). The probe arm file says the same (attach). -->
  <option timestep="0.001" integrator="Euler" cone="elliptic" impratio="1"/>

  <default>
    <default class="block">
      <geom type="box" contype="1" conaffinity="2" rgba="0.85 0.75 0.55 1" group="1"
            solref="0.002 1" solimp="0.99 0.999 0.001"/>
    </default>
  </default>

  <!-- Render settings, lights and floor (first in the world body). -->
  <include file="{g.WORLD_FILE}"/>

  <worldbody>
    <site name="gel_top" pos="0 0 0" size="0.002" group="1" rgba="1 0 0 1"/>
    <!-- Wax block with the well ({L * 1e3:g} x {W * 1e3:g} x {H * 1e3:g} mm); the gel is bonded to its
         bottom and walls (pinned nodes). -->
    <body name="block">
{block_xml()}
    </body>
  </worldbody>
</mujoco>
"""


def gel_file_xml():
  """The gel (the same at every rod depth), included after the rod."""
  young, bodies, flex, _, _, _, _ = gel_xml(DEFAULT_DEPTH_MM)
  return f"""<!-- The palpation experiment's gel sample, included by every
     scene_palpation*.xml after its rod: the node bodies of the gel (the same
     at every rod depth) and its flex. Generated by tools/generate_palpation.py;
     see docs/palpation.md. SI units, radians. -->
<mujoco>
  <worldbody>
    <!-- Silicone gel (GE RTV 6166) with its latex skin: E = {young:.4g} Pa, nu = {GEL_POISSON}
         (element modulus {gel_xml_flex_young():.6g} Pa: the cells' stiffening taken out,
         generate_palpation.py flex_young_calibrated), Rayleigh damping {GEL_DAMPING} s; {DOF} dofs on {CELLS[0]} x {CELLS[1]} x {CELLS[2]} cells,
         {COUNT[0]} x {COUNT[1]} x {COUNT[2]} vertices (expanded from a flexcomp so the node joints
         have names). The skin is its surface: contact friction {PROBE_FRICTION}; its membrane
         stiffness is negligible (docs/palpation.md). -->
{bodies}
  </worldbody>

  <deformable>
{flex}
  </deformable>
</mujoco>
"""


def scene_xml(depth_mm, key_qpos=None):
  young, bodies, flex, tendons, eqs, x_r, d = gel_xml(depth_mm)
  shared = gel_xml(DEFAULT_DEPTH_MM)
  assert (young, bodies, flex) == shared[:3], "the gel must not depend on the rod depth"
  p_SF = np.array([0.0, 0.0, PORT_HEIGHT])
  p_SB = p_SF - g.P_BF
  L, W, H = GEL_LENGTH, GEL_WIDTH, GEL_DEPTH
  eye_lap = np.array([0.0, -0.12, 0.10])
  eye_over = np.array([0.30, -0.45, 0.35])
  key = ""
  if key_qpos is not None:
    key = f"""

  <keyframe>
    <!-- home: the arm at the arm file's home (probe tip {g.HOME_RETRACT * 1e3:g} mm above the gel
         surface on the port axis: nothing touches), every equality satisfied;
         the gel undeformed; no actuator effort. -->
    <key name="home" qpos="{g.fmt_exact(key_qpos)}" ctrl="{' '.join(['0'] * 7)}"/>
  </keyframe>"""
  return f"""<!-- Palpation experiment (thesis 4.6, spec teleop.md 7): one RTW slave arm
     with the hemisphere probe (rtw_arm_probe.xml, prefix right_) above a
     silicone gel sample with a steel rod inclusion, rod top {depth_mm} mm below
     the gel surface. Generated by tools/generate_palpation.py; see
     docs/palpation.md. SI units, radians.
     World frame W: origin at the centre of the gel's top surface (site
     gel_top), z up, x along the 120 mm long axis (site gel_top's x axis),
     y across the width; the rod runs along y at x = {x_r * 1e3:g} mm (the -x half).
     The shared parts are included: {BLOCK_FILE} (options, defaults, lights,
     floor, the wax block), {GEL_FILE} (the gel). This file holds what depends
     on the rod depth (the rod, its hold on the gel, the sample's numbers), the
     arm's placement and the home keyframe. -->
<mujoco model="rtw_palpation_{depth_mm}mm">
  <include file="{BLOCK_FILE}"/>

  <!-- The probe arm, attached below. Declared here, in the main file: MuJoCo
       4.0.1 resolves the file of a <model> inside an included file against
       the main file's folder twice, which breaks relative paths. -->
  <asset>
    <model name="rtw_arm_probe" file="rtw_arm_probe.xml"/>
  </asset>

  <custom>
    <!-- The sample as built (m): the code reads these and checks them against
         the geoms and the flex (twin/palpation.h ReadGelGeometry). -->
    <numeric name="gel_size" data="{g.fmt([L, W, H])}"/>
    <numeric name="rod_top_depth" data="{d:.10g}"/>
    <numeric name="rod_radius" data="{ROD_RADIUS:.10g}"/>
    <!-- Young's modulus (Pa) from K_e = {NOMINAL_STIFFNESS * 1e-3:g} N/mm (thesis eq. 4.50) through the
         bonded layer at {NOMINAL_DEPTH * 1e3:g} mm (generate_palpation.py gel_modulus). -->
    <numeric name="gel_material" data="{gel_modulus():.6g} {GEL_POISSON}"/>
    <!-- The flex's element modulus (Pa): gel_material's over the stiffening of its
         coarse cells, measured by indenting the flex (generate_palpation.py
         flex_young_calibrated; docs/palpation.md). -->
    <numeric name="gel_flex_young" data="{gel_xml_flex_young():.6g}"/>
    <numeric name="gel_nominal_stiffness" data="{NOMINAL_STIFFNESS:g} {NOMINAL_DEPTH:g}"/>
  </custom>

  <worldbody>
    <!-- Steel rod, 1/4 inch, across the width, its top {depth_mm} mm below the surface
         ({ROD_FROM_WALL * 1e3:g} mm from the -x end wall). The gel holds it through the
         rod_top equalities (below); its ends are embedded in the side walls. Its
         geom collides with the probe, not with the gel: a probe that squeezed
         the gel above it away would meet the rigid rod (no tunnelling). -->
    <body name="rod" pos="{x_r:.10g} 0 {-(d + ROD_RADIUS):.10g}">
      <geom name="rod" type="cylinder" size="{ROD_RADIUS:.10g} {W / 2:.10g}" quat="0.7071067811865476 0.7071067811865476 0 0"
            contype="1" conaffinity="0" group="1" rgba="0.7 0.7 0.75 1" solref="0.002 1" solimp="0.99 0.999 0.001"/>
      <site name="rod_axis" pos="0 0 0" quat="0.7071067811865476 0.7071067811865476 0 0" size="0.001" group="4"/>
    </body>
  </worldbody>

  <include file="{GEL_FILE}"/>

  <worldbody>
    <camera name="laparoscope" pos="{g.fmt(eye_lap)}" quat="{g.fmt(g.look_at(eye_lap, [0, 0, 0]))}" fovy="70"/>
    <camera name="overview" pos="{g.fmt(eye_over)}" quat="{g.fmt(g.look_at(eye_over, [0, 0, 0]))}" fovy="45"/>
    <!-- The arm's port straight above the gel centre, {PORT_HEIGHT * 1e3:g} mm up; tool pointing down. -->
    <body name="right_mount" pos="{g.fmt(p_SB)}">
      <attach model="rtw_arm_probe" body="base" prefix="right_"/>
    </body>
  </worldbody>

  <tendon>
{tendons}
  </tendon>

  <equality>
    <!-- The rod: the gel's material line at the rod's top held still. -->
{eqs}
  </equality>{key}
</mujoco>
"""


def scene_path(out, depth_mm):
  return os.path.join(out, f"scene_palpation_{depth_mm}.xml")


def write_all(out):
  """Writes this module's model files into the folder `out`."""
  import mujoco
  arm_path = os.path.join(out, "rtw_arm_probe.xml")
  g.write(arm_path, probe_arm_xml())
  arm = mujoco.MjModel.from_xml_path(arm_path)
  arm.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
  arm_home = g.home_qpos(mujoco, arm)
  g.write(arm_path, probe_arm_xml(arm_home))
  print(f"gel: E = {gel_modulus():.6g} Pa")
  g.write(os.path.join(out, g.WORLD_FILE), g.world_xml())
  g.write(os.path.join(out, BLOCK_FILE), block_file_xml())
  g.write(os.path.join(out, GEL_FILE), gel_file_xml())
  for depth in ROD_DEPTHS_MM:
    for path in ([scene_path(out, depth)] +
                 ([os.path.join(out, "scene_palpation.xml")] if depth == DEFAULT_DEPTH_MM else [])):
      g.write(path, scene_xml(depth))
      model = mujoco.MjModel.from_xml_path(path)
      q = model.qpos0.copy()
      for j in range(arm.njnt):
        k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "right_" + arm.joint(j).name)
        q[model.jnt_qposadr[k]] = arm_home[arm.jnt_qposadr[j]]
      g.write(path, scene_xml(depth, key_qpos=q))
