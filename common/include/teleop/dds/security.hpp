#pragma once
// DDS Security (OMG DDS Security 1.1, Cyclone DDS 0.10 builtin plugins: PKI-DH authentication,
// permissions access control, AES-GCM-GMAC cryptography) for a participant: which files it uses
// and where the plugin libraries are. cyclone_config_xml() turns a SecurityConfig into the
// <Security> block of the domain. Credentials: deploy/security/make-credentials.sh; docs/security.md.
//
// Measured with 0.10.2 (Debian libddsc0debian): the plugins live in <libdir>/libddsc0debian/, which
// is not on Cyclone's dlopen path, so the block names them by absolute path; governance and
// permissions domain ranges are limited to 0..230 by the plugin's parser (the core allows 232);
// the plugin's XML parser rejects comments in those documents; the CA signing them needs
// keyUsage digitalSignature (else "unsuitable certificate purpose").
#include <string>

namespace teleop::dds {

/// The files of one secured participant (absolute paths) and the plugin directory.
struct SecurityConfig {
  std::string identity_ca;           ///< CA certificate that signed every identity (PEM)
  std::string identity_certificate;  ///< this participant's certificate (PEM)
  std::string private_key;           ///< its private key (PEM, not encrypted)
  std::string permissions_ca;        ///< CA that signed governance and permissions (PEM)
  std::string governance;            ///< signed governance document (S/MIME)
  std::string permissions;           ///< this participant's signed permissions (S/MIME)
  std::string plugin_dir;            ///< holds libdds_security_{auth,ac,crypto}.so; empty = find it

  bool enabled() const noexcept { return !identity_certificate.empty(); }
};

/// The layout make-credentials.sh writes: DIR/ca.pem (identity and permissions CA),
/// DIR/governance.p7s, DIR/IDENTITY/{cert.pem,key.pem,permissions.p7s}. Paths are made absolute.
/// Throws core::ConfigError naming `key` and the missing file (or the directory).
SecurityConfig security_from_dir(const std::string& dir, const std::string& identity,
                                 const std::string& key = "dds.security.dir");

/// The directory holding Cyclone's security plugins: next to the loaded libddsc, in its Debian
/// subdirectory libddsc0debian/ or in the directory itself. Empty if neither has them.
std::string find_security_plugin_dir();

}  // namespace teleop::dds
