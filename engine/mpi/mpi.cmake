# The MPI scale-out library (docs/scale-out.md): halo exchange between subdomains, the CPU backend over ranks
# and the run over ranks. Included from the top-level CMakeLists.txt after add_subdirectory(engine), only when
# MPI was found (MENISCUS_HAVE_MPI). The planning half (engine/decomp/decomp.c, meniscus/decomp.h) and the CPU
# backend's window helpers (engine/lbm/subdomain.c) need no MPI and live in the engine library itself.
file(GLOB MSC_MPI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/*.c)
add_library(meniscus_mpi STATIC ${MSC_MPI_SOURCES})
target_include_directories(meniscus_mpi PUBLIC ${CMAKE_CURRENT_LIST_DIR}/include
                            PRIVATE ${CMAKE_CURRENT_LIST_DIR}/..)
target_link_libraries(meniscus_mpi PUBLIC meniscus_engine MPI::MPI_C)
set_target_properties(meniscus_mpi PROPERTIES POSITION_INDEPENDENT_CODE ON)

# meniscus-mpi: `meniscus run` over ranks, started by mpirun or srun (docs/scale-out.md section 8)
add_executable(meniscus-mpi ${CMAKE_CURRENT_LIST_DIR}/tool/meniscus_mpi.c)
target_link_libraries(meniscus-mpi PRIVATE meniscus_mpi meniscus_api meniscus_engine)
set_target_properties(meniscus-mpi PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
