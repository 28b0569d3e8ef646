# Seed 000 ("Attitude Error and Contact Influencing Characteristic Analysis for a Composite
# Docking Test Platform"), Table 1, frontal impact; masses and inertias of Table 2 (the active and
# passive docking mechanisms); locking jaws closing at 0.01 m/s; Hertz contact with K from the two
# materials (eq. 12-13) and Hunt-Crossley damping. Table 1's angles: psi about the docking axis
# (z), theta about y, phi about x (fixed axes, rpy_rad = [phi, theta, psi]). docs/scenarios.md.
name: seed-000 three-jaw frontal impact
source: "seed 000 Table 1 (Frontal Impact: X 0, Y 0, Z 50 mm, psi 5 deg), Table 2"
rig: ../validation.yaml
set:
  - compensation.mode=predict
  # The order-3 predictor's jerk (the backward difference of the acceleration) turns the sensor's
  # noise on these light bodies (2 kg, 0.198 kg m^2: 0.014 m/s^2 and 0.028 rad/s^2 per tick) into
  # leg accelerations of 170 m/s^2 before any contact; order 2 keeps them below 40 (docs/scenarios.md).
  - compensation.predictor_order=2
  - executive.safety.leg_accel_mps2=100.0
  - executive.safety.leg_jerk_mps3=1.0e6
spacecraft:
  # Table 2: active docking mechanism 12.9 kg (0.624, 0.827, 0.827 kg m^2), passive 2 kg
  # (0.198, 0.198, 0.285 kg m^2). The passive simulator's parts (mandrel, end-effector, hanger)
  # turn about the ball joint and are not one free body (their summed inertia fails the
  # triangle inequality): left out. Ports 0.1 m from the centres of mass (dockhil's choice).
  active:
    mass_kg: 12.9
    inertia_kgm2: [[0.827, 0.0, 0.0], [0.0, 0.827, 0.0], [0.0, 0.0, 0.624]]
    port_in_body: {position_m: [0.0, 0.0, 0.1], rpy_rad: [0.0, 0.0, 0.0]}
  passive:
    mass_kg: 2.0
    inertia_kgm2: [[0.198, 0.0, 0.0], [0.0, 0.198, 0.0], [0.0, 0.0, 0.285]]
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
  - {quantity: final_angle_deg, max: 0.5, source: "seed 000 §4.2: the jaws correct the attitude deviation (frontal: the three jaws load alike)"}
