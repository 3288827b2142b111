#pragma once
// Shared by the unit tests: which key a constructor's core::ParamError names.
#include <functional>
#include <string>

#include "teleop/core/error.hpp"

/// Runs f; returns the key of the ParamError it throws, or "<no throw>".
inline std::string key_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const teleop::core::ParamError& e) {
    return e.key();
  }
  return "<no throw>";
}
