#include "teleop/core/file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "teleop/core/error.hpp"

namespace teleop::core {

namespace {

std::string errno_text() { return std::strerror(errno); }

// write(2) may write less than asked or be interrupted: loop until all of it is out.
bool write_all(int fd, const char* data, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, data, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

}  // namespace

void write_file_atomic(const std::string& path, const std::string& text) {
  // A fixed PATH.tmp would be shared by two writers of one path (two nodes given one --out, the
  // shards of a sweep on a shared disk): one's rename then finds the other's file gone.
  std::vector<char> name(path.begin(), path.end());
  const std::string suffix = ".tmp.XXXXXX";
  name.insert(name.end(), suffix.begin(), suffix.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  const std::string tmp(name.data());
  if (fd < 0) throw ConfigError("cannot write '" + path + "' (temporary '" + tmp + "'): " + errno_text());
  // mkstemp makes 0600; results are read by other users of the lab machine.
  const bool ok = ::fchmod(fd, 0644) == 0 && write_all(fd, text.data(), text.size());
  const std::string why = ok ? "" : errno_text();
  if (::close(fd) != 0 && ok) {
    const std::string close_why = errno_text();
    ::unlink(tmp.c_str());
    throw ConfigError("cannot write '" + tmp + "': " + close_why);
  }
  if (!ok) {
    ::unlink(tmp.c_str());
    throw ConfigError("cannot write '" + tmp + "': " + why);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string rename_why = errno_text();
    ::unlink(tmp.c_str());
    throw ConfigError("cannot rename '" + tmp + "' to '" + path + "': " + rename_why);
  }
}

}  // namespace teleop::core
