# One test executable per file; CTest discovers each GoogleTest case. A test that includes a
# campaign header or runs the `sinter` binary links the campaign library and waits for the
# binary; the others link only the solver (so physics tests build without the campaign code).
include(GoogleTest)
file(GLOB TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  file(READ ${src} text)
  string(FIND "${text}" "sinter/campaign" uses_campaign)
  string(FIND "${text}" "SINTER_BINARY" uses_binary)
  string(FIND "${text}" "test_campaign_util.hpp" uses_runner)  # its run_sinter needs the binary
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE SINTER_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  if(uses_campaign GREATER -1 OR uses_binary GREATER -1 OR uses_runner GREATER -1)
    target_link_libraries(${name} PRIVATE sinter_campaign GTest::gtest_main)
    target_compile_definitions(${name} PRIVATE SINTER_BINARY="$<TARGET_FILE:sinter>")
    add_dependencies(${name} sinter)
  else()
    target_link_libraries(${name} PRIVATE sinter_solver GTest::gtest_main)
  endif()
  # ctest -j2 runs two 2-thread tests on 2 cores: spinning OpenMP barriers would stall them.
  # A GTEST_SKIP shows as "Skipped" in ctest's summary, not as "Passed".
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT 900 ENVIRONMENT "OMP_WAIT_POLICY=passive"
    SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endforeach()

# The equilibrium-surface generator (tools/surfaces/, Python + Surface Evolver): a coarse case.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME surfaces.coarse_psi60
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/surfaces/test_surfaces.py)
# ~15 s of CPU (sc x2 at refinement 2, bcc at refinement 1); the wall time on a loaded shared
# machine was 5 min for the bcc case alone at load 15, hence the generous timeout.
set_tests_properties(surfaces.coarse_psi60 PROPERTIES TIMEOUT 900)

# A real one-node SLURM cluster (munged, slurmctld, slurmd on localhost) running a sharded
# campaign (docs/slurm.md); exit 77 (no root, or slurm-wlm/munge missing) shows as skipped.
add_test(NAME slurm.one_node_cluster
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/one-node-cluster.sh $<TARGET_FILE:sinter>)
set_tests_properties(slurm.one_node_cluster PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 LABELS slurm
                     ENVIRONMENT "OMP_WAIT_POLICY=passive")
