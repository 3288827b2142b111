#pragma once
// Counts global operator new calls, so a test can assert that a loop-side call does not allocate.
// The replacement operator new/delete live in sample_validator_test.cpp (one definition per binary).
#include <cstdint>

namespace teleop::safety::probe {

/// Number of global operator new calls since the test binary started.
std::uint64_t allocations() noexcept;

}  // namespace teleop::safety::probe
