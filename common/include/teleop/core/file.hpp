#pragma once
// Files that are never seen half-written: a crash leaves the old file or the new one.
#include <string>

namespace teleop::core {

/// Writes text to path atomically: a temporary file of its own in path's directory (mkstemp, so
/// several processes or machines writing the same path at once never share one), then rename.
/// The file gets mode 0644. Throws ConfigError naming the file and the errno text.
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace teleop::core
