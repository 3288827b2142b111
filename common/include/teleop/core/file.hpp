#pragma once
// Files that are never seen half-written: a crash leaves the old file or the new one.
#include <string>

namespace teleop::core {

/// Writes text to path atomically (path.tmp, then rename). Throws ConfigError naming the file.
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace teleop::core
