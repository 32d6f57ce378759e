#pragma once
// The InputError a call throws, for tests of what a refusal names (source, field, range).
#include <gtest/gtest.h>

#include "lapknot/common/error.hpp"

namespace lapknot::test_support {

// Fails the test when the call throws no InputError.
template <typename F>
InputError error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError";
  return InputError("", "", "");
}

}  // namespace lapknot::test_support
