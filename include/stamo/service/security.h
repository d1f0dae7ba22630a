#pragma once

// DDS Security for the planning service's participants: OMG DDS Security 1.1
// with Cyclone DDS's builtin plugins (PKI-DH authentication, access control
// from a signed governance and signed permissions, AES-GCM encryption), as
// docs/security.md describes. Credentials are made by scripts/make-security.sh.

#include <string>
#include <utility>
#include <vector>

namespace stamo::service {

/// Where a participant's DDS Security credentials are (plain struct; the
/// `--security DIR` flag of `stamo serve`, `request` and `status`).
struct SecurityOptions {
  /// Identity directory holding cert.pem, key.pem and permissions.p7s
  /// (scripts/make-security.sh's OUT_DIR/<identity>). "": security off.
  std::string dir;
  /// CA certificate (identity CA and permissions CA); "": `dir`/../ca.pem.
  std::string ca_file;
  /// S/MIME-signed governance document; "": `dir`/../governance.p7s.
  std::string governance_file;
  /// Library names (or paths) of the three plugins; the plain names are found
  /// in the folder where Debian's libddsc installs them.
  std::string auth_library = "dds_security_auth";
  std::string access_library = "dds_security_ac";
  std::string crypto_library = "dds_security_crypto";

  /// True if a directory is given (security on).
  bool enabled() const { return !dir.empty(); }
  /// Throws std::invalid_argument when a field holds a control character or is longer than 4096
  /// bytes, or when security is enabled and a plugin library name is empty (the files themselves
  /// are checked by resolve_security_files).
  void validate() const;
};

/// The credential files of one identity, as absolute paths.
struct SecurityFiles {
  std::string ca;           ///< identity CA and permissions CA certificate (PEM)
  std::string cert;         ///< identity certificate (PEM)
  std::string key;          ///< identity private key (PEM, unencrypted)
  std::string permissions;  ///< S/MIME-signed permissions
  std::string governance;   ///< S/MIME-signed governance
};

/// Largest credential file read (bytes); a larger one is refused.
inline constexpr size_t kMaxSecurityFileBytes = 1u << 20;

/// Resolves the files of `options` and checks each before DDS sees it: it
/// exists, is a readable regular file of at most kMaxSecurityFileBytes, and
/// looks like what it must be (PEM certificate, PEM private key, S/MIME-signed
/// document; a plain XML governance or permissions is refused), and the
/// permissions' validity window contains the local clock's time. Throws
/// std::runtime_error with a one-line message naming the file, e.g.
/// "DDS security: cannot read '/x/client/key.pem': No such file or directory".
/// Throws std::invalid_argument if `options` is not enabled().
SecurityFiles resolve_security_files(const SecurityOptions& options);

/// The participant QoS properties (name, value) that turn DDS Security on
/// for one participant with the files of resolve_security_files(options)
/// (which it calls, so it throws as that does): dds.sec.auth.*,
/// dds.sec.access.* and dds.sec.crypto.* with "file:" URIs.
std::vector<std::pair<std::string, std::string>> security_properties(const SecurityOptions& options);

}  // namespace stamo::service
