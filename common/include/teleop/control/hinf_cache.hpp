#pragma once
// Start-up synthesis of the cantilever's H∞ controllers, cached per configuration: the designs
// depend only on the model form, the weights and the synthesis options, so a run computes them
// once (~1 s) and later runs with the same configuration load them from
// <cache_dir>/hinf-<hash>.json (controller matrices, γ, order). The hash is FNV-1a 64 over a
// canonical text of exactly those parameters (doubles printed with 17 significant digits), plus a
// format version. A cache file that does not parse or whose hash differs is ignored and rewritten.
// Also the text report of `teleop design hinf`: γ, order, poles and the closed-loop step figures.
#include <filesystem>
#include <string>

#include "teleop/control/cantilever_hinf.hpp"

namespace teleop::control {

/// Hex FNV-1a 64 of the synthesis-relevant parameters.
std::string hinf_config_hash(const CantileverHinfParams& p);

/// Synthesises or loads both designs; writes the cache (tmp file + rename) after a synthesis.
/// `loaded` (optional) says whether the cache was used. An empty cache_dir disables the cache.
CantileverHinfSlave make_cantilever_hinf(const CantileverHinfParams& p, const std::filesystem::path& cache_dir,
                                         bool* loaded = nullptr);

/// γ, order, controller poles per axis and the step figures of section IV-B's specs over
/// ±35 µm (y) and ±25 µm (z) on the plant `pp` (Hall estimate as feedback).
std::string format_hinf_report(CantileverHinfSlave& k, const plant::CantileverParams& pp);

}  // namespace teleop::control
