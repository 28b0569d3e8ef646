# Seed 001 active docking mechanism, simplified as in the paper (§3: "the telescopic rod ... is
# simplified to a straight line segment"): the probe head as a sphere at the end of the rod, the
# buffer installed 0.29 m ahead of the active port. Frame: the active port A (z along the probe,
# towards the passive spacecraft).
# Aluminium alloy (E 70 GPa, nu 0.33). Seed 001's contact law is linear, which takes no
# material: a `material` key is for a hertz or hunt_crossley law without a stiffness (K from
# eq. 13 of seed 000) and is refused under any other law.
name: probe
shapes:
  - {name: head, type: sphere, radius_m: 0.02, pose: {position_m: [0.0, 0.0, 0.29]}}
# The buffer (seed 001 §4: "the buffer installation position in the active docking mechanism is of
# 0.29 m, and its spring stiffness coefficient is 5e4 N/m"): the head rides on it along the probe
# (A's z), in series with the head's own contact with the cone (the scenario's contact law).
# Moving part (head and inner rod), stroke and damping are dockhil's choice. The paper names a
# "buffer damping mechanism" (Table 1) but gives no value: 316 N s/m = 2 sqrt(k m), critical for
# the 0.5 kg moving part, so that it does not ring at 50 Hz and slam into its stop when the head
# leaves the wall (undamped: 259 N in one tick, condition 1); against the spacecraft's reduced mass
# (333 kg) it is light, zeta = 316 / (2 sqrt(5e4 333)) = 0.04. It lowers the collision force too
# (condition 2: 222 -> 199 N; docs/scenarios.md).
buffer:
  shapes: [head]
  axis: [0.0, 0.0, 1.0]
  stiffness_N_per_m: 5.0e4
  damping_Ns_per_m: 316.0
  mass_kg: 0.5
  stroke_m: 0.05
