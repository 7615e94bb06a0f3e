# libFuzzer harnesses, one per reader (SINTER_BUILD_FUZZ=ON with clang: `cmake --preset fuzz`,
# then `bash tools/fuzz.sh`). The whole build is instrumented (top-level CMakeLists); fuzzing
# stays out of CI, what it found runs there as tests/test_fuzz_regressions.
foreach(name study params configuration checkpoint result)
  add_executable(fuzz_${name} harness.cpp)
  target_link_libraries(fuzz_${name} PRIVATE sinter_campaign)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_${name} PRIVATE SINTER_FUZZ_READER=${name}
    SINTER_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
endforeach()
