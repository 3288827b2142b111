#include "teleop/dds/security.hpp"

#include <link.h>

#include <filesystem>
#include <system_error>

#include "teleop/core/error.hpp"

namespace teleop::dds {

namespace fs = std::filesystem;

SecurityConfig security_from_dir(const std::string& dir, const std::string& identity, const std::string& key) {
  if (dir.empty()) throw core::ConfigError::at(key, "no credentials directory given");
  std::error_code ec;
  const fs::path root = fs::absolute(dir, ec);
  if (ec || !fs::is_directory(root, ec)) {
    throw core::ConfigError::at(key, "'" + dir + "' is not a directory (make one with deploy/security/make-credentials.sh)");
  }
  if (identity.empty() || identity.find('/') != std::string::npos || identity == "." || identity == "..") {
    throw core::ConfigError::at(key, "'" + identity + "' is not an identity name");
  }
  auto need = [&](const fs::path& p) {
    if (!fs::is_regular_file(p, ec)) {
      throw core::ConfigError::at(key, "missing file " + p.string() + " (identity '" + identity +
                              "'; make it with deploy/security/make-credentials.sh " + dir + " " + identity + ")");
    }
    return p.lexically_normal().string();
  };
  SecurityConfig s;
  s.identity_ca = need(root / "ca.pem");
  s.permissions_ca = s.identity_ca;
  s.governance = need(root / "governance.p7s");
  s.identity_certificate = need(root / identity / "cert.pem");
  s.private_key = need(root / identity / "key.pem");
  s.permissions = need(root / identity / "permissions.p7s");
  return s;
}

namespace {
// The path of the libddsc this process has loaded (dladdr on a function would name the
// executable for a non-PIE build, where the function's address is its PLT stub).
int find_ddsc(dl_phdr_info* info, size_t, void* out) {
  const std::string name = info->dlpi_name ? info->dlpi_name : "";
  if (name.find("/libddsc.so") == std::string::npos) return 0;
  *static_cast<std::string*>(out) = name;
  return 1;
}
}  // namespace

std::string find_security_plugin_dir() {
  std::string path;
  dl_iterate_phdr(&find_ddsc, &path);
  if (path.empty()) return {};
  std::error_code ec;
  const fs::path lib = fs::canonical(path, ec);
  if (ec) return {};
  for (const fs::path& d : {lib.parent_path() / "libddsc0debian", lib.parent_path()}) {
    if (fs::is_regular_file(d / "libdds_security_auth.so", ec) && fs::is_regular_file(d / "libdds_security_ac.so", ec) &&
        fs::is_regular_file(d / "libdds_security_crypto.so", ec)) {
      return d.string();
    }
  }
  return {};
}

}  // namespace teleop::dds
