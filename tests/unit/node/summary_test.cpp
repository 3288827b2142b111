#include "teleop/node/summary.hpp"

#include <gtest/gtest.h>

namespace core = teleop::core;
namespace node = teleop::node;

// The `cpu` key of <role>.json, by hand: 2.0 s of wall, 0.5 s of process and 0.25 s of loop-thread
// CPU over 1000 cycles are 500 and 250 µs per cycle.
TEST(SummaryBuilder, CpuKeyIsTheMeterAndItsPerCycleShare) {
  node::SummaryBuilder b(node::Role::Master);
  b.set_cpu(core::CpuUse{2.0, 0.5, 0.25}, 1000);
  const auto& c = b.json().at("cpu");
  EXPECT_DOUBLE_EQ(c.at("loop_wall_s").get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(c.at("process_cpu_s").get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(c.at("loop_thread_cpu_s").get<double>(), 0.25);
  EXPECT_DOUBLE_EQ(c.at("process_cpu_per_cycle_us").get<double>(), 500.0);
  EXPECT_DOUBLE_EQ(c.at("loop_thread_cpu_per_cycle_us").get<double>(), 250.0);
  EXPECT_EQ(c.size(), 5u);
}

// A loop that never ran a cycle (stopped before the first) divides by 1, not by 0.
TEST(SummaryBuilder, CpuPerCycleOfNoCycleIsTheTotal) {
  node::SummaryBuilder b(node::Role::Slave);
  b.set_cpu(core::CpuUse{0.01, 0.002, 0.001}, 0);
  const auto& c = b.json().at("cpu");
  EXPECT_DOUBLE_EQ(c.at("process_cpu_per_cycle_us").get<double>(), 2000.0);
  EXPECT_DOUBLE_EQ(c.at("loop_thread_cpu_per_cycle_us").get<double>(), 1000.0);
}
