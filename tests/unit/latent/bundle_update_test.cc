// BundleUpdate (all-or-nothing bundle changes) and rehash_bundle (FNV-1a -> SHA-256), on bundles of
// plain files: no encoder is loaded, so no torch in this test.
#include "stamo/latent/bundle_update.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>

#include "stamo/common/atomic_file.h"
#include "stamo/common/hash.h"

namespace stamo {
namespace {
namespace fs = std::filesystem;

fs::path scratch() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path d = fs::path(STAMO_BINARY_DIR) / "test-scratch" / "bundle_update" /
                     (std::string(info->test_suite_name()) + "." + info->name());
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_text(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }
std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
std::set<std::string> names(const fs::path& d) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(d)) out.insert(e.path().filename().string());
  return out;
}
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}
bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// A bundle of plain files: an "encoder" file and a head part, hashed with SHA-256.
Manifest make_bundle(const fs::path& dir) {
  write_text(dir / "encoder.pt", "encoder weights");
  write_text(dir / "head.json", "head v1");
  Manifest m;
  m.env = "reach";
  m.action = {2, {-1, -1}, {1, 1}, ""};
  EncoderInfo info;
  info.kind = "stamo-builtin";
  info.tokens = 2;
  info.dim = 4;
  info.width = info.height = 64;
  set_encoder(dir, m, info, "encoder.pt");
  add_part(dir, m, "head", "head.json", R"({"kind": "linear"})");
  write_manifest(dir, m);
  return m;
}

TEST(BundleUpdate, StagedFilesGetAFreeNameAndTheCommitListsThemAndRemovesTheOldOnes) {
  const fs::path dir = scratch();
  make_bundle(dir);
  BundleUpdate up(dir);
  const StagedFile f = up.stage_bytes("head.json", "head v2");
  EXPECT_NE(f.name, "head.json") << "a listed file is never written";
  EXPECT_EQ(f.name, "head." + f.hash.substr(0, 12) + ".json");
  EXPECT_EQ(f.hash, sha256_hex("head v2"));
  EXPECT_EQ(slurp(dir / "head.json"), "head v1");
  EXPECT_EQ(read_manifest(dir).part("head").file, "head.json") << "nothing is listed before the commit";
  const StagedFile g = up.stage_bytes("forward.json", "forward");
  EXPECT_EQ(g.name, "forward.json") << "a free name is kept";
  const BundleCommit c = up.commit([&](Manifest& m) {
    add_part(dir, m, "head", f.name);
    add_part(dir, m, "forward", g.name);
  });
  EXPECT_EQ(c.removed, std::vector<std::string>{"head.json"});
  const Manifest m = read_manifest(dir);
  EXPECT_EQ(m.part("head").file, f.name);
  EXPECT_EQ(m.part("forward").file, "forward.json");
  EXPECT_NO_THROW(verify(dir, m));
  EXPECT_EQ(names(dir), (std::set<std::string>{"manifest.json", "encoder.pt", f.name, "forward.json"}));
}

TEST(BundleUpdate, TheSameContentReusesTheListedFile) {
  const fs::path dir = scratch();
  make_bundle(dir);
  BundleUpdate up(dir);
  const StagedFile f = up.stage_bytes("head.json", "head v1");
  EXPECT_EQ(f.name, "head.json");
  const BundleCommit c = up.commit([&](Manifest& m) { add_part(dir, m, "head", f.name); });
  EXPECT_TRUE(c.removed.empty());
  EXPECT_EQ(names(dir), (std::set<std::string>{"manifest.json", "encoder.pt", "head.json"}));
}

TEST(BundleUpdate, AnEditThatThrowsChangesNothingAndRemovesTheStagedFiles) {
  const fs::path dir = scratch();
  make_bundle(dir);
  const std::string before = slurp(dir / "manifest.json");
  {
    BundleUpdate up(dir);
    const StagedFile f = up.stage_bytes("head.json", "head v2");
    EXPECT_THROW(up.commit([&](Manifest&) { throw std::runtime_error("refused"); }), std::runtime_error);
  }
  EXPECT_EQ(slurp(dir / "manifest.json"), before);
  EXPECT_EQ(names(dir), (std::set<std::string>{"manifest.json", "encoder.pt", "head.json"}));
}

TEST(BundleUpdate, AManifestThatDoesNotVerifyIsNotCommitted) {
  const fs::path dir = scratch();
  make_bundle(dir);
  const std::string before = slurp(dir / "manifest.json");
  BundleUpdate up(dir);
  const std::string msg = error_of([&] {
    up.commit([&](Manifest& m) {
      m.parts["head"].file = "absent.json";  // listed but not there
    });
  });
  EXPECT_TRUE(contains(msg, "absent.json") && contains(msg, "missing")) << msg;
  EXPECT_EQ(slurp(dir / "manifest.json"), before);
}

TEST(BundleUpdate, TheCommitKeepsWhatAnotherCommitAddedMeanwhile) {
  const fs::path dir = scratch();
  make_bundle(dir);
  BundleUpdate a(dir);
  const StagedFile fa = a.stage_bytes("latents.bin", "latents");
  {
    BundleUpdate b(dir);  // commits between a's stage and a's commit
    const StagedFile fb = b.stage_bytes("forward.json", "forward");
    b.commit([&](Manifest& m) { add_part(dir, m, "forward", fb.name); });
  }
  a.commit([&](Manifest& m) { add_part(dir, m, "latents", fa.name); });
  const Manifest m = read_manifest(dir);
  EXPECT_TRUE(m.has_part("forward") && m.has_part("latents") && m.has_part("head"));
}

TEST(BundleUpdate, StageRefusesNamesThatAreNotPlain) {
  const fs::path dir = scratch();
  make_bundle(dir);
  BundleUpdate up(dir);
  for (const char* bad : {"../x.json", "/tmp/x", "", "a/b", "manifest.json"})
    EXPECT_THROW(up.stage_bytes(bad, "x"), std::invalid_argument) << bad;
  EXPECT_THROW(BundleUpdate(dir / "nope"), std::runtime_error);
}

/// Rewrites the manifest of `dir` with FNV-1a hashes, as bundles were written before SHA-256.
void make_legacy(const fs::path& dir) {
  auto j = nlohmann::json::parse(slurp(dir / "manifest.json"));
  const std::string enc = file_fnv1a64(dir / "encoder.pt");
  j["encoder"]["hash"] = enc;
  j["encoder"].erase("id");
  for (auto& [name, p] : j["parts"].items()) {
    p["hash"] = file_fnv1a64(dir / p["file"].get<std::string>());
    p["encoder_hash"] = enc;
  }
  write_text(dir / "manifest.json", j.dump(2));
}

TEST(RehashBundle, MovesALegacyBundleToSha256KeepingTheEncoderIdAndNoFileChanges) {
  const fs::path dir = scratch();
  make_bundle(dir);
  make_legacy(dir);
  const Manifest old = read_manifest(dir);
  const std::string msg = error_of([&] { verify(dir, old); });
  EXPECT_TRUE(contains(msg, "legacy FNV-1a") && contains(msg, "stamo bundle rehash")) << msg;
  const std::string enc_before = slurp(dir / "encoder.pt"), head_before = slurp(dir / "head.json");

  const RehashResult r = rehash_bundle(dir);
  EXPECT_TRUE(r.changed);
  EXPECT_EQ(r.rehashed, (std::vector<std::string>{"encoder", "parts.head"}));
  const Manifest m = read_manifest(dir);
  EXPECT_NO_THROW(verify(dir, m));
  EXPECT_EQ(m.encoder.hash, file_hash(dir / "encoder.pt"));
  EXPECT_EQ(m.encoder.id, old.encoder.hash) << "parts and model files name the old hash";
  EXPECT_EQ(m.part("head").encoder_hash, old.encoder.hash);
  EXPECT_NO_THROW(check_part(m, "head"));
  EXPECT_EQ(slurp(dir / "encoder.pt"), enc_before);
  EXPECT_EQ(slurp(dir / "head.json"), head_before);

  const RehashResult again = rehash_bundle(dir);
  EXPECT_FALSE(again.changed) << "already SHA-256: verified, left as it is";
  // A part added after the rehash is trained for the encoder's id.
  BundleUpdate up(dir);
  const StagedFile f = up.stage_bytes("forward.json", "forward");
  up.commit([&](Manifest& mm) { add_part(dir, mm, "forward", f.name); });
  EXPECT_EQ(read_manifest(dir).part("forward").encoder_hash, old.encoder.hash);
}

TEST(RehashBundle, AFileChangedSinceItsManifestIsRefusedNamingBothHashes) {
  const fs::path dir = scratch();
  make_bundle(dir);
  make_legacy(dir);
  const std::string before = slurp(dir / "manifest.json");
  const std::string listed = read_manifest(dir).part("head").hash;
  write_text(dir / "head.json", "head tampered");
  const std::string msg = error_of([&] { rehash_bundle(dir); });
  EXPECT_TRUE(contains(msg, "head.json") && contains(msg, listed) &&
              contains(msg, file_fnv1a64(dir / "head.json")))
      << msg;
  EXPECT_EQ(slurp(dir / "manifest.json"), before) << "nothing rehashed";
}

}  // namespace
}  // namespace stamo
