# DEM benchmarks (issue 5): the reference packing (3,750 grains) and its droplet seeding. Run by hand.
add_executable(dem_packing_reference ${CMAKE_CURRENT_LIST_DIR}/dem_packing_reference.c)
target_link_libraries(dem_packing_reference PRIVATE meniscus_engine)
target_include_directories(dem_packing_reference PRIVATE ${CMAKE_SOURCE_DIR}/engine)
add_executable(dem_step_bench ${CMAKE_CURRENT_LIST_DIR}/dem_step_bench.c)
target_link_libraries(dem_step_bench PRIVATE meniscus_engine)
target_include_directories(dem_step_bench PRIVATE ${CMAKE_SOURCE_DIR}/engine)
