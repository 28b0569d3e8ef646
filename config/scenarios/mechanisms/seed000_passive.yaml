# Seed 000 passive docking mechanism: three radial V-grooves at 120 deg (the guides the locking
# jaws close into; together a kinematic coupling that centres x, y and the rotation about the
# axis) and the matching surface facing the active mechanism. Frame: the passive port P (z into
# the passive side; the matching surface is the plane z = 0). Dimensions are dockhil's (the paper
# gives none): grooves 0.12 m long centred at r = 0.09 m, 90 deg included angle, bottom at
# z = 0.03 m. Titanium alloy (the paper: "aluminium alloy and titanium alloy").
name: three-jaw-passive
material: {youngs_modulus_Pa: 110.0e9, poisson_ratio: 0.34}
shapes:
  - {name: groove1a, type: box, size_m: [0.12, 0.02, 0.004], curvature_radius_m: 0.0,
     pose: {position_m: [0.090000, 0.008485, 0.035657], rpy_rad: [0.7853981634, 0.0, 0.0000000000]}}
  - {name: groove1b, type: box, size_m: [0.12, 0.02, 0.004], curvature_radius_m: 0.0,
     pose: {position_m: [0.090000, -0.008485, 0.035657], rpy_rad: [-0.7853981634, 0.0, 0.0000000000]}}
  - {name: groove2a, type: box, size_m: [0.12, 0.02, 0.004], curvature_radius_m: 0.0,
     pose: {position_m: [-0.052348, 0.073700, 0.035657], rpy_rad: [0.7853981634, 0.0, 2.0943951024]}}
  - {name: groove2b, type: box, size_m: [0.12, 0.02, 0.004], curvature_radius_m: 0.0,
     pose: {position_m: [-0.037652, 0.082185, 0.035657], rpy_rad: [-0.7853981634, 0.0, 2.0943951024]}}
  - {name: groove3a, type: box, size_m: [0.12, 0.02, 0.004], curvature_radius_m: 0.0,
     pose: {position_m: [-0.037652, -0.082185, 0.035657], rpy_rad: [0.7853981634, 0.0, 4.1887902048]}}
  - {name: groove3b, type: box, size_m: [0.12, 0.02, 0.004], curvature_radius_m: 0.0,
     pose: {position_m: [-0.052348, -0.073700, 0.035657], rpy_rad: [-0.7853981634, 0.0, 4.1887902048]}}
  - {name: matching_surface, type: box, size_m: [0.3, 0.3, 0.01], pose: {position_m: [0.0, 0.0, 0.005]}}
