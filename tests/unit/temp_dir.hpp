#pragma once
// One scratch directory for the unit and integration tests: made fresh under /tmp, removed with its contents by the
// destructor (also when an assertion ends the test early).
#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace teleop::test_support {

struct TempDir {
  std::filesystem::path path;

  explicit TempDir(const std::string& tag = "test") {
    std::string tmpl = "/tmp/teleop-" + tag + "-XXXXXX";
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp(" + tmpl + ") failed");
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  /// DIR or DIR/sub as a string.
  std::string str(const std::string& sub = "") const { return sub.empty() ? path.string() : (path / sub).string(); }
  /// Writes `text` to DIR/name; returns its path.
  std::string file(const std::string& name, const std::string& text) const {
    const std::string p = str(name);
    std::ofstream(p) << text;
    return p;
  }
};

}  // namespace teleop::test_support
