# The `sinter` command line: one file per subcommand group.
file(GLOB APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(sinter ${APP_SOURCES})
target_link_libraries(sinter PRIVATE sinter_campaign CLI11::CLI11)
