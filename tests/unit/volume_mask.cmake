# The cells the condensation operator changes (engine/lbm/volume_mask.c): the dilation against brute force, and
# change_volume leaving the haze far from every interface as it was (docs/stability.md item 22).
msc_test(NAME unit_volume_mask LABELS unit SOURCES ${CMAKE_CURRENT_LIST_DIR}/volume_mask_test.c TIMEOUT 60)
target_include_directories(unit_volume_mask PRIVATE ${CMAKE_SOURCE_DIR}/tests/physics)
