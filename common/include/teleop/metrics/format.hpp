#pragma once
// The short human summary of a run's metrics.json, printed after a run.
#include <nlohmann/json.hpp>

#include <string>

namespace teleop::metrics {

std::string format_summary(const nlohmann::json& metrics, const std::string& out_dir);

}  // namespace teleop::metrics
