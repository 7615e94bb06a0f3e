// libFuzzer harness of one reader (fuzz/readers.hpp), chosen by SINTER_FUZZ_READER at compile
// time (fuzz/CMakeLists.txt): only InputError may come out; anything else aborts as a finding.
#include <cstdio>
#include <cstdlib>

#include "readers.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    sinter::fuzz::SINTER_FUZZ_READER(std::string(reinterpret_cast<const char*>(data), size));
  } catch (const sinter::InputError&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "not an InputError: %s\n", e.what());
    std::abort();
  }
  return 0;
}
