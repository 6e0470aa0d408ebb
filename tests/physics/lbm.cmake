# Issue 3: phase-field LBM verification (docs/model.md section 11). Sized for 2 idle cores (about 4 minutes for
# the group, estimated from CPU time); the timeouts leave room for a shared, loaded machine (measured 13 min
# at load average 15). Larger sweeps are in bench/lbm_sweep.c.
msc_test(NAME lbm_units_plan LABELS unit SOURCES ${CMAKE_CURRENT_LIST_DIR}/lbm_units_plan.c TIMEOUT 60)
msc_test(NAME lbm_laplace LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/lbm_laplace.c TIMEOUT 1200)
# issue 3: every selectable velocity set and collision runs the Laplace case (ratio 1000, R = 12, W = 5, 1000
# steps, 3 %), besides the default D3Q19 + D3Q7 regularised of lbm_laplace
foreach(kind "27;7;mrt" "19;15;mrt" "27;15;mrt" "19;7;bgk")
  string(REPLACE ";" "_" kname "${kind}")
  add_test(NAME lbm_laplace_d3q${kname} COMMAND lbm_laplace 1000 ${kind} 1000 12)
  set_tests_properties(lbm_laplace_d3q${kname} PROPERTIES LABELS "physics" TIMEOUT 600)
endforeach()
msc_test(NAME lbm_sessile LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/lbm_sessile.c TIMEOUT 1200)
msc_test(NAME lbm_poiseuille LABELS physics ARGS 0 0 1 1 0 1 1 SOURCES ${CMAKE_CURRENT_LIST_DIR}/lbm_poiseuille.c TIMEOUT 1200)
# mu ratio 10 as a separate test (runs in parallel with mu ratio 100): 1.48 % at 64 cells since the link-force
# solve includes the O(u F) terms (docs/model.md 3.1; it was 3.6 % and known_defect before)
add_test(NAME lbm_poiseuille_mu10 COMMAND lbm_poiseuille 0 0 1 0 0 1 0)
set_tests_properties(lbm_poiseuille_mu10 PROPERTIES LABELS "physics" TIMEOUT 1200)
msc_test(NAME lbm_sphere_drop LABELS physics ARGS 6000 1000 0 1 SOURCES ${CMAKE_CURRENT_LIST_DIR}/lbm_sphere_drop.c TIMEOUT 1200)
# 150 deg: the contact circle (2.1 cells at R = 8) is below the interface width and the drop lifts off: kept
# visible as known_defect (the resolution of the drop, not the wetting: the same 150 deg on the same kind of
# staircase sphere passes at a flat interface, lbm_sphere_interface_150, which is the issue's 150 deg check;
# R >= 24 drops run on a GPU, docs/model.md 11)
add_test(NAME lbm_sphere_drop_150 COMMAND lbm_sphere_drop 6000 1000 2 2)
set_tests_properties(lbm_sphere_drop_150 PROPERTIES LABELS "physics;known_defect" TIMEOUT 1200)
msc_test(NAME lbm_conservation LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/lbm_conservation.c TIMEOUT 1200)
msc_test(NAME lbm_forces LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/lbm_forces.c TIMEOUT 120)
# issue 3 item 4, resolvable form: a sphere (R_s = 12) held at a flat liquid-gas interface, each angle started
# from theta - 10 and theta + 10 deg, +-4 deg (tests/physics/lbm_sphere_interface.c, docs/model.md 6.2 and 11);
# 150 deg is the issue's check for the non-wetting sphere (the R = 8 drop cannot resolve it, above)
msc_test(NAME lbm_sphere_interface LABELS physics ARGS 3 12000 0 1 SOURCES ${CMAKE_CURRENT_LIST_DIR}/lbm_sphere_interface.c TIMEOUT 1200)
add_test(NAME lbm_sphere_interface_150 COMMAND lbm_sphere_interface 3 12000 2 2)
set_tests_properties(lbm_sphere_interface_150 PROPERTIES LABELS "physics" TIMEOUT 1200)
# the same on a cylinder (quasi-2-D, R = 12; 30, 60, 90, 120, 150 deg): one contact point, so the staircase
# pinning is not averaged along a contact circle: the local check of the ghost wetting on a curved wall
add_test(NAME lbm_sphere_interface_2d COMMAND lbm_sphere_interface 2 18000)
set_tests_properties(lbm_sphere_interface_2d PROPERTIES LABELS "physics" TIMEOUT 600)
# the cylinder at R = 24, 90 deg: the pinning band does not shrink with R (86.4 / 94.3 deg from the two sides;
# the ghost's tangential sampling offset, docs/model.md 6.3, docs/stability.md Owed 18): known_defect
add_test(NAME lbm_sphere_interface_2d_r24 COMMAND lbm_sphere_interface 2 36000 2 2 24)
set_tests_properties(lbm_sphere_interface_2d_r24 PROPERTIES LABELS "physics;known_defect" TIMEOUT 900)
