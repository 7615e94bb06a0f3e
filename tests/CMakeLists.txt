# One test executable per file; CTest discovers each GoogleTest case.
include(GoogleTest)
file(GLOB TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE sinter_campaign GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE SINTER_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    SINTER_BINARY="$<TARGET_FILE:sinter>")
  add_dependencies(${name} sinter)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endforeach()
