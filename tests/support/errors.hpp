#pragma once
// The message of the InputError that `f` throws, or "(no InputError)".
#include <string>

#include "sinter/types.hpp"

namespace sinter::test {

template <class F>
std::string input_error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

}  // namespace sinter::test
