# Scale-out tests (docs/scale-out.md). decomp_test is pure C (label unit); the halo and streaming tests need
# MPI (label mpi) and run under mpirun on 1, 2 and 4 ranks, oversubscribed (CI boxes have few cores) and as
# root where CI runs as root. One OpenMP thread per rank: the ranks already share the cores.
msc_test(NAME unit_decomp LABELS unit mpi SOURCES ${CMAKE_CURRENT_LIST_DIR}/decomp_test.c TIMEOUT 60)

if(TARGET meniscus_mpi)
  set(MSC_MPIEXEC_EXTRA --oversubscribe --allow-run-as-root CACHE STRING
      "Extra mpiexec flags for the mpi tests (Open MPI spelling)")
  # msc_mpi_test(NAME name SOURCES a.c [b.c] RANKS 1 2 4 [TIMEOUT s]): one executable, one test per rank count
  function(msc_mpi_test)
    cmake_parse_arguments(T "" "NAME;TIMEOUT" "SOURCES;RANKS" ${ARGN})
    add_executable(${T_NAME} ${T_SOURCES})
    target_include_directories(${T_NAME} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/../common)
    target_link_libraries(${T_NAME} PRIVATE meniscus_mpi meniscus_engine)
    if(NOT T_TIMEOUT)
      set(T_TIMEOUT 120)
    endif()
    set(env "OMP_NUM_THREADS=1;OMPI_MCA_btl_vader_single_copy_mechanism=none")
    if(MENISCUS_SANITIZE)
      # Open MPI keeps allocations until exit; deep stacks so the suppressions see its libraries
      list(APPEND env "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_FUNCTION_LIST_DIR}/lsan-openmpi.supp:fast_unwind_on_malloc=0")
    endif()
    foreach(np IN LISTS T_RANKS)
      add_test(NAME ${T_NAME}_np${np}
               COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MSC_MPIEXEC_EXTRA}
                       ${MPIEXEC_PREFLAGS} $<TARGET_FILE:${T_NAME}> ${MPIEXEC_POSTFLAGS}
               WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
      # PROCESSORS: CTest -j does not start more ranks than cores at once; vader's CMA single copy needs
      # ptrace rights that containers often lack, so the shared-memory transport copies through its buffers
      set_tests_properties(${T_NAME}_np${np} PROPERTIES LABELS "mpi" TIMEOUT ${T_TIMEOUT} PROCESSORS ${np}
                           SKIP_RETURN_CODE 77
                           ENVIRONMENT "${env}")
    endforeach()
  endfunction()

  msc_mpi_test(NAME mpi_halo SOURCES ${CMAKE_CURRENT_LIST_DIR}/halo_test.c RANKS 1 2 4 TIMEOUT 120)
  msc_mpi_test(NAME mpi_stream SOURCES ${CMAKE_CURRENT_LIST_DIR}/stream_test.c RANKS 1 2 4 TIMEOUT 120)
  msc_mpi_test(NAME mpi_collect SOURCES ${CMAKE_CURRENT_LIST_DIR}/collect_test.c RANKS 1 2 4 TIMEOUT 120)
  # Grains over ranks (msc_dem_set_ranks, docs/scale-out.md section 4): 128 colliding grains driven across
  # the z slabs and a servo wall, divided over the ranks, bit-identical to the undivided DEM after every
  # advance; every grain step integrated by exactly one rank, owners changing, contacts across owners
  msc_mpi_test(NAME mpi_dem_owner SOURCES ${CMAKE_CURRENT_LIST_DIR}/dem_owner_test.c RANKS 1 2 4 TIMEOUT 120)
  target_include_directories(mpi_dem_owner PRIVATE ${CMAKE_SOURCE_DIR}/engine)
  # The CPU backend over ranks against the CPU backend on the whole lattice, scene by scene (periodic and wall
  # z faces, wetting ghosts cut by the slab faces, moving solids, volume change, one fluid): fields identical,
  # forces within 1e-11, and the bytes of the minimal exchange per step (tests/mpi/backend_test.c)
  msc_mpi_test(NAME mpi_backend SOURCES ${CMAKE_CURRENT_LIST_DIR}/backend_test.c RANKS 1 2 4 TIMEOUT 300)
  # not a test: wall time per step and the share spent waiting for the halo (bench/RESULTS.md)
  add_executable(mpi_backend_bench ${CMAKE_CURRENT_LIST_DIR}/backend_bench.c)
  target_include_directories(mpi_backend_bench PRIVATE ${CMAKE_CURRENT_LIST_DIR}/../common)
  target_link_libraries(mpi_backend_bench PRIVATE meniscus_mpi meniscus_engine)
  # The moving sphere (re-solidings every 11 steps) over 2 and 4 ranks: identical to one rank since the
  # booking of covered cells is chained over the ranks in z order (docs/stability.md item 19)
  foreach(np 2 4)
    add_test(NAME mpi_backend_moving_np${np}
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MSC_MPIEXEC_EXTRA} ${MPIEXEC_PREFLAGS}
                     $<TARGET_FILE:mpi_backend> ${MPIEXEC_POSTFLAGS} --moving)
    set_tests_properties(mpi_backend_moving_np${np} PROPERTIES LABELS "mpi" TIMEOUT 300
                         PROCESSORS ${np} SKIP_RETURN_CODE 77
                         ENVIRONMENT "OMP_NUM_THREADS=1;OMPI_MCA_btl_vader_single_copy_mechanism=none")
  endforeach()

  # One job over 1, 2 and 4 ranks against `meniscus run` (tests/mpi/ranks_identical.sh). Fields, cell sums
  # (added in a chain over the ranks in z order) and everything derived from them must be identical. Force and
  # torque sums over boundary links are added per rank, then in rank order: recursive summation of n terms
  # changes by at most (n - 1) eps sum|terms|; with ~2000 links per grain and sum|terms| <~ 10 |F| (pressure
  # on both sides cancels) that is ~4e-12 of the largest value, so they must agree within 1e-11 of it.
  string(REPLACE ";" " " msc_mpiexec_extra "${MSC_MPIEXEC_EXTRA}")
  set(msc_ranks_env "MSC_SOURCE_DIR=${CMAKE_SOURCE_DIR};MSC_BUILD_DIR=${CMAKE_BINARY_DIR};MSC_PYTHON=${MSC_PYTHON}"
      "MSC_MPIEXEC=${MPIEXEC_EXECUTABLE};MSC_MPIEXEC_EXTRA=${msc_mpiexec_extra}")
  add_test(NAME mpi_ranks_laplace_drop
           COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/ranks_identical.sh ${CMAKE_CURRENT_LIST_DIR}/specs/laplace-drop.json)
  # The equilibrium residual is per_ref max|F - F_prev| / max|F| (engine/protocol/stages.c): forces that
  # agree within 1e-11 of the largest move it by at most per_ref (2 + r) 1e-11, with per_ref = 200 / 50
  # steps a window and r <= 1: 1.2e-10 of its largest value (1, the first record's).
  add_test(NAME mpi_ranks_doublet
           COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/ranks_identical.sh ${CMAKE_CURRENT_LIST_DIR}/specs/doublet.json
                   --rel 1e-11 --sums grains/force grains/torque stages/force stages/torque
                   series/residual=1.2e-10)
  # A small wet assembly: 4 fixed grains cut by the slab boundaries, 3 bridges, a condensation increment (the
  # volume operator's sums are chained over the ranks too, so it adds exactly the single-rank volume).
  add_test(NAME mpi_ranks_wet_assembly
           COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/ranks_identical.sh ${CMAKE_CURRENT_LIST_DIR}/specs/wet-assembly.json
                   --rel 1e-11 --sums grains/force grains/torque stages/force stages/torque
                   series/residual=1.2e-10)
  # A free grain whose centre crosses the slab boundary at z = 12 (200 steps take it from z = 11 to 13.8 cells)
  # while it drives the fluid, and so changes owner (docs/scale-out.md section 4): its owner integrates it from
  # the forces reduced to it and the DEM state is gathered to every rank after each step, so the trajectory
  # carries the force sums' rounding (<= 1e-11 of the largest force, above) into the bounce-back wall velocity,
  # and every field and series value follows it linearly: all values must agree within 1e-10 of the largest of
  # their column (measured: 1e-13; a wrong halo or a link counted twice gives >= 1e-4).
  add_test(NAME mpi_ranks_moving_grain
           COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/ranks_identical.sh ${CMAKE_CURRENT_LIST_DIR}/specs/moving-grain.json
                   --rel 1e-10 --sums fields grains series stages clusters stress)
  # Two free grains that collide obliquely across the slab faces in a coupled run (docs/scale-out.md section
  # 4): the pair straddles z = 12 on 2 ranks (owners 0 and 1) and spans three slabs on 4, and the struck grain
  # crosses z = 18 (a new owner) after the impact; both owners evaluate the pair (tangential spring, spin).
  # Same bound and reasoning as the moving grain (measured: positions and fields identical, forces and
  # torques within 1.4e-15 of the largest, the residual 2.5e-15).
  add_test(NAME mpi_ranks_owned_contact
           COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/ranks_identical.sh ${CMAKE_CURRENT_LIST_DIR}/specs/owned-contact.json
                   --rel 1e-10 --sums fields grains series stages clusters stress)
  set_tests_properties(mpi_ranks_owned_contact PROPERTIES LABELS "mpi" TIMEOUT 300 PROCESSORS 2
                       SKIP_RETURN_CODE 77 ENVIRONMENT "${msc_ranks_env}")
  # Many free grains (36, radius 4 cells, driven across the slab faces and the periodic wrap) in a coupled run:
  # the DEM's ghost copies within an advance, the coupling partials sent only by ranks with links of a grain,
  # the record's forces reduced to rank 0 (docs/scale-out.md section 4); bounds as the owned contact's; on 2
  # and 4 ranks the run with the DEM state gathered every sub-step (MSC_MPI_DEM_GATHER_ONLY) is identical
  add_test(NAME mpi_ranks_many_grains
           COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/ranks_identical.sh ${CMAKE_CURRENT_LIST_DIR}/specs/many-grains.json
                   --rel 1e-10 --sums fields grains series stages clusters stress)
  set_tests_properties(mpi_ranks_many_grains PROPERTIES LABELS "mpi" TIMEOUT 300 PROCESSORS 2
                       SKIP_RETURN_CODE 77 ENVIRONMENT "${msc_ranks_env};MSC_RANKS_GATHER_ONLY_TOO=1")
  # Checkpoints over ranks: stopped by SIGUSR1 and resumed on 2 and 4 ranks from the set the manifest names (a
  # torn file of the next generation beside it is ignored), bit-identical to an uninterrupted run of the same
  # rank count; a set resumed on another rank count is refused (tests/mpi/ranks_checkpoint.sh)
  add_test(NAME mpi_ranks_checkpoint
           COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/ranks_checkpoint.sh ${CMAKE_CURRENT_LIST_DIR}/specs/checkpoint.json)
  # The same with a free grain crossing the slab faces (DEM state, moving solids; was docs/stability.md Owed 20:
  # the records read the solid map the grains started with, a resume the current one)
  add_test(NAME mpi_ranks_checkpoint_moving
           COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/ranks_checkpoint.sh
                   ${CMAKE_CURRENT_LIST_DIR}/specs/checkpoint-moving.json)
  set_tests_properties(mpi_ranks_checkpoint_moving PROPERTIES LABELS "mpi" TIMEOUT 600 PROCESSORS 2
                       SKIP_RETURN_CODE 77 ENVIRONMENT "${msc_ranks_env}")
  # meniscusd runs a "ranks": 2 job through mpirun end to end; a daemon stop checkpoints a long one, whose set
  # then loses a rank's file: the next daemon starts it over and says why; then it is cancelled (server/mpi_job.c)
  add_test(NAME mpi_daemon_ranks COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/daemon_ranks.sh)
  # a 2-rank job checkpointed by a daemon stop (SIGUSR1 to mpirun) and resumed by the next daemon from its
  # checkpoint set: series and results file those of an uninterrupted run (tests/mpi/daemon_resume.sh)
  add_test(NAME mpi_daemon_resume COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/daemon_resume.sh)
  # the same through sbatch on a private single-node Slurm (server/slurm_job.c): results equal to the mpirun
  # path, RUNNING in squeue, found again after a daemon SIGTERM and SIGKILL, submitted again with --resume after
  # Slurm's SIGUSR1 checkpointed and stopped it, scancel on cancel, a job Slurm
  # forgot ends failed; skipped (77) without Debian's slurmctld/slurmd/slurm-client or root
  add_test(NAME mpi_slurm_daemon COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/slurm_daemon.sh)
  set_tests_properties(mpi_ranks_laplace_drop mpi_ranks_doublet mpi_ranks_wet_assembly mpi_ranks_moving_grain
                       mpi_ranks_checkpoint mpi_daemon_ranks mpi_daemon_resume mpi_slurm_daemon
                       PROPERTIES LABELS "mpi" TIMEOUT 300 PROCESSORS 2
                       SKIP_RETURN_CODE 77 ENVIRONMENT "${msc_ranks_env}")
  set_tests_properties(mpi_ranks_checkpoint PROPERTIES TIMEOUT 600) # 5 runs of 2 and 4 ranks, oversubscribed
endif()
