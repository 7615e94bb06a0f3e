cmake_minimum_required(VERSION 3.25)
project(sinter VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(SINTER_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SINTER_BUILD_BENCH "Build the Google Benchmark targets" ON)
option(SINTER_NATIVE "Compile for the build machine's CPU (-march=native)" OFF)
option(SINTER_BUILD_FUZZ "Build the libFuzzer harnesses in fuzz/ (clang; instruments everything)" OFF)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenMP REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(valijson REQUIRED)

# -Wno-restrict: GCC 12 false positive on std::string concatenation (GCC PR 105329).
add_compile_options(-Wall -Wextra -Wpedantic -Wno-unused-parameter -Wno-restrict)
if(SINTER_NATIVE)
  add_compile_options(-march=native)
endif()
if(SINTER_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SINTER_BUILD_FUZZ needs clang (cmake --preset fuzz)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Model version: part of every run's identity (campaign/). Bump when the physics changes results.
set(SINTER_MODEL_VERSION "7")  # 3: error-controlled steps, lever arms clamped; 4: CG tolerance 1e-3; 5: branch switch ramp; 6: Z extrapolation on open branches; 7: rotational drag 1e-4
# Where the shipped data tables live at run time (build tree first, then the install prefix).
set(SINTER_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/solver/data")

add_subdirectory(solver)
add_subdirectory(campaign)
add_subdirectory(app)

if(SINTER_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  # clang ignores law_pass.cpp's "#pragma GCC target": give that file the ISA flags instead.
  # The compiler may then use AVX-512 anywhere in that file, so a clang build runs the law pass
  # only on a CPU with AVX-512 (the fuzz harnesses never run it; tools/tsan.sh checks the CPU).
  set_source_files_properties(solver/src/law_pass.cpp DIRECTORY solver
    PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx2;-mfma")
endif()
if(SINTER_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
if(SINTER_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  endif()
endif()
