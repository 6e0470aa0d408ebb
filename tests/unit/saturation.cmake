# The sample region of S_r and theta_w (docs/observables.md, "The sample region"): grains' volume in a box
# against closed forms, seeding by target_saturation over a box, a doublet run whose S_r and theta_w are
# checked against cells counted by hand, and a seeded packing reaching its S_r over the packing's box.
msc_test(NAME unit_saturation_region LABELS unit SOURCES ${CMAKE_CURRENT_LIST_DIR}/saturation_region_test.c
         LIBS ${HDF5_C_LIBRARIES} TIMEOUT 300)
target_include_directories(unit_saturation_region PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(unit_saturation_region PRIVATE ${HDF5_DEFINITIONS})
