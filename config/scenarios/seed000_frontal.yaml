# Seed 000 ("Attitude Error and Contact Influencing Characteristic Analysis for a Composite
# Docking Test Platform"), Table 1, frontal impact, in vertical docking (the seed's only simulated
# case, §2 and §4.2): the active motion simulator fixed, the moving mass the passive motion
# simulator with the passive docking mechanism (Table 2 rows 2-5); locking jaws closing at
# 0.01 m/s; Hertz contact with K from the two materials (eq. 12-13) and Hunt-Crossley damping.
# Table 1's angles: psi about the docking axis (z), theta about y, phi about x (fixed axes,
# rpy_rad = [phi, theta, psi]). docs/scenarios.md.
name: seed-000 three-jaw frontal impact
source: "seed 000 Table 1 (Frontal Impact: X 0, Y 0, Z 50 mm, psi 5 deg), Table 2"
rig: ../validation.yaml
set:
  - compensation.mode=predict
  # Order 2: chosen when the passive was the 2 kg mechanism alone, whose sensor noise the order-3
  # predictor's jerk turned into leg accelerations of 170 m/s^2 before any contact; kept for the
  # 66.7 kg body (docs/scenarios.md).
  - compensation.predictor_order=2
  - executive.safety.leg_accel_mps2=100.0
  - executive.safety.leg_jerk_mps3=1.0e6
spacecraft:
  # Vertical docking (seed 000 §2: "the location of the active motion simulator was fixed"; §4.2:
  # "the mass of the moving object is the equivalent mass of the passive motion simulator and the
  # passive docking mechanism"). The model has no fixed body: the active (its docking mechanism,
  # 12.9 kg in Table 2, on the fixed simulator) stands for the fixed simulator as a body heavy
  # enough that its motion is negligible, 1e5 kg and 1e5 kg m^2: the relative mass
  # 66.7 * 1e5 / (1e5 + 66.7) = 66.656 kg is 0.067 % below the passive's 66.7 kg, the relative
  # rotational inertia 0.004-0.015 % below the passive's.
  active:
    mass_kg: 1.0e5
    inertia_kgm2: [[1.0e5, 0.0, 0.0], [0.0, 1.0e5, 0.0], [0.0, 0.0, 1.0e5]]
    port_in_body: {position_m: [0.0, 0.0, 0.1], rpy_rad: [0.0, 0.0, 0.0]}
  # The equivalent body of Table 2's rows 2-5: passive docking mechanism 2 kg (0.198, 0.198,
  # 0.285), mandrel balancing assembly 25 kg (2.25, 2.25, 5.635), end-effector 21.2 kg (1.96,
  # 1.96, 4.79), rotating hanger 18.5 kg (0, 0, 3.95): 66.7 kg, Ix = Iy = 4.408, Iz = 14.66
  # kg m^2 (each part's inertia as Table 2 gives it, summed: the table's axes taken as common,
  # no parallel-axis terms, the paper gives no offsets). Iz > Ix + Iy: the hanger turns only about
  # z, so this is an assembly's (a gimbal's) inertia, not one rigid body's (assembly_inertia).
  # Ports 0.1 m from the centres of mass (dockhil's choice; the paper gives none).
  passive:
    mass_kg: 66.7
    inertia_kgm2: [[4.408, 0.0, 0.0], [0.0, 4.408, 0.0], [0.0, 0.0, 14.66]]
    assembly_inertia: true
    port_in_body: {position_m: [0.0, 0.0, -0.1], rpy_rad: [0.0, 0.0, 0.0]}
initial:
  P_in_A: {position_m: [0.0, 0.0, 0.05], rpy_rad: [0.0000000000, 0.0000000000, 0.0872664626]}
  twist_in_A: {linear_mps: [0.0, 0.0, 0.0], angular_radps: [0.0, 0.0, 0.0]}
duration_s: 7.0
platform_home_P_in_A: {position_m: [0.0, 0.0, 0.025], rpy_rad: [0.0, 0.0, 0.0]}
contact:
  model: geometric
  law:
    type: hunt_crossley           # K from the materials and radii (eq. 13)
    alpha_s_per_m: 15.0           # 3 (1 - e) / (2 v): e = 0.9 at 0.01 m/s
    friction_mu: 0.2
  active: {file: mechanisms/seed000_active.yaml}
  passive: {file: mechanisms/seed000_passive.yaml}
capture:
  # Mated: the matching surfaces together, the passive's port at the active's.
  point_in_A: [0.0, 0.0, 0.0]
  point_in_P: [0.0, 0.0, 0.0]
  radius_m: 0.002
  # Held, not passing (seed 000 §4.2: "the docking is completed"): P must stay within the 2 mm
  # for dwell_s, the capture timed at the stay's start. A body at the seed's closing speed (the
  # jaws' 0.01 m/s) that rebounds without being held spends 2 x 2 mm / 0.01 m/s = 0.4 s within
  # the radius; 0.5 s is longer than such a pass (docs/scenarios.md).
  dwell_s: 0.5
  end_after_s: 0.5
# The interference check of the run (the keys of executive.safety.interference; docs/safety.md):
# the legs, the plates and both mechanisms (`mechanisms: true`: the jaws hanging from the frame,
# each checked over its whole closing travel, the V-grooves on the top).
interference:
  min_clearance_m: 0.02
  leg_radius_m: 0.03
  top_plate: {radius_m: 0.65, thickness_m: 0.04}
  base_plate: {radius_m: 1.05, thickness_m: 0.05}
  mechanisms: true
figures:
  - {quantity: captured, equals: true, source: "seed 000 §4.2: the docking is completed"}
  # The seed gives no residual-attitude figure: 0.5 deg is dockhil's criterion for "corrected".
  - {quantity: final_angle_deg, max: 0.5, criterion: dockhil, source: "seed 000 §4.2: the jaws correct the attitude deviation (frontal: the three jaws load alike)"}
