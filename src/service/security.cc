#include "stamo/service/security.h"

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace stamo::service {
namespace {

namespace fs = std::filesystem;

/// `s` with control characters escaped (file names are echoed in errors).
std::string printable(const std::string& s) {
  std::string out;
  for (unsigned char c : s) {
    if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

[[noreturn]] void fail(const std::string& file, const std::string& why) {
  throw std::runtime_error("DDS security: '" + printable(file) + "' " + why);
}

/// Reads a bounded regular file; throws naming it.
std::string read_bounded(const std::string& file) {
  std::error_code ec;
  const fs::file_status st = fs::status(file, ec);
  if (ec || !fs::exists(st)) fail(file, "does not exist");
  if (!fs::is_regular_file(st)) fail(file, "is not a regular file");
  const auto size = fs::file_size(file, ec);
  if (ec) fail(file, "cannot be read: " + ec.message());
  if (size > kMaxSecurityFileBytes) {
    fail(file, "is " + std::to_string(size) + " bytes, over the limit of " + std::to_string(kMaxSecurityFileBytes));
  }
  std::ifstream f(file, std::ios::binary);
  if (!f) fail(file, std::string("cannot be read: ") + std::strerror(errno));
  std::string s(static_cast<size_t>(size), '\0');
  f.read(s.data(), static_cast<std::streamsize>(size));
  if (static_cast<size_t>(f.gcount()) != size) fail(file, "cannot be read completely");
  if (s.empty()) fail(file, "is empty");
  return s;
}

/// Seconds since the epoch of "CCYY-MM-DDThh:mm:ss" (UTC, optional "Z"); -1 if
/// it has another form (then the plugin judges it).
long long parse_utc(const std::string& t) {
  std::tm tm{};
  int n = 0;
  if (std::sscanf(t.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d%n", &tm.tm_year, &tm.tm_mon, &tm.tm_mday, &tm.tm_hour,
                  &tm.tm_min, &tm.tm_sec, &n) != 6) {
    return -1;
  }
  const std::string rest = t.substr(static_cast<size_t>(n));
  if (!(rest.empty() || rest == "Z")) return -1;
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  return static_cast<long long>(timegm(&tm));
}

std::string element(const std::string& doc, const std::string& name) {
  const std::string open = "<" + name + ">", close = "</" + name + ">";
  const size_t a = doc.find(open);
  if (a == std::string::npos) return "";
  const size_t b = doc.find(close, a);
  if (b == std::string::npos) return "";
  std::string v = doc.substr(a + open.size(), b - a - open.size());
  while (!v.empty() && std::isspace(static_cast<unsigned char>(v.back()))) v.pop_back();
  while (!v.empty() && std::isspace(static_cast<unsigned char>(v.front()))) v.erase(v.begin());
  return v;
}

void check_pem(const std::string& file, const std::string& body, const char* marker, const char* what) {
  if (body.find(marker) == std::string::npos) fail(file, std::string("is not a PEM ") + what + " (no '" + marker + "')");
}

void check_signed(const std::string& file, const std::string& body) {
  if (body.find("multipart/signed") != std::string::npos || body.find("pkcs7-mime") != std::string::npos) return;
  const size_t first = body.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && body[first] == '<') {
    fail(file, "is a plain XML document; it must be S/MIME-signed by the permissions CA "
               "(openssl smime -sign -text; scripts/make-security.sh does it)");
  }
  fail(file, "is not an S/MIME-signed document (no 'multipart/signed' content type)");
}

std::string absolute(const std::string& p) { return fs::absolute(fs::path(p)).lexically_normal().string(); }

}  // namespace

void SecurityOptions::validate() const {
  for (const auto& [name, v] : {std::pair<const char*, const std::string*>{"dir", &dir}, {"ca_file", &ca_file},
                                {"governance_file", &governance_file}, {"auth_library", &auth_library},
                                {"access_library", &access_library}, {"crypto_library", &crypto_library}}) {
    if (v->size() > 4096) throw std::invalid_argument(std::string("DDS security: ") + name + " is longer than 4096 bytes");
    for (unsigned char ch : *v)
      if (ch < 0x20 || ch == 0x7f)
        throw std::invalid_argument(std::string("DDS security: ") + name + " holds a control character");
  }
  if (enabled() && (auth_library.empty() || access_library.empty() || crypto_library.empty()))
    throw std::invalid_argument("DDS security: a plugin library name is empty");
}

SecurityFiles resolve_security_files(const SecurityOptions& o) {
  o.validate();
  if (!o.enabled()) throw std::invalid_argument("DDS security: no identity directory given");
  const fs::path dir = absolute(o.dir);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    fail(dir.string(), fs::exists(dir, ec) ? "is not a directory (give an identity directory, e.g. OUT_DIR/client)"
                                           : "does not exist (an identity directory made by scripts/make-security.sh)");
  }
  const fs::path parent = dir.parent_path();
  SecurityFiles f;
  f.ca = o.ca_file.empty() ? (parent / "ca.pem").string() : absolute(o.ca_file);
  f.governance = o.governance_file.empty() ? (parent / "governance.p7s").string() : absolute(o.governance_file);
  f.cert = (dir / "cert.pem").string();
  f.key = (dir / "key.pem").string();
  f.permissions = (dir / "permissions.p7s").string();

  check_pem(f.ca, read_bounded(f.ca), "-----BEGIN CERTIFICATE-----", "certificate");
  check_pem(f.cert, read_bounded(f.cert), "-----BEGIN CERTIFICATE-----", "certificate");
  check_pem(f.key, read_bounded(f.key), "PRIVATE KEY-----", "private key");
  check_signed(f.governance, read_bounded(f.governance));
  const std::string perm = read_bounded(f.permissions);
  check_signed(f.permissions, perm);
  // The access control plugin checks the grant's validity against the local
  // clock and then refuses with little detail: say it here.
  const long long from = parse_utc(element(perm, "not_before")), to = parse_utc(element(perm, "not_after"));
  const long long now = static_cast<long long>(std::time(nullptr));
  if (from >= 0 && to >= 0 && (now < from || now > to)) {
    char buf[32];
    const std::time_t t = static_cast<std::time_t>(now);
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
    fail(f.permissions, "grants access from " + printable(element(perm, "not_before")) + " to " +
                            printable(element(perm, "not_after")) + " (UTC), not now (" + buf +
                            "); remake it (scripts/make-security.sh --force)");
  }
  return f;
}

std::vector<std::pair<std::string, std::string>> security_properties(const SecurityOptions& o) {
  const SecurityFiles f = resolve_security_files(o);
  const auto uri = [](const std::string& p) { return "file:" + p; };
  return {
      {"dds.sec.auth.library.path", o.auth_library},
      {"dds.sec.auth.library.init", "init_authentication"},
      {"dds.sec.auth.library.finalize", "finalize_authentication"},
      {"dds.sec.auth.identity_ca", uri(f.ca)},
      {"dds.sec.auth.identity_certificate", uri(f.cert)},
      {"dds.sec.auth.private_key", uri(f.key)},
      {"dds.sec.access.library.path", o.access_library},
      {"dds.sec.access.library.init", "init_access_control"},
      {"dds.sec.access.library.finalize", "finalize_access_control"},
      {"dds.sec.access.permissions_ca", uri(f.ca)},
      {"dds.sec.access.governance", uri(f.governance)},
      {"dds.sec.access.permissions", uri(f.permissions)},
      {"dds.sec.crypto.library.path", o.crypto_library},
      {"dds.sec.crypto.library.init", "init_crypto"},
      {"dds.sec.crypto.library.finalize", "finalize_crypto"},
  };
}

}  // namespace stamo::service
