# Coupled LBM-DEM physics tests (issue 5, DESIGN section 7 items 8-9): moving grains in the fluid.
msc_test(NAME couple_settling LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/couple_settling.c ARGS drag
         TIMEOUT 400)
# The reported (extrapolated) fluid force on a moving sphere is half the drag: docs/stability.md Owed.
msc_test(NAME couple_settling_reported_force LABELS "physics;known_defect"
         SOURCES ${CMAKE_CURRENT_LIST_DIR}/couple_settling.c ARGS reported 32 5 1.0 300 TIMEOUT 300)
msc_test(NAME couple_rupture LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/couple_rupture.c TIMEOUT 400)
