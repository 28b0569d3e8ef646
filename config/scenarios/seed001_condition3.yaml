# Seed 001 ("Dynamic Performance Analysis of Capture and Separation Process for a Microsatellite
# Docking Device"), Table 2, calculation condition 3: closing speed 0.05 m/s, lateral deviation
# 0.0 m, yaw 2.0 deg, pitch 2.0 deg, relative angular velocity 0.8 deg/s; 1000 kg
# active and 500 kg passive spacecraft, 560 N thrust on the active one, buffer 5e4 N/m installed
# 0.29 m ahead of the active port. docs/scenarios.md says what is dockhil's own choice.
name: seed-001 probe-cone capture, condition 3
source: seed 001 Table 2, condition 3
rig: rigs/seed001.yaml        # ../validation.yaml with the drives' following window for 0.5 m/s
set:
  # Prediction only: the lead filter turns the run's start (the platform at rest, the bodies
  # closing) into a velocity step of the legs (0.63 m/s at 0.05 m/s, beyond the URDF's 0.5 m/s;
  # the seed-002 device's approach ramp does not apply to a geometric contact; docs/scenarios.md).
  - compensation.mode=predict
  # The order-3 predictor's jerk is the backward difference of the acceleration: over the 18.9 ms
  # horizon a force step dF makes a leg acceleration of ~1100 dF/mu m/s^2 (mu = 333 kg here: a
  # 30 N step is 100 m/s^2); order 2 makes it ~180 dF/mu (docs/scenarios.md).
  - compensation.predictor_order=2
  # The reference's sensor (650 N at 50 counts per N, 200 N m at 160 per N m, int16) is too small
  # in force for the probe-cone contact: a 2000 N sensor whose counts span it (+-2048 N at 16 /N;
  # the configuration refuses counts that do not), and the same quanta in process.
  - can.sensor.counts_per_N=16.0
  - can.sensor.counts_per_Nm=160.0
  - sensor.quantum_force_N=0.0625
  - sensor.quantum_torque_Nm=0.00625
  - sensor.range_force_N=2000.0              # the reference's sensor carries 650 N (its 50 counts per N)
  - executive.safety.torque_warn_Nm=100.0   # the probe's lever arm: 250 N at 0.29 m is 73 N m in A
  - executive.safety.torque_stop_Nm=180.0   # below the sensor's 200 N m range
  - executive.safety.force_warn_N=1000.0    # the sensor's range is 2000 N; the reference stops at 400
  - executive.safety.force_stop_N=1500.0
  - executive.safety.leg_accel_mps2=100.0   # the reference's 20 m/s^2 is tuned for seed 002's 10 mm/s
  - executive.safety.leg_jerk_mps3=1.0e6
spacecraft:
  # Inertias are not in the paper: uniform cubes of 1.2 m (active) and 0.8 m (passive).
  active:
    mass_kg: 1000.0
    inertia_kgm2: [[240.0, 0.0, 0.0], [0.0, 240.0, 0.0], [0.0, 0.0, 240.0]]
    port_in_body: {position_m: [0.0, 0.0, 0.6], rpy_rad: [0.0, 0.0, 0.0]}
    thrust_N: [0.0, 0.0, 560.0]      # along the docking axis, towards the passive spacecraft
  passive:
    mass_kg: 500.0
    inertia_kgm2: [[53.3, 0.0, 0.0], [0.0, 53.3, 0.0], [0.0, 0.0, 53.3]]
    port_in_body: {position_m: [0.0, 0.0, -0.4], rpy_rad: [0.0, 0.0, 0.0]}
initial:
  # Table 2 holds at first contact (§4: "the docking initial condition is given based on the
  # first contact"), reached as the paper does, by a close flight phase under the 560 N thrust:
  # on the axis, the head touches the cone at z = 0.04717 m (gap query, bodies at rest); the
  # run starts 2 mm before it at 0.01612 m/s, which the thrust (0.56 m/s^2 relative) brings to
  # 0.05 m/s at the contact: v0 = sqrt(0.05^2 - 2 0.56 0.002). Yaw and pitch are the rotations
  # across the docking axis (A's y, x).
  P_in_A: {position_m: [0.0, 0.0, 0.04917], rpy_rad: [0.0349065850, 0.0349065850, 0.0]}
  twist_in_A: {linear_mps: [0.0, 0.0, -0.0161245], angular_radps: [0.0, 0.0139626340, 0.0]}
duration_s: 2.0
platform_home_P_in_A: {position_m: [0.0, 0.0, 0.1], rpy_rad: [0.0, 0.0, 0.0]}
contact:
  model: geometric
  law:
    type: linear                  # the head against the cone (the buffer is in the probe file)
    stiffness_N_per_m: 1.0e6
    damping_Ns_per_m: 0.0
    friction_mu: 0.1
  # A 20 mm head pressed into the 128-segment cone near its throat touches an arc wider than 15 deg:
  # at the default 0.26 rad it splits into groups each with the full law, and the lateral force
  # jumps when one appears (133 -> 190 N in one tick, condition 2). One group per 46 deg instead.
  merge_angle_rad: 0.8
  active: {file: mechanisms/seed001_probe.yaml}
  passive: {file: mechanisms/seed001_drogue.yaml}
# The interference check of the run (the keys of executive.safety.interference; docs/safety.md):
# the legs, the plates and both mechanisms (`mechanisms: true`: the probe hanging from the frame,
# the drogue on the top). The drogue's socket floor lies 10 mm inside the 40 mm top plate (P is
# 0.30 m above the anchor plane, the floor at z = 0.31 in P): its socket is recessed into a
# central opening of the plate, 60 mm in radius (the floor's 50 mm disc and 10 mm around it).
# The legs' radius (30 mm) and the plates (top 0.65 m x 40 mm, base 1.05 m x 50 mm) are the
# platform URDF's collision geometry (config/stewart.urdf); a key here would override its part.
interference:
  min_clearance_m: 0.02
  top_plate: {opening_radius_m: 0.06}
  mechanisms: true
capture:
  # The probe head past the throat, in the latch socket.
  point_in_A: [0.0, 0.0, 0.29]
  point_in_P: [0.0, 0.0, 0.28]
  radius_m: 0.015
  # After capture (seed 001 §2: the locks hold the two mechanisms, and are unlocked for the
  # separation): the latch closes at capture in the plant (in process and in the virtual rig),
  # holds the head where it caught it (a spring-damper, no preload) for release_after_s, then
  # opens; the executive's stop follows end_after_s after capture: brake, centre, back out 0.05 m
  # along the drogue's axis, then home (rigs/seed001.yaml, executive.motion.separation_m).
  release_after_s: 0.2
  end_after_s: 0.25
  latch: {stiffness_N_per_m: 2.0e4, damping_Ns_per_m: 3.6e3, ramp_s: 0.03}   # damping ratio 0.7 on the 333 kg relative mass
figures:
  - {quantity: captured, equals: true, source: "seed 001 §4: capture completed under each condition"}
  - {quantity: capture_time_s, max: 1.0, source: "seed 001 §4: capture time < 1 s at 560 N"}
  - {quantity: peak_contact_force_N, max: 250.0, source: "seed 001 §4: max collision force < 250 N"}
  - {quantity: peak_contact_torque_Nm, max: 400.0, source: "seed 001 §4: collision torque < 400 N m"}
  - {quantity: peak_buffer_force_N, max: 300.0, source: "seed 001 §4: max buffering force < 300 N"}
  - {quantity: peak_buffer_torque_Nm, max: 200.0, source: "seed 001 §4: buffering torque < 200 N m"}
