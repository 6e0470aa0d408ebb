# Coupled LBM-DEM physics tests (issue 5, DESIGN section 7 items 8-9): moving grains in the fluid.
msc_test(NAME couple_settling LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/couple_settling.c ARGS drag
         TIMEOUT 400)
# The reported fluid force on a moving sphere is its drag: within 5 % of the coupling force (the exchange at
# the fluid node, which drives the DEM; couple_settling). Measured +2.3 % (docs/stability.md item 15: it was
# -49 % while the exchange's viscous flux was extrapolated to the wall point too).
msc_test(NAME couple_settling_reported_force LABELS physics
         SOURCES ${CMAKE_CURRENT_LIST_DIR}/couple_settling.c ARGS reported 32 5 1.0 300 TIMEOUT 300)
msc_test(NAME couple_rupture LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/couple_rupture.c TIMEOUT 400)
# A small wet assembly (24 grains, 72^3): packed, seeded, walls removed, stands, suction falls along a wetting
# increment once settled (docs/dem.md "Wet assemblies"; docs/stability.md Owed 16). 1950 steps, 280 s of CPU
# (2 threads): 191 s wall on two free cores (2026-12-25).
msc_script_test(NAME couple_assembly LABELS physics COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/couple_assembly.sh
                TIMEOUT 1200)
