# GPU tests (label gpu): they exit 77 (Skipped) with the reason on machines without CUDA or without a GPU.
# tests/gpu/run.sh runs them on a GPU machine together with the benchmark.
msc_test(NAME gpu_cpu_equivalence LABELS gpu SOURCES ${CMAKE_CURRENT_LIST_DIR}/cpu_gpu_compare.c TIMEOUT 900)
msc_test(NAME gpu_sanity LABELS gpu SOURCES ${CMAKE_CURRENT_LIST_DIR}/gpu_sanity.c TIMEOUT 600)
# The index algebra of in-place streaming and of the device cluster labelling, modelled on the CPU (runs
# everywhere, no GPU): tests/gpu/layout_model.py says what it checks.
msc_script_test(NAME gpu_layout_model LABELS unit TIMEOUT 120
                COMMAND ${MSC_PYTHON} ${CMAKE_CURRENT_LIST_DIR}/layout_model.py 3)
