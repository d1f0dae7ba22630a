#include "stamo/latent/bundle.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <fstream>
#include <nlohmann/json.hpp>

#include "stamo/latent/bundle_init.h"
#include "stamo/latent/stamo_encoder.h"
#include "stamo/latent/torchscript_encoder.h"
#include "torchscript_fixture.h"

namespace stamo {
namespace {
namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path d = fs::path(STAMO_BINARY_DIR) / "test-scratch" / "bundle" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_text(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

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

/// A bundle with a TorchScript encoder (2 x 8, 16x16 input), a head part and a
/// latents part, written with set_encoder / add_part / write_manifest.
Manifest make_torchscript_bundle(const fs::path& dir) {
  test::save_mean_encoder(dir / "encoder.pt", 2, 8);
  TorchScriptSidecar sc;
  sc.width = sc.height = 16;
  sc.tokens = 2;
  sc.dim = 8;
  sc.dense_method = "dense_features";
  write_text(dir / "encoder.pt.json", sc.to_json());
  const auto enc = TorchScriptEncoder::load(dir / "encoder.pt");
  Manifest m;
  m.env = "push_cube";
  m.image.camera = "top";
  m.action.dim = 2;
  m.action.low = {-0.05, -0.05};
  m.action.high = {0.05, 0.05};
  m.action.meaning = "end-effector xy displacement per step (m)";
  m.chunk = 4;
  set_encoder(dir, m, enc->info(), "encoder.pt", "encoder.pt.json");
  write_text(dir / "head.json", R"({"weights": [1, 2, 3]})");
  add_part(dir, m, "head", "head.json", R"({"kind": "ridge", "lambda": 0.1})");
  write_text(dir / "latents.bin", std::string(64, '\x01'));
  add_part(dir, m, "latents", "latents.bin");
  write_manifest(dir, m);
  return m;
}

/// A fake SHA-256 hex digest made of one repeated digit.
std::string h64(char c) { return std::string(64, c); }

TEST(ContentHash, BundleHashesAreSha256OfTheFileContent) {
  const fs::path dir = scratch("hash");
  write_text(dir / "f.bin", "abc");
  EXPECT_EQ(file_hash(dir / "f.bin"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  const fs::path b = scratch("hash_bundle");
  const Manifest m = make_torchscript_bundle(b);
  EXPECT_EQ(m.encoder.hash.size(), 64u);
  EXPECT_EQ(m.encoder.id, m.encoder.hash) << "a new bundle's encoder id is its hash";
  EXPECT_EQ(m.part("head").hash, file_hash(b / "head.json"));
}

TEST(Manifest, RoundTripsThroughJsonKeepingPartsAndUnknownKeys) {
  Manifest m;
  m.env = "wall";
  m.image = {128, 96, "overhead"};
  m.encoder = {"torchscript", 2, 1024, "encoder.pt", h64('a'), "enc.json", h64('b'), "00000000000000aa"};
  m.action = {3, {-1, -2, -3}, {1, 2, 3}, "delta xyz"};
  m.chunk = 8;
  m.parts["head"] = {"head.json", h64('1'), "00000000000000aa", R"({"kind":"mlp"})"};
  m.parts["predictor"] = {"predictor.pt", h64('5'), "", "{}"};
  m.extra = R"({"created_by":"stamo train-encoder --seed 1"})";
  const Manifest r = Manifest::from_json(m.to_json());
  EXPECT_EQ(r.schema_version, kManifestSchemaVersion);
  EXPECT_EQ(r.env, "wall");
  EXPECT_EQ(r.image.width, 128);
  EXPECT_EQ(r.image.height, 96);
  EXPECT_EQ(r.image.camera, "overhead");
  EXPECT_EQ(r.encoder.kind, "torchscript");
  EXPECT_EQ(r.encoder.tokens, 2);
  EXPECT_EQ(r.encoder.dim, 1024);
  EXPECT_EQ(r.encoder.file, "encoder.pt");
  EXPECT_EQ(r.encoder.hash, h64('a'));
  EXPECT_EQ(r.encoder.id, "00000000000000aa");
  EXPECT_EQ(r.encoder.sidecar, "enc.json");
  EXPECT_EQ(r.encoder.sidecar_hash, h64('b'));
  EXPECT_EQ(r.action.dim, 3);
  EXPECT_EQ(r.action.low, (std::vector<double>{-1, -2, -3}));
  EXPECT_EQ(r.action.high, (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(r.action.meaning, "delta xyz");
  EXPECT_EQ(r.chunk, 8);
  ASSERT_EQ(r.parts.size(), 2u);
  EXPECT_EQ(r.part("head").file, "head.json");
  EXPECT_EQ(r.part("head").hash, h64('1'));
  EXPECT_EQ(r.part("head").encoder_hash, "00000000000000aa");
  EXPECT_EQ(nlohmann::json::parse(r.part("head").extra), nlohmann::json::parse(R"({"kind":"mlp"})"));
  EXPECT_EQ(nlohmann::json::parse(r.extra).at("created_by"), "stamo train-encoder --seed 1");
  EXPECT_TRUE(r.has_part("predictor"));
  EXPECT_FALSE(r.has_part("forward"));
  const std::string msg = error_of([&] { (void)r.part("forward"); });
  EXPECT_TRUE(contains(msg, "forward") && contains(msg, "head, predictor")) << msg;
}

TEST(Manifest, WriteIsAtomicAndReadBackEqual) {
  const fs::path dir = scratch("write") / "new" / "bundle";  // created by write_manifest
  Manifest m;
  m.env = "reach";
  m.encoder = {"stamo-builtin", 2, 32, "encoder.pt", h64('c'), "", "", h64('c')};
  m.action = {2, {-1, -1}, {1, 1}, ""};
  write_manifest(dir, m);
  write_manifest(dir, m);  // the manifest is replaced (the commit point of bundle changes)
  EXPECT_TRUE(fs::exists(dir / "manifest.json"));
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.path().filename() != "manifest.json" ? 1 : 0;
  EXPECT_EQ(files, 0) << "a temporary file was left";
  const Manifest r = read_manifest(dir);
  EXPECT_EQ(r.to_json(), m.to_json());
  EXPECT_EQ(nlohmann::json::parse(r.to_json())["encoder"].count("id"), 0u) << "id is written only when it differs";
}

TEST(Manifest, MalformedManifestsAreRefusedNamingTheFileAndTheKey) {
  const fs::path dir = scratch("malformed");
  std::string msg = error_of([&] { read_manifest(dir / "absent"); });
  EXPECT_TRUE(contains(msg, "absent")) << msg;
  msg = error_of([&] { read_manifest(dir); });
  EXPECT_TRUE(contains(msg, "manifest.json")) << msg;

  Manifest good;
  good.env = "reach";
  good.encoder = {"stamo-builtin", 2, 32, "encoder.pt", h64('a'), "", "", h64('a')};
  good.action = {2, {-1, -1}, {1, 1}, ""};
  auto with = [&](const std::function<void(nlohmann::json&)>& edit) {
    auto j = nlohmann::json::parse(good.to_json());
    edit(j);
    write_text(dir / "manifest.json", j.dump());
    return error_of([&] { read_manifest(dir); });
  };
  const struct {
    std::function<void(nlohmann::json&)> edit;
    std::string expect;
  } cases[] = {
      {[](auto& j) { j.erase("encoder"); }, "encoder"},
      {[](auto& j) { j["encoder"].erase("dim"); }, "encoder.dim"},
      {[](auto& j) { j["encoder"]["tokens"] = "two"; }, "encoder.tokens"},
      {[](auto& j) { j["schema_version"] = kManifestSchemaVersion + 1; }, "schema_version"},
      {[](auto& j) { j["action"]["low"] = {-1}; }, "action.dim"},
      {[](auto& j) { j["action"]["low"] = {2, -1}; }, "low 2"},
      {[](auto& j) { j["chunk"] = 0; }, "chunk"},
      {[](auto& j) { j["image"]["width"] = -4; }, "image size"},
      {[](auto& j) { j["parts"] = {{"head", 3}}; }, "head"},
      // File names are plain names inside the bundle folder; the key and the (escaped) value are named.
      {[](auto& j) { j["encoder"]["file"] = "../../x.pt"; }, "'encoder.file' = '../../x.pt'"},
      {[](auto& j) { j["encoder"]["file"] = "/etc/passwd"; }, "'encoder.file' = '/etc/passwd'"},
      {[](auto& j) { j["encoder"]["file"] = ""; }, "'encoder.file' = ''"},
      {[](auto& j) { j["encoder"]["file"] = ".."; }, "'encoder.file' = '..'"},
      {[](auto& j) { j["encoder"]["sidecar"] = "sub/enc.json"; }, "'encoder.sidecar' = 'sub/enc.json'"},
      {[](auto& j) { j["encoder"]["file"] = "enc\n.pt"; }, "'encoder.file' = 'enc\\n.pt'"},
      {[](auto& j) { j["encoder"]["file"] = std::string("enc\0.pt", 7); }, "'encoder.file' = 'enc\\x00.pt'"},
      {[](auto& j) { j["parts"] = {{"head", {{"file", "../head.json"}}}}; }, "'parts.head.file' = '../head.json'"},
      {[](auto& j) { j["parts"] = {{"head", {{"file", "/tmp/head.json"}}}}; }, "'parts.head.file'"},
      {[](auto& j) { j["parts"] = {{std::string("he\x1b" "ad"), {{"file", "h.json"}}}}; }, "part name 'he\\x1bad'"},
      // Hashes are SHA-256 (or the legacy FNV-1a of older bundles).
      {[](auto& j) { j["encoder"]["hash"] = "abc"; }, "'encoder.hash' = 'abc'"},
      {[](auto& j) { j["parts"] = {{"head", {{"file", "h.json"}, {"hash", "XYZ"}}}}; }, "'parts.head.hash'"},
  };
  for (const auto& c : cases) {
    msg = with(c.edit);
    EXPECT_TRUE(contains(msg, "manifest.json") && contains(msg, c.expect))
        << "expected '" << c.expect << "' in: " << msg;
  }
  write_text(dir / "manifest.json", "{\"schema_version\": 1,");
  msg = error_of([&] { read_manifest(dir); });
  EXPECT_TRUE(contains(msg, "manifest.json") && contains(msg, "not valid JSON")) << msg;
  // An integer key holding a number beyond int (found by fuzz_manifest: nlohmann's conversion of
  // 2.2e24 to int is undefined behaviour), or not an integer: refused naming the key.
  {
    auto j = nlohmann::json::parse(good.to_json());
    for (const char* v : {"2.2e24", "4294967296", "2.5", "-1e300"}) {
      std::string text = j.dump();
      const std::string key = "\"chunk\":";
      const size_t at = text.find(key);
      ASSERT_NE(at, std::string::npos);
      const size_t end = text.find_first_of(",}", at);
      text = text.substr(0, at + key.size()) + v + text.substr(end);
      write_text(dir / "manifest.json", text);
      msg = error_of([&] { read_manifest(dir); });
      EXPECT_TRUE(contains(msg, "manifest.json") && contains(msg, "'chunk' must be an integer")) << v << ": " << msg;
    }
  }
  // A number beyond a double (found by fuzz_manifest): refused like any invalid JSON, not a crash.
  write_text(dir / "manifest.json", "{\"schema_version\": 1, \"chunk\": 41e308}");
  msg = error_of([&] { read_manifest(dir); });
  EXPECT_TRUE(contains(msg, "manifest.json") && contains(msg, "not valid JSON") && contains(msg, "41e308")) << msg;
}

TEST(Manifest, OversizedOrDeepManifestsAreRefusedBeforeParsing) {
  const fs::path dir = scratch("caps");
  write_text(dir / "manifest.json", std::string(kMaxManifestBytes + 1, ' '));
  std::string msg = error_of([&] { read_manifest(dir); });
  EXPECT_TRUE(contains(msg, "manifest.json") && contains(msg, std::to_string(kMaxManifestBytes))) << msg;
  EXPECT_FALSE(contains(msg, "\n")) << msg;
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  msg = error_of([&] { (void)Manifest::from_json("{\"x\": " + deep + "}", "m.json"); });
  EXPECT_TRUE(contains(msg, "m.json") && contains(msg, "deeper than the limit")) << msg;
  msg = error_of([&] { (void)Manifest::from_json(std::string(kMaxManifestBytes + 1, ' '), "m.json"); });
  EXPECT_TRUE(contains(msg, "more than the limit")) << msg;
}

TEST(Bundle, WritingAManifestWithABadFileNameIsRefused) {
  const fs::path dir = scratch("write_bad_name");
  Manifest m;
  m.env = "reach";
  m.encoder = {"stamo-builtin", 2, 32, "../encoder.pt", h64('a'), "", "", h64('a')};
  m.action = {2, {-1, -1}, {1, 1}, ""};
  EXPECT_THROW(write_manifest(dir, m), std::runtime_error);
  EXPECT_FALSE(fs::exists(dir / "manifest.json"));
  m.encoder.file = "encoder.pt";
  write_text(dir / "x", "x");
  EXPECT_THROW(add_part(dir, m, "head", "../x"), std::runtime_error);
  EXPECT_THROW(add_part(dir, m, "head", "/abs/x"), std::runtime_error);
}

TEST(Bundle, VerifyAcceptsAnIntactBundleAndNamesFileAndBothHashesWhenChanged) {
  const fs::path dir = scratch("verify");
  const Manifest m = make_torchscript_bundle(dir);
  EXPECT_NO_THROW(verify(dir, read_manifest(dir)));
  const auto checks = check_files(dir, m);
  ASSERT_EQ(checks.size(), 4u);  // encoder, sidecar, head, latents
  for (const auto& c : checks) EXPECT_TRUE(c.ok()) << c.role;

  const std::string expected = m.part("head").hash;
  write_text(dir / "head.json", R"({"weights": [1, 2, 4]})");
  const std::string actual = file_hash(dir / "head.json");
  std::string msg = error_of([&] { verify(dir, m); });
  EXPECT_TRUE(contains(msg, "head.json") && contains(msg, expected) && contains(msg, actual)) << msg;

  fs::remove(dir / "latents.bin");
  write_text(dir / "head.json", R"({"weights": [1, 2, 3]})");
  msg = error_of([&] { verify(dir, m); });
  EXPECT_TRUE(contains(msg, "latents.bin") && contains(msg, "missing")) << msg;
}

TEST(Bundle, CheckPartRefusesAPartTrainedForAnotherEncoderNamingBothHashes) {
  const fs::path dir = scratch("check_part");
  Manifest m = make_torchscript_bundle(dir);
  EXPECT_NO_THROW(check_part(m, "head"));
  m.parts["head"].encoder_hash = "0123456789abcdef";
  const std::string msg = error_of([&] { check_part(m, "head"); });
  EXPECT_TRUE(contains(msg, "head") && contains(msg, "0123456789abcdef") &&
              contains(msg, m.encoder.hash))
      << msg;
  EXPECT_THROW(check_part(m, "forward"), std::runtime_error);
  m.parts["head"].encoder_hash.clear();  // no recorded encoder: accepted
  EXPECT_NO_THROW(check_part(m, "head"));
}

TEST(BundleInit, EncoderKindNamesParseOnlyTheirNames) {
  std::string msg;
  try {
    (void)parse_bundle_encoder_kind("onnx\x01");
  } catch (const std::invalid_argument& e) {
    msg = e.what();
  }
  EXPECT_EQ(msg, "unknown encoder kind 'onnx\\x01' (auto, torchscript, stamo-builtin)");
  for (const BundleEncoderKind k :
       {BundleEncoderKind::kAuto, BundleEncoderKind::kTorchScript, BundleEncoderKind::kStamoBuiltin})
    EXPECT_EQ(parse_bundle_encoder_kind(to_string(k)), k);
  EXPECT_EQ(to_string(BundleEncoderKind::kTorchScript), "torchscript") << "the manifest's spelling of the kind";
  EXPECT_EQ(BundleInitOptions{}.kind, BundleEncoderKind::kAuto);
  BundleInitOptions o;
  o.kind = static_cast<BundleEncoderKind>(7);
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

TEST(Bundle, LoadEncoderLoadsATorchScriptBundleThatEncodes) {
  const fs::path dir = scratch("load_ts");
  const Manifest m = make_torchscript_bundle(dir);
  const auto enc = load_encoder(dir);
  EXPECT_EQ(enc->info().kind, "torchscript");
  EXPECT_EQ(enc->info().tokens, 2);
  EXPECT_EQ(enc->info().dim, 8);
  const cv::Mat img(16, 16, CV_8UC3, cv::Scalar(10, 20, 30));
  const auto direct = TorchScriptEncoder::load(dir / "encoder.pt");
  EXPECT_LT(enc->encode(img).distance(direct->encode(img)), 1e-7f);
}

TEST(Bundle, LoadEncoderRefusesMismatchesNamingBothSides) {
  const fs::path dir = scratch("mismatch");
  const Manifest good = make_torchscript_bundle(dir);
  Manifest m = good;
  m.encoder.dim = 16;
  std::string msg = error_of([&] { load_encoder(dir, m); });
  EXPECT_TRUE(contains(msg, "2x8") && contains(msg, "2x16")) << msg;

  m = good;
  m.image.width = m.image.height = 64;
  msg = error_of([&] { load_encoder(dir, m); });
  EXPECT_TRUE(contains(msg, "16x16") && contains(msg, "64x64")) << msg;

  m = good;
  m.encoder.kind = "onnx";
  msg = error_of([&] { load_encoder(dir, m); });
  EXPECT_TRUE(contains(msg, "onnx")) << msg;

  // The encoder file replaced by another model: the hash check refuses it.
  test::save_mean_encoder(dir / "encoder.pt", 2, 16);
  msg = error_of([&] { load_encoder(dir); });
  EXPECT_TRUE(contains(msg, "encoder.pt") && contains(msg, good.encoder.hash) &&
              contains(msg, file_hash(dir / "encoder.pt")))
      << msg;
}

TEST(Bundle, LoadEncoderLoadsABuiltinStamoEncoderBundle) {
  const fs::path dir = scratch("builtin");
  StamoEncoderOptions opt;
  opt.dim = 16;
  const StamoEncoder original(opt, 5);
  save_stamo_encoder(original, dir);
  Manifest m;
  m.env = "reach";
  m.action = {2, {-1, -1}, {1, 1}, ""};
  set_encoder(dir, m, original.info(), kStamoEncoderFile);
  write_manifest(dir, m);
  const auto enc = load_encoder(dir);
  EXPECT_EQ(enc->info().kind, "stamo-builtin");
  EXPECT_EQ(enc->info().dim, 16);
  cv::Mat img(64, 64, CV_8UC3);
  cv::randu(img, 0, 256);
  EXPECT_LT(enc->encode(img).distance(original.encode(img)), 1e-5f);
  EXPECT_NE(dynamic_cast<StamoEncoder*>(enc.get()), nullptr);
}

}  // namespace
}  // namespace stamo
