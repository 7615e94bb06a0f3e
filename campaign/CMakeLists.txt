# Studies, run identity, the SQLite store, scheduling, provenance: drives the solver.
file(GLOB CAMPAIGN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(sinter_campaign STATIC ${CAMPAIGN_SOURCES})
target_include_directories(sinter_campaign PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sinter_campaign PUBLIC sinter_solver nlohmann_json::nlohmann_json
  SQLite::SQLite3 fmt::fmt OpenSSL::Crypto valijson)
target_compile_definitions(sinter_campaign PUBLIC
  SINTER_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SINTER_VERSION="${PROJECT_VERSION}")
# Provenance records the real compiler flags of this build.
string(TOUPPER "${CMAKE_BUILD_TYPE}" _bt)
target_compile_definitions(sinter_campaign PRIVATE
  SINTER_CXX_FLAGS="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_bt}}")
