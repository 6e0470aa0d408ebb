# The cluster pressure read behind the suction is continuous in phi (engine/observe/fluid_observables.h,
# msc_bulk_weight; docs/observables.md "Suction").
msc_test(NAME unit_suction_read LABELS unit SOURCES ${CMAKE_CURRENT_LIST_DIR}/suction_read_test.c TIMEOUT 60)
