# The clusters' pressure sums behind the suction (engine/observe/fluid_observables.c), and the CUDA backend's
# per-cell rule for them replayed on the CPU (engine/cuda/clusters.cu, backend op cluster_sums).
msc_test(NAME unit_cluster_sums LABELS unit SOURCES ${CMAKE_CURRENT_LIST_DIR}/cluster_sums_test.c TIMEOUT 60)
