# Capillary bridges against the Young-Laplace oracle (DESIGN 7, items 5-6), driven through the cpu backend.
set(MSC_BRIDGE_SIM ${CMAKE_CURRENT_LIST_DIR}/bridge_sim.c ${CMAKE_CURRENT_LIST_DIR}/oracle/young_laplace.c)
add_executable(bridge_doublet_cli ${CMAKE_CURRENT_LIST_DIR}/bridge_doublet_cli.c ${MSC_BRIDGE_SIM})
target_include_directories(bridge_doublet_cli PRIVATE ${CMAKE_CURRENT_LIST_DIR} ${CMAKE_SOURCE_DIR}/engine
                           ${CMAKE_SOURCE_DIR}/tests/common)
target_link_libraries(bridge_doublet_cli PRIVATE meniscus_engine)
add_executable(bridge_triplet_cli ${CMAKE_CURRENT_LIST_DIR}/bridge_triplet_cli.c ${MSC_BRIDGE_SIM})
target_include_directories(bridge_triplet_cli PRIVATE ${CMAKE_CURRENT_LIST_DIR} ${CMAKE_SOURCE_DIR}/engine
                           ${CMAKE_SOURCE_DIR}/tests/common)
target_link_libraries(bridge_triplet_cli PRIVATE meniscus_engine)

# CI checks at small resolution (<= 90 s on 2 cores); tolerances from the sweep at that resolution (see the
# sources and bench/RESULTS.md).
msc_test(NAME physics_bridge_doublet LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/bridges_doublet.c
         ${MSC_BRIDGE_SIM} TIMEOUT 900)
target_include_directories(physics_bridge_doublet PRIVATE ${CMAKE_CURRENT_LIST_DIR})
target_compile_definitions(physics_bridge_doublet PRIVATE BRIDGE_TOL_F=0.05 BRIDGE_TOL_S=-1 BRIDGE_TOL_SPLIT=0.15)
# The suction (and again force and split) of the doublet at theta = 20 deg, where the suction is well away from
# zero (s R / sigma = 1.55; at theta = 40 it is -0.016 and only printed). 15 %: measured -9.0 % at 16 cells per
# radius (sweep in bench/RESULTS.md; the cause of the former failure was the volume the oracle was given,
# see bridges_doublet.c).
add_test(NAME physics_bridge_doublet_suction COMMAND physics_bridge_doublet 16 1.6 20 0.2 12000 0.05 0.15 0.15)
set_tests_properties(physics_bridge_doublet_suction PROPERTIES LABELS "physics" TIMEOUT 900)
msc_test(NAME physics_bridge_triplet LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/bridges_triplet.c
         ${MSC_BRIDGE_SIM} TIMEOUT 1200)
target_include_directories(physics_bridge_triplet PRIVATE ${CMAKE_CURRENT_LIST_DIR})

# The same doublet through the product (spec JSON -> `meniscus run` -> HDF5 read with h5py), against the
# oracle run as a program (bench/yl_oracle.c). Tolerances and resolution: see bridge_product.py and
# bench/RESULTS.md.
add_executable(yl_oracle ${CMAKE_SOURCE_DIR}/bench/yl_oracle.c ${CMAKE_CURRENT_LIST_DIR}/oracle/young_laplace.c
                         ${CMAKE_SOURCE_DIR}/engine/scene/error.c)
target_include_directories(yl_oracle PRIVATE ${CMAKE_CURRENT_LIST_DIR}/oracle ${CMAKE_SOURCE_DIR}/engine/include)
target_link_libraries(yl_oracle PRIVATE m)
# At 12 cells per radius (the full doublet, 58 x 30 x 30 cells, 8250-9250 steps: 208 s at load 5, 27 min at
# load 12): force within 10 % (measured -3.8 % here; -8.8 % for the octant at 12 in the sweep), split 20 % of
# |F| (measured -16.8 / +13.1 %), suction 50 % (measured -43 %: at 12 cells per radius the bridge's neck is
# about W wide and the suction is 41-43 % low on both paths; this bound only catches a wrong sign or scale, the
# 15 % suction check is physics_bridge_doublet_suction at 16 cells per radius, too slow here for the full box).
msc_script_test(NAME physics_bridge_doublet_product LABELS physics TIMEOUT 2400
                COMMAND ${MSC_PYTHON} ${CMAKE_CURRENT_LIST_DIR}/bridge_product.py --cli $<TARGET_FILE:meniscus>
                --oracle $<TARGET_FILE:yl_oracle> --cells-per-radius 12 --theta 20 --vstar 0.2 --tol-force 0.10
                --tol-suction 0.50 --tol-split 0.20)

# The sharp-volume estimator the bridge tests hand to the oracle, on drops of known volume (1 %, see the source).
msc_test(NAME physics_bridge_sharp_volume LABELS physics SOURCES ${CMAKE_CURRENT_LIST_DIR}/bridge_sharp_volume.c
         TIMEOUT 120)
