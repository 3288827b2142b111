#include "teleop/core/file.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "teleop/core/error.hpp"

namespace teleop::core {

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) throw ConfigError("cannot write '" + tmp + "': " + std::strerror(errno));
    out << text;
    if (!out.flush()) throw ConfigError("cannot write '" + tmp + "': " + std::strerror(errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    throw ConfigError("cannot rename '" + tmp + "' to '" + path + "': " + std::strerror(errno));
  }
}

}  // namespace teleop::core
