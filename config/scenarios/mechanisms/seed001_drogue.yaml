# Seed 001 passive docking mechanism: the receiving cone ("an outer admission conical surface",
# eq. 3: height h, angle beta) and the latch socket behind its throat. Frame: the passive port P
# (coincides with A when mated; z into the passive spacecraft). The paper gives neither h nor beta:
# the dimensions are dockhil's. Mouth radius 0.14 m (the 0.1 m lateral deviation of Table 2,
# condition 1, plus the 20 mm head), throat 0.025 m, half-angle beta = 30 deg (a 60 deg included
# angle: a deep receiving funnel of the probe-drogue class; h = 0.115 m / tan 30 deg = 0.19919 m).
# The first version's 43.8 deg (h 0.12 m) was no better sourced and gave higher collision forces:
# the lateral speed the wall imposes is the closing speed times tan beta (docs/scenarios.md).
# Aluminium alloy (E 70 GPa, nu 0.33); not a key: seed 001's linear law takes no material.
name: drogue
shapes:
  # Mouth radius 0.14 m at z = 0.06081 m, throat radius 0.025 m at z = 0.26 m (30 deg).
  - {name: cone, type: cone_shell, radius_m: 0.14, throat_radius_m: 0.025, length_m: 0.19919, segments: 128,
     pose: {position_m: [0.0, 0.0, 0.06081]}}
  # Socket floor: the probe head rests on it when mated (head centre at z = 0.29 m). The contact
  # takes it unbounded; for the interference check (executive.safety.interference.mechanisms) it
  # is the socket's floor plate, 50 mm in radius (twice the throat's) and 20 mm thick behind the
  # face (dockhil's choice; the cone shell's stand-in there is its hull cone).
  - {name: socket_floor, type: halfspace, pose: {position_m: [0.0, 0.0, 0.31], rpy_rad: [3.141592653589793, 0.0, 0.0]},
     extent: {radius_m: 0.05, thickness_m: 0.02}}
