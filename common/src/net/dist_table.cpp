#include "teleop/net/dist_table.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <system_error>

#include "teleop/core/error.hpp"

namespace teleop::net {

namespace fs = std::filesystem;

std::vector<fs::path> tc_dist_dirs() {
  if (const char* over = std::getenv("TELEOP_TC_DIST_DIR"); over != nullptr && *over != '\0') {
    return {fs::path(over)};
  }
  std::vector<fs::path> dirs;
  if (const char* tc = std::getenv("TC_LIB_DIR"); tc != nullptr && *tc != '\0') dirs.emplace_back(tc);
  dirs.emplace_back("/usr/lib/tc");
  // Debian/Ubuntu install the tables under the multiarch triplet (x86_64-linux-gnu, aarch64-...).
  std::error_code ec;
  std::vector<fs::path> multiarch;
  for (fs::directory_iterator it("/usr/lib", ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path cand = it->path() / "tc";
    std::error_code ec2;
    if (it->path().filename().string().find("-linux-") != std::string::npos && fs::is_directory(cand, ec2)) {
      multiarch.push_back(cand);
    }
  }
  std::sort(multiarch.begin(), multiarch.end());  // directory order is not stable across filesystems
  dirs.insert(dirs.end(), multiarch.begin(), multiarch.end());
  dirs.emplace_back("/usr/lib64/tc");
  dirs.emplace_back("/usr/local/lib/tc");
  return dirs;
}

DistTable parse_dist_table(std::string_view text, std::string name, const fs::path& file) {
  DistTable d;
  d.name = std::move(name);
  d.file = file;
  d.table.reserve(4096);
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    const std::string line(text.substr(pos, eol - pos));
    pos = eol + 1;
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    const char* p = line.c_str();
    for (;;) {
      while (*p == ' ' || *p == '\t' || *p == '\r') ++p;
      if (*p == '\0') break;
      char* endp = nullptr;
      errno = 0;
      const long v = std::strtol(p, &endp, 0);
      if (endp == p) {
        throw core::ConfigError(file.string() + ":" + std::to_string(line_no) + ": distribution '" + d.name +
                                "': not an integer near '" + std::string(p).substr(0, 16) +
                                "'; allowed: integers in [-32768, 32767]");
      }
      if (errno == ERANGE || v < -32768 || v > 32767) {
        throw core::ConfigError(file.string() + ":" + std::to_string(line_no) + ": distribution '" + d.name +
                                "': value " + std::string(p, static_cast<const char*>(endp)) + " outside [-32768, 32767]");
      }
      if (d.table.size() >= kNetemDistMax) {
        throw core::ConfigError(file.string() + ":" + std::to_string(line_no) + ": distribution '" + d.name +
                                "': more than " + std::to_string(kNetemDistMax) + " entries");
      }
      d.table.push_back(static_cast<std::int16_t>(v));
      p = endp;
    }
  }
  if (d.table.empty()) {
    throw core::ConfigError(file.string() + ": distribution '" + d.name + "' has no entries");
  }
  return d;
}

DistTable load_dist_table(std::string_view name, const fs::path& dir) {
  const std::string fname = std::string(name) + ".dist";
  std::vector<fs::path> dirs = dir.empty() ? tc_dist_dirs() : std::vector<fs::path>{dir};
  std::string searched;
  for (const auto& d : dirs) {
    const fs::path f = d / fname;
    std::ifstream in(f, std::ios::binary);
    if (!in) {
      searched += (searched.empty() ? "" : ", ") + d.string();
      continue;
    }
    std::ostringstream ss;
    ss << in.rdbuf();
    return parse_dist_table(ss.str(), std::string(name), f);
  }
  throw core::ConfigError("netem distribution '" + std::string(name) + "': table " + fname + " not found in " +
                          searched + " (install iproute2's tc tables, or point TELEOP_TC_DIST_DIR at a directory "
                          "holding " + fname + ")");
}

std::int64_t tabledist(std::int64_t mu, std::int32_t sigma, std::uint32_t rnd, const DistTable* dist) noexcept {
  if (sigma <= 0) return mu;  // kernel: sigma == 0; negative jitter is rejected at parse time
  if (dist == nullptr || dist->table.empty()) {
    const std::uint32_t span = 2U * static_cast<std::uint32_t>(sigma);
    return (static_cast<std::int64_t>(rnd % span) + mu) - sigma;
  }
  const std::int64_t t = dist->table[rnd % static_cast<std::uint32_t>(dist->table.size())];
  std::int64_t x = static_cast<std::int64_t>(sigma % kNetemDistScale) * t;
  if (x >= 0) {
    x += kNetemDistScale / 2;
  } else {
    x -= kNetemDistScale / 2;
  }
  return x / kNetemDistScale + static_cast<std::int64_t>(sigma / kNetemDistScale) * t + mu;
}

}  // namespace teleop::net
