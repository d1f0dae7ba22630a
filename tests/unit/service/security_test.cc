// SecurityOptions -> checked credential files and participant properties, on
// credentials made by scripts/make-security.sh (which these tests also check).
#include "stamo/service/security.h"

#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

namespace stamo::service {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& f) {
  std::ifstream in(f);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void write(const fs::path& f, const std::string& s) { std::ofstream(f, std::ios::trunc) << s; }

/// Runs scripts/make-security.sh ARGS; returns its exit code, output in `out`.
int make_security(const std::string& args, std::string* out = nullptr) {
  const fs::path log = fs::temp_directory_path() / ("make-security-" + std::to_string(getpid()) + ".log");
  const std::string cmd = "bash " + std::string(STAMO_SOURCE_DIR) + "/scripts/make-security.sh " + args + " > " +
                          log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  if (out) *out = slurp(log);
  fs::remove(log);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

class SecurityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "stamo-security-unit-XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    tmp_ = tmpl;
    pki_ = tmp_ / "pki";
    std::string out;
    ASSERT_EQ(make_security(pki_.string(), &out), 0) << out;
  }
  void TearDown() override { fs::remove_all(tmp_); }
  SecurityOptions identity(const std::string& who) const {
    SecurityOptions o;
    o.dir = (pki_ / who).string();
    return o;
  }
  /// The message resolve_security_files throws for `o`, or "" if none.
  static std::string error_of(const SecurityOptions& o) {
    try {
      resolve_security_files(o);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  }
  fs::path tmp_, pki_;
};

TEST_F(SecurityTest, ScriptMakesTheDocumentedLayoutWithPrivateKeys) {
  for (const char* f : {"ca.pem", "ca-key.pem", "governance.xml", "governance.p7s"}) EXPECT_TRUE(fs::is_regular_file(pki_ / f)) << f;
  for (const char* who : {"planner", "client", "monitor"}) {
    for (const char* f : {"cert.pem", "key.pem", "permissions.xml", "permissions.p7s"}) {
      EXPECT_TRUE(fs::is_regular_file(pki_ / who / f)) << who << "/" << f;
    }
    EXPECT_EQ(fs::status(pki_ / who / "key.pem").permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write);
    EXPECT_NE(slurp(pki_ / who / "permissions.p7s").find("multipart/signed"), std::string::npos);
  }
  // The monitor may subscribe to the status topic and nothing else; it publishes nothing.
  const std::string mon = slurp(pki_ / "monitor" / "permissions.xml");
  EXPECT_EQ(mon.find("<publish>"), std::string::npos) << mon;
  EXPECT_NE(mon.find("<topic>stamo/serviceStatus</topic>"), std::string::npos) << mon;
  EXPECT_EQ(mon.find("planRequest"), std::string::npos) << mon;
  EXPECT_EQ(mon.find("planReply"), std::string::npos) << mon;
}

TEST_F(SecurityTest, ScriptKeepsACompleteSetRefusesAForeignDirectoryAndRemakesWithForce) {
  const std::string ca = slurp(pki_ / "ca.pem");
  std::string out;
  EXPECT_EQ(make_security(pki_.string(), &out), 0) << out;
  EXPECT_NE(out.find("nothing changed"), std::string::npos) << out;
  EXPECT_EQ(slurp(pki_ / "ca.pem"), ca);
  fs::create_directories(tmp_ / "foreign");
  write(tmp_ / "foreign" / "notes.txt", "mine");
  EXPECT_EQ(make_security((tmp_ / "foreign").string(), &out), 2) << out;
  EXPECT_EQ(make_security((tmp_ / "foreign").string() + " --force", &out), 2) << out;
  EXPECT_EQ(slurp(tmp_ / "foreign" / "notes.txt"), "mine");
  EXPECT_EQ(make_security(pki_.string() + " --force --days 3", &out), 0) << out;
  EXPECT_NE(slurp(pki_ / "ca.pem"), ca);
  EXPECT_EQ(make_security(pki_.string() + " --days 0", &out), 2) << out;
}

TEST_F(SecurityTest, PropertiesNameTheBuiltinPluginsAndTheIdentityFilesAsFileUris) {
  std::map<std::string, std::string> p;
  for (const auto& [k, v] : security_properties(identity("client"))) p[k] = v;
  EXPECT_EQ(p.size(), 15u);
  EXPECT_EQ(p["dds.sec.auth.library.path"], "dds_security_auth");
  EXPECT_EQ(p["dds.sec.access.library.path"], "dds_security_ac");
  EXPECT_EQ(p["dds.sec.crypto.library.path"], "dds_security_crypto");
  EXPECT_EQ(p["dds.sec.auth.identity_ca"], "file:" + (pki_ / "ca.pem").string());
  EXPECT_EQ(p["dds.sec.access.permissions_ca"], "file:" + (pki_ / "ca.pem").string());
  EXPECT_EQ(p["dds.sec.access.governance"], "file:" + (pki_ / "governance.p7s").string());
  EXPECT_EQ(p["dds.sec.auth.identity_certificate"], "file:" + (pki_ / "client" / "cert.pem").string());
  EXPECT_EQ(p["dds.sec.auth.private_key"], "file:" + (pki_ / "client" / "key.pem").string());
  EXPECT_EQ(p["dds.sec.access.permissions"], "file:" + (pki_ / "client" / "permissions.p7s").string());
}

TEST_F(SecurityTest, MissingOrWrongFilesAreRefusedNamingTheFile) {
  EXPECT_EQ(error_of(identity("client")), "");
  EXPECT_NE(error_of(identity("nobody")).find("pki/nobody' does not exist"), std::string::npos) << error_of(identity("nobody"));
  fs::remove(pki_ / "client" / "key.pem");
  EXPECT_NE(error_of(identity("client")).find("client/key.pem' does not exist"), std::string::npos);
  fs::copy_file(pki_ / "client" / "cert.pem", pki_ / "client" / "key.pem");
  EXPECT_NE(error_of(identity("client")).find("key.pem' is not a PEM private key"), std::string::npos);
  // A plain (unsigned) governance is what Cyclone refuses with "no content type": say so here.
  fs::copy_file(pki_ / "governance.xml", pki_ / "governance.p7s", fs::copy_options::overwrite_existing);
  const std::string e = error_of(identity("planner"));
  EXPECT_NE(e.find("governance.p7s' is a plain XML document; it must be S/MIME-signed"), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos);
}

TEST_F(SecurityTest, PermissionsOutsideTheirValidityWindowAreRefused) {
  std::string p = slurp(pki_ / "monitor" / "permissions.p7s");
  const size_t a = p.find("<not_after>"), b = p.find("</not_after>");
  ASSERT_NE(a, std::string::npos);
  p.replace(a, b - a, "<not_after>2001-01-01T00:00:00");
  write(pki_ / "monitor" / "permissions.p7s", p);
  const std::string e = error_of(identity("monitor"));
  EXPECT_NE(e.find("monitor/permissions.p7s' grants access from"), std::string::npos) << e;
  EXPECT_NE(e.find("to 2001-01-01T00:00:00 (UTC), not now"), std::string::npos) << e;
}

TEST_F(SecurityTest, OversizedFilesAreRefusedBeforeTheyAreRead) {
  write(pki_ / "ca.pem", std::string(kMaxSecurityFileBytes + 1, 'A'));
  const std::string e = error_of(identity("client"));
  EXPECT_NE(e.find("ca.pem' is " + std::to_string(kMaxSecurityFileBytes + 1) + " bytes, over the limit"),
            std::string::npos)
      << e;
}

TEST_F(SecurityTest, ExplicitCaAndGovernanceOverrideTheParentDirectory) {
  SecurityOptions o = identity("client");
  fs::create_directories(tmp_ / "elsewhere");
  fs::copy_file(pki_ / "ca.pem", tmp_ / "elsewhere" / "root.pem");
  o.ca_file = (tmp_ / "elsewhere" / "root.pem").string();
  o.governance_file = (tmp_ / "elsewhere" / "gov.p7s").string();
  EXPECT_NE(error_of(o).find("elsewhere/gov.p7s' does not exist"), std::string::npos) << error_of(o);
  fs::copy_file(pki_ / "governance.p7s", tmp_ / "elsewhere" / "gov.p7s");
  const SecurityFiles f = resolve_security_files(o);
  EXPECT_EQ(f.ca, (tmp_ / "elsewhere" / "root.pem").string());
  EXPECT_EQ(f.governance, (tmp_ / "elsewhere" / "gov.p7s").string());
}

TEST(SecurityOptions, ValidateRefusesControlCharactersAndEmptyPluginNames) {
  EXPECT_NO_THROW(SecurityOptions{}.validate());
  SecurityOptions o;
  o.dir = "id\nx";
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = {};
  o.dir = "identity";
  o.crypto_library = "";
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace stamo::service
