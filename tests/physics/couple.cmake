# Coupled LBM-DEM physics tests (issue 5, DESIGN section 7 items 8-9): moving grains in the fluid.
msc_test(NAME couple_settling LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/couple_settling.c ARGS drag
         TIMEOUT 400)
# The reported fluid force on a moving sphere should be its drag; it is half of it (docs/stability.md Owed 15).
# A formula that fixed it (the exchange at the fluid node, only the pressure part moved to the wall point)
# made the static doublet bridge 1.1 % worse (16 c/R, theta 20: -5.5 % against the 5 % target), so the
# reported force keeps the full extrapolation and this stays a known defect; the DEM is driven by the
# coupling force, which is right (couple_settling, +0.03 % vs Hasimoto).
msc_test(NAME couple_settling_reported_force LABELS "physics;known_defect"
         SOURCES ${CMAKE_CURRENT_LIST_DIR}/couple_settling.c ARGS reported 32 5 1.0 300 TIMEOUT 300)
msc_test(NAME couple_rupture LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/couple_rupture.c TIMEOUT 400)
# A small wet assembly: packed, seeded, walls removed, stands, suction falls along a wetting increment
# (docs/dem.md "Wet assemblies"; docs/stability.md Owed 16).
msc_script_test(NAME couple_assembly LABELS physics COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/couple_assembly.sh
                TIMEOUT 600)
