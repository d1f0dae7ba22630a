#include "stamo/latent/torchscript_encoder.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "torchscript_fixture.h"

namespace stamo {
namespace {
namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path d = fs::path(STAMO_BINARY_DIR) / "test-scratch" / "torchscript_encoder" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_text(const fs::path& p, const std::string& s) {
  std::ofstream(p, std::ios::binary) << s;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TorchScriptSidecar mean_sidecar(int size, int tokens, int dim) {
  TorchScriptSidecar sc;
  sc.width = sc.height = size;
  sc.tokens = tokens;
  sc.dim = dim;
  sc.dense_method = "dense_features";
  return sc;
}

/// A mean encoder fixture with its sidecar next to it (model.pt + model.pt.json).
fs::path make_mean_fixture(const fs::path& dir, const TorchScriptSidecar& sc) {
  const fs::path file = dir / "model.pt";
  test::save_mean_encoder(file, sc.tokens, sc.dim, !sc.dense_method.empty());
  write_text(file.string() + ".json", sc.to_json());
  return file;
}

cv::Mat uniform(int w, int h, cv::Vec3b rgb) { return cv::Mat(h, w, CV_8UC3, cv::Scalar(rgb[0], rgb[1], rgb[2])); }

cv::Mat random_image(int w, int h, unsigned seed) {
  cv::Mat m(h, w, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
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

TEST(TorchScriptEncoder, EncodesWithTheSidecarNormalisationAndChannelOrder) {
  const fs::path dir = scratch("normalisation");
  TorchScriptSidecar sc = mean_sidecar(16, 2, 4);
  sc.channel_order = ChannelOrder::kBgr;
  sc.mean = {0.1f, 0.2f, 0.3f};
  sc.std = {0.5f, 0.25f, 2.0f};
  const auto enc = TorchScriptEncoder::load(make_mean_fixture(dir, sc));
  const cv::Vec3b rgb(10, 100, 200);
  // Channel c of the module input is (pixel[order[c]] / 255 - mean[c]) / std[c], order = b, g, r.
  const float in[3] = {(200 / 255.f - 0.1f) / 0.5f, (100 / 255.f - 0.2f) / 0.25f,
                       (10 / 255.f - 0.3f) / 2.0f};
  const MatrixRowF dense = enc->dense_features(uniform(16, 16, rgb));
  ASSERT_EQ(dense.rows(), 256);
  ASSERT_EQ(dense.cols(), 3);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(dense(37, c), in[c], 1e-5f) << "channel " << c;
  const LatentState z = enc->encode(uniform(16, 16, rgb));
  ASSERT_EQ(z.tokens(), 2);
  ASSERT_EQ(z.dim(), 4);
  for (int j = 0; j < 8; ++j) {
    float expect = 0;
    for (int c = 0; c < 3; ++c) expect += in[c] * 0.01f * (j + 1) * (c + 1);
    EXPECT_NEAR(z.flat()[j], expect, 1e-5f) << "element " << j;
  }
}

TEST(TorchScriptEncoder, InfoReportsShapeSizeDenseAndFileHash) {
  const fs::path dir = scratch("info");
  const auto enc = TorchScriptEncoder::load(make_mean_fixture(dir, mean_sidecar(12, 2, 5)));
  const EncoderInfo i = enc->info();
  EXPECT_EQ(i.kind, "torchscript");
  EXPECT_EQ(i.tokens, 2);
  EXPECT_EQ(i.dim, 5);
  EXPECT_EQ(i.width, 12);
  EXPECT_EQ(i.height, 12);
  EXPECT_EQ(i.dense_tokens, 144);  // measured at load: the sidecar gave no dense_shape
  EXPECT_EQ(i.dense_dim, 3);
  EXPECT_EQ(i.hash.size(), 64u);  // SHA-256 of the file, hex
  EXPECT_FALSE(i.preprocessing.empty());
}

TEST(TorchScriptEncoder, SameImageGivesTheSameLatentAndOtherSizesAreResized) {
  const fs::path dir = scratch("resize");
  const auto enc = TorchScriptEncoder::load(make_mean_fixture(dir, mean_sidecar(16, 2, 4)));
  const cv::Mat img = random_image(16, 16, 1);
  const LatentState a = enc->encode(img), b = enc->encode(img.clone());
  EXPECT_TRUE((a.matrix().array() == b.matrix().array()).all());
  // A uniform image keeps its colour under resizing: same latent at any size.
  const cv::Vec3b rgb(30, 60, 90);
  const LatentState exact = enc->encode(uniform(16, 16, rgb));
  EXPECT_LT(enc->encode(uniform(64, 48, rgb)).distance(exact), 1e-5f);
  EXPECT_LT(enc->encode(uniform(5, 7, rgb)).distance(exact), 1e-5f);
  EXPECT_EQ(enc->preprocess(random_image(40, 40, 2)).size(), 3u * 16 * 16);
}

TEST(TorchScriptEncoder, EmptyOrNonRgbImageIsInvalidArgument) {
  const fs::path dir = scratch("bad_image");
  const auto enc = TorchScriptEncoder::load(make_mean_fixture(dir, mean_sidecar(8, 2, 4)));
  EXPECT_THROW(enc->encode(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(enc->encode(cv::Mat(8, 8, CV_8UC1, cv::Scalar(3))), std::invalid_argument);
  EXPECT_THROW(enc->encode(cv::Mat(8, 8, CV_32FC3, cv::Scalar(0.5))), std::invalid_argument);
  EXPECT_THROW(enc->dense_features(cv::Mat()), std::invalid_argument);
}

TEST(TorchScriptEncoder, ConcurrentAndBatchEncodingEqualSerialEncoding) {
  const fs::path dir = scratch("threads");
  const auto enc = TorchScriptEncoder::load(make_mean_fixture(dir, mean_sidecar(16, 2, 8)));
  std::vector<cv::Mat> imgs;
  for (unsigned i = 0; i < 24; ++i) imgs.push_back(random_image(16, 16, 100 + i));
  std::vector<LatentState> serial;
  for (const auto& im : imgs) serial.push_back(enc->encode(im));
  const auto batch = enc->encode_batch(imgs);
  ASSERT_EQ(batch.size(), imgs.size());
  std::vector<LatentState> par(imgs.size());
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (size_t i = t; i < imgs.size(); i += 4) par[i] = enc->encode(imgs[i]);
    });
  for (auto& t : threads) t.join();
  for (size_t i = 0; i < imgs.size(); ++i) {
    EXPECT_TRUE((batch[i].matrix().array() == serial[i].matrix().array()).all()) << i;
    EXPECT_TRUE((par[i].matrix().array() == serial[i].matrix().array()).all()) << i;
  }
  const auto dense = enc->dense_features_batch({imgs[0], imgs[1]});
  ASSERT_EQ(dense.size(), 2u);
  EXPECT_TRUE((dense[1].array() == enc->dense_features(imgs[1]).array()).all());
}

TEST(TorchScriptEncoder, WrongOutputShapeIsRefusedNamingFileAndBothShapes) {
  const fs::path dir = scratch("wrong_shape");
  const fs::path file = dir / "model.pt";
  test::save_mean_encoder(file, 2, 4);
  TorchScriptSidecar sc = mean_sidecar(8, 2, 8);  // the module gives [1, 2, 4]
  write_text(file.string() + ".json", sc.to_json());
  const std::string msg = error_of([&] { TorchScriptEncoder::load(file); });
  EXPECT_NE(msg.find(file.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("[1, 2, 4]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("[1, 2, 8]"), std::string::npos) << msg;
  // Same for a dense_shape that does not match the dense method.
  sc = mean_sidecar(8, 2, 4);
  sc.dense_tokens = 10;
  sc.dense_dim = 3;
  const std::string dmsg = error_of([&] { TorchScriptEncoder::load(file, sc); });
  EXPECT_NE(dmsg.find("[1, 64, 3]"), std::string::npos) << dmsg;
  EXPECT_NE(dmsg.find("[1, 10, 3]"), std::string::npos) << dmsg;
}

TEST(TorchScriptEncoder, TruncatedFileIsRefusedNamingTheFile) {
  const fs::path dir = scratch("truncated");
  const fs::path good = make_mean_fixture(dir, mean_sidecar(8, 2, 4));
  const std::string bytes = read_text(good);
  ASSERT_GT(bytes.size(), 200u);
  const fs::path cut = dir / "cut.pt";
  write_text(cut, bytes.substr(0, bytes.size() / 2));
  fs::copy_file(good.string() + ".json", cut.string() + ".json");
  const std::string msg = error_of([&] { TorchScriptEncoder::load(cut); });
  EXPECT_NE(msg.find(cut.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("not a loadable TorchScript"), std::string::npos) << msg;
}

TEST(TorchScriptEncoder, ForeignOrGarbageFileIsRefusedNamingTheFile) {
  const fs::path dir = scratch("garbage");
  TorchScriptSidecar sc = mean_sidecar(8, 2, 4);
  const fs::path noise = dir / "noise.pt";
  std::string bytes(4096, '\0');
  std::mt19937 rng(7);
  for (auto& b : bytes) b = static_cast<char>(rng());
  write_text(noise, bytes);
  const fs::path text = dir / "text.pt";
  write_text(text, "this is not a model\n");
  const fs::path zip = dir / "zip.pt";  // a zip archive, but not TorchScript
  write_text(zip, std::string("PK\x05\x06", 4) + std::string(18, '\0'));
  for (const fs::path& f : {noise, text, zip}) {
    EXPECT_THROW(TorchScriptEncoder::load(f, sc), std::runtime_error) << f;
    const std::string msg = error_of([&] { TorchScriptEncoder::load(f, sc); });
    EXPECT_NE(msg.find(f.string()), std::string::npos) << msg;
  }
  const std::string missing = error_of([&] { TorchScriptEncoder::load(dir / "absent.pt", sc); });
  EXPECT_NE(missing.find("absent.pt"), std::string::npos) << missing;
}

TEST(TorchScriptEncoder, MismatchedOrMalformedSidecarIsRefused) {
  const fs::path dir = scratch("sidecar");
  // Input size: the module only accepts 8x8, the sidecar says 16x16.
  const fs::path fixed = dir / "fixed.pt";
  test::save_fixed_size_encoder(fixed, 8, 2, 4);
  TorchScriptSidecar sc = mean_sidecar(16, 2, 4);
  sc.dense_method.clear();
  std::string msg = error_of([&] { TorchScriptEncoder::load(fixed, sc); });
  EXPECT_NE(msg.find(fixed.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("[1, 3, 16, 16]"), std::string::npos) << msg;
  sc.width = sc.height = 8;
  EXPECT_NO_THROW(TorchScriptEncoder::load(fixed, sc));
  // A dense method the module does not have.
  sc.dense_method = "patch_tokens";
  msg = error_of([&] { TorchScriptEncoder::load(fixed, sc); });
  EXPECT_NE(msg.find("patch_tokens"), std::string::npos) << msg;
  // Malformed sidecar files name the sidecar.
  const fs::path model = make_mean_fixture(dir, mean_sidecar(8, 2, 4));
  const fs::path side = dir / "side.json";
  for (const std::string& bad :
       {std::string("{not json"), std::string(R"({"width": 8, "height": 8})"),
        std::string(R"({"width": 8, "height": 8, "output_shape": [2, 4]})"),
        std::string(R"({"width": 8, "height": 8, "output_shape": [1, 2, 4], "channel_order": "yuv"})"),
        std::string(R"({"width": 8, "height": 8, "output_shape": [1, 2, 4], "mean": [0.5, 0.5]})"),
        std::string(R"({"width": 8, "height": 8, "output_shape": [1, 2, 4], "std": [1, 0, 1]})"),
        std::string(R"({"width": "8", "height": 8, "output_shape": [1, 2, 4]})"),
        std::string(R"({"width": 0, "height": 8, "output_shape": [1, 2, 4]})")}) {
    write_text(side, bad);
    msg = error_of([&] { TorchScriptEncoder::load(model, side); });
    EXPECT_NE(msg.find(side.string()), std::string::npos) << bad << " -> " << msg;
  }
  // No sidecar at all.
  fs::remove(model.string() + ".json");
  msg = error_of([&] { TorchScriptEncoder::load(model); });
  EXPECT_NE(msg.find("model.pt.json"), std::string::npos) << msg;
}

TEST(TorchScriptEncoder, DenseFeaturesWithoutADenseMethodThrow) {
  const fs::path dir = scratch("no_dense");
  TorchScriptSidecar sc = mean_sidecar(8, 2, 4);
  sc.dense_method.clear();
  const auto enc = TorchScriptEncoder::load(make_mean_fixture(dir, sc));
  EXPECT_EQ(enc->info().dense_tokens, 0);
  EXPECT_THROW(enc->dense_features(random_image(8, 8, 3)), std::runtime_error);
}

TEST(TorchScriptSidecar, RoundTripsThroughJson) {
  TorchScriptSidecar sc = mean_sidecar(224, 2, 1024);
  sc.channel_order = ChannelOrder::kBgr;
  sc.mean = {0.4f, 0.5f, 0.6f};
  sc.std = {0.2f, 0.3f, 0.4f};
  sc.dense_tokens = 256;
  sc.dense_dim = 384;
  EXPECT_EQ(nlohmann::json::parse(sc.to_json())["channel_order"], "bgr") << "the sidecar spells it by name";
  const TorchScriptSidecar r = TorchScriptSidecar::from_json(sc.to_json(), "test");
  EXPECT_EQ(r.width, 224);
  EXPECT_EQ(r.channel_order, ChannelOrder::kBgr);
  EXPECT_EQ(r.mean, sc.mean);
  EXPECT_EQ(r.std, sc.std);
  EXPECT_FLOAT_EQ(r.scale, sc.scale);
  EXPECT_EQ(r.tokens, 2);
  EXPECT_EQ(r.dim, 1024);
  EXPECT_EQ(r.dense_method, "dense_features");
  EXPECT_EQ(r.dense_tokens, 256);
  EXPECT_EQ(r.dense_dim, 384);
}

// Hostile sidecars (found by fuzz_sidecar): numbers beyond a double or beyond int in a size or a
// shape are refused naming the key, never converted out of range.
TEST(TorchScriptSidecar, AnUnknownChannelOrderIsRefusedNamingTheKeyAndTheValue) {
  nlohmann::json j = nlohmann::json::parse(mean_sidecar(8, 2, 4).to_json());
  j["channel_order"] = "yuv\n";
  std::string msg;
  try {
    TorchScriptSidecar::from_json(j.dump(), "enc.pt.json");
  } catch (const std::runtime_error& e) {
    msg = e.what();
  }
  EXPECT_EQ(msg, "enc.pt.json: channel_order: unknown channel order 'yuv\\n' (rgb, bgr)");
  EXPECT_EQ(parse_channel_order(to_string(ChannelOrder::kBgr)), ChannelOrder::kBgr);
}

TEST(TorchScriptSidecar, OutOfRangeNumbersAreRefusedNamingTheKey) {
  const std::string good = mean_sidecar(224, 2, 1024).to_json();
  auto with = [&](const std::string& key, const std::string& value) {
    nlohmann::json j = nlohmann::json::parse(good);
    j[key] = nlohmann::json::parse(value);
    try {
      TorchScriptSidecar::from_json(j.dump(), "enc.pt.json");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
           {"width", "2.2e24"}, {"width", "4294967296"}, {"height", "2.5"},
           {"output_shape", "[1, 2, 3.3e35]"}, {"output_shape", "[1, 2, -1e300]"}, {"output_shape", "[1, \"2\", 3]"},
           {"std", "[2.151e307, 0.25, 0.25]"}, {"mean", "[0.5, 1e39, 0.5]"}, {"scale", "1e300"}}) {
    const std::string msg = with(key, value);
    EXPECT_NE(msg.find("enc.pt.json"), std::string::npos) << key << " = " << value << ": " << msg;
    EXPECT_NE(msg.find(key), std::string::npos) << key << " = " << value << ": " << msg;
  }
  EXPECT_THROW(TorchScriptSidecar::from_json("{\"width\": 221e3084}", "enc.pt.json"), std::runtime_error);
}

// ---- Files saved by PyTorch itself (tests/fixtures/make_torchscript_encoder.py).

const char* kSystemPython = "/usr/bin/python3";

/// Runs the fixture script once per test binary; "" on success, else why not.
const std::string& pytorch_fixtures(fs::path* out_dir) {
  static fs::path dir = fs::path(STAMO_BINARY_DIR) / "test-scratch" / "pytorch_fixtures";
  static const std::string status = [] {
    const std::string probe = std::string(kSystemPython) + " -c 'import torch' >/dev/null 2>&1";
    if (std::system(probe.c_str()) != 0)
      return std::string(kSystemPython) +
             " cannot import torch (install Debian's python3-torch: scripts/install-deps.sh)";
    const std::string log = (fs::path(STAMO_BINARY_DIR) / "test-scratch" / "pytorch_fixtures.log").string();
    fs::create_directories(dir);
    const std::string cmd = std::string(kSystemPython) + " " + STAMO_SOURCE_DIR +
                            "/tests/fixtures/make_torchscript_encoder.py --out " + dir.string() +
                            " >" + log + " 2>&1";
    if (std::system(cmd.c_str()) != 0) return "FAILED: " + cmd + " (see " + log + ")";
    return std::string();
  }();
  *out_dir = dir;
  return status;
}

/// The image the fixture script documents: (7x + 13y + 50c + (x*y) % 17) % 256, RGB.
cv::Mat fixture_image(int w, int h) {
  cv::Mat m(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c)
        m.at<cv::Vec3b>(y, x)[c] = static_cast<uint8_t>((7 * x + 13 * y + 50 * c + (x * y) % 17) % 256);
  return m;
}

void expect_matches_pytorch(const std::string& name) {
  fs::path dir;
  const std::string& status = pytorch_fixtures(&dir);
  if (status.rfind("FAILED", 0) == 0) FAIL() << status;
  if (!status.empty()) GTEST_SKIP() << status;
  const auto enc = TorchScriptEncoder::load(dir / (name + "_encoder.pt"));
  const auto expected = nlohmann::json::parse(read_text(dir / (name + "_expected.json")));
  const auto& zl = expected.at("latent");
  const auto& dl = expected.at("dense");
  const cv::Mat img = fixture_image(enc->info().width, enc->info().height);
  const LatentState z = enc->encode(img);
  ASSERT_EQ(z.tokens(), static_cast<int>(zl.size()));
  ASSERT_EQ(z.dim(), static_cast<int>(zl[0].size()));
  double max_err = 0;
  for (int t = 0; t < z.tokens(); ++t)
    for (int d = 0; d < z.dim(); ++d)
      max_err = std::max(max_err, std::abs(z.matrix()(t, d) - zl[t][d].get<double>()));
  EXPECT_LT(max_err, 1e-4) << name << " latent differs from PyTorch's";
  const MatrixRowF dense = enc->dense_features(img);
  ASSERT_EQ(dense.rows(), static_cast<int>(dl.size()));
  ASSERT_EQ(dense.cols(), static_cast<int>(dl[0].size()));
  double max_dense = 0;
  for (int i = 0; i < dense.rows(); ++i)
    for (int j = 0; j < dense.cols(); ++j)
      max_dense = std::max(max_dense, std::abs(dense(i, j) - dl[i][j].get<double>()));
  EXPECT_LT(max_dense, 1e-4) << name << " dense features differ from PyTorch's";
  // The latent is not trivially constant: another image gives another latent.
  EXPECT_GT(enc->encode(random_image(32, 32, 9)).distance(z), 1e-3f);
}

TEST(TorchScriptEncoderPyTorch, TracedConvEncoderMatchesPyTorchOutputs) {
  expect_matches_pytorch("conv");
}

TEST(TorchScriptEncoderPyTorch, TracedVitWithMultiheadAttentionMatchesPyTorchOutputs) {
  expect_matches_pytorch("vit");
}

}  // namespace
}  // namespace stamo
