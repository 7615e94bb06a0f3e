file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE sinter_solver benchmark::benchmark)
endforeach()
# One-off probe of the preconditioners on a packing file (not a Google Benchmark).
# The smoothed aggregation prototype lives here: measured, it lost to block-Jacobi (benchmarks 13).
add_executable(precond_probe precond_probe.cpp aggregation_preconditioner.cpp)
target_link_libraries(precond_probe PRIVATE sinter_solver)
add_executable(cg_probe cg_probe.cpp)
target_link_libraries(cg_probe PRIVATE sinter_solver)
# A resistance to relative rotation at the necks, which MODEL.md does not have (benchmarks 27).
add_executable(rolling_probe rolling_probe.cpp)
target_link_libraries(rolling_probe PRIVATE sinter_solver)
# hypre's BoomerAMG as the first solve's preconditioner (issue 11, benchmarks 26): built only
# where libhypre-dev (and its MPI) is installed; not a dependency of the solver.
find_path(HYPRE_INCLUDE_DIR HYPRE.h PATH_SUFFIXES hypre)
find_library(HYPRE_LIBRARY HYPRE)
find_package(MPI COMPONENTS CXX QUIET)
if(HYPRE_INCLUDE_DIR AND HYPRE_LIBRARY AND MPI_CXX_FOUND)
  add_executable(boomer_probe boomer_probe.cpp)
  target_include_directories(boomer_probe PRIVATE ${HYPRE_INCLUDE_DIR})
  target_link_libraries(boomer_probe PRIVATE sinter_solver ${HYPRE_LIBRARY} MPI::MPI_CXX)
endif()
