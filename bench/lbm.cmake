# Issue 3 benchmarks (run by hand, bench/lbm_bench.sh): CPU throughput vs copy bandwidth, error vs run time.
add_executable(lbm_bench ${CMAKE_CURRENT_LIST_DIR}/lbm_bench.c)
# engine/lbm/cpu_state.h and step_bulk.h: the bench picks the CPU kernel variant (generic, SSE2, AVX2, AVX-512)
target_include_directories(lbm_bench PRIVATE ${CMAKE_SOURCE_DIR}/engine)
target_link_libraries(lbm_bench PRIVATE meniscus_engine)
add_executable(lbm_sweep ${CMAKE_CURRENT_LIST_DIR}/lbm_sweep.c)
target_include_directories(lbm_sweep PRIVATE ${CMAKE_SOURCE_DIR}/tests/physics ${CMAKE_SOURCE_DIR}/tests/common)
target_link_libraries(lbm_sweep PRIVATE meniscus_engine)
