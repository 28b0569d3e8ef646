# Seed 000 active docking mechanism: the tips of the three locking jaws (spheres) and three pads
# of its upper matching surface. Frame: the active port A. The jaws close at 0.01 m/s (the
# paper's lifting-platform speed) along -z, from 10 mm behind the V seats of a passive mechanism
# 50 mm away to 7 um into the seats when mated (0.060007 m, 6.0007 s): a Hertz preload of about
# 100 N a jaw (K = 5.74e9 N/m^1.5 by eq. 13, K (7e-6)^1.5 = 106 N). The jaws are driven rigidly
# (prescribed motion): 0.5 mm into the seats, as until session 9, clamped P with 29.9 kN.
# Aluminium alloy.
name: three-jaw-active
material: {youngs_modulus_Pa: 70.0e9, poisson_ratio: 0.33}
shapes:
  - {name: jaw1, type: sphere, radius_m: 0.008, pose: {position_m: [0.090000, 0.000000, 0.101314]},
     motion: {velocity_mps: [0.0, 0.0, -0.01], start_s: 0.0, stroke_m: 0.060007}}
  - {name: jaw2, type: sphere, radius_m: 0.008, pose: {position_m: [-0.045000, 0.077942, 0.101314]},
     motion: {velocity_mps: [0.0, 0.0, -0.01], start_s: 0.0, stroke_m: 0.060007}}
  - {name: jaw3, type: sphere, radius_m: 0.008, pose: {position_m: [-0.045000, -0.077942, 0.101314]},
     motion: {velocity_mps: [0.0, 0.0, -0.01], start_s: 0.0, stroke_m: 0.060007}}
  - {name: pad1, type: sphere, radius_m: 0.01, pose: {position_m: [0.030000, 0.051962, -0.01]}}
  - {name: pad2, type: sphere, radius_m: 0.01, pose: {position_m: [-0.060000, 0.000000, -0.01]}}
  - {name: pad3, type: sphere, radius_m: 0.01, pose: {position_m: [0.030000, -0.051962, -0.01]}}
