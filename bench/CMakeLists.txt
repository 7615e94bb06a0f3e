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
