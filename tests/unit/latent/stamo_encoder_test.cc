#include "stamo/latent/stamo_encoder.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "stamo/latent/encoder_training.h"
#include "stamo/latent/latent_state.h"
#include "synthetic_discs.h"

namespace stamo {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  auto d = fs::path(STAMO_BINARY_DIR) / "test_tmp" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(StamoEncoder, OutputShapesMatchOptions) {
  StamoEncoderOptions o;
  o.dim = 24;
  StamoEncoder enc(o, 1);
  const auto img = testing::disc_frame(64, 20, 20, 40, 40);
  const LatentState z = enc.encode(img);
  EXPECT_EQ(z.tokens(), 2);
  EXPECT_EQ(z.dim(), 24);
  EXPECT_TRUE(z.all_finite());
  const MatrixRowF f = enc.dense_features(img);
  EXPECT_EQ(f.rows(), 64);
  EXPECT_EQ(f.cols(), 64);
  const cv::Mat d = enc.decode(z);
  EXPECT_EQ(d.type(), CV_8UC3);
  EXPECT_EQ(d.rows, 64);
  EXPECT_EQ(d.cols, 64);
  const EncoderInfo info = enc.info();
  EXPECT_EQ(info.kind, "stamo-builtin");
  EXPECT_EQ(info.tokens, 2);
  EXPECT_EQ(info.dim, 24);
  EXPECT_EQ(info.dense_tokens, 64);
  EXPECT_EQ(info.hash.size(), 16u);
}

TEST(StamoEncoder, LinearCompressorHasTheSameShapes) {
  StamoEncoderOptions o;
  o.compressor = StamoCompressor::kLinear;
  StamoEncoder enc(o, 1);
  const LatentState z = enc.encode(testing::disc_frame(64, 20, 20, 40, 40));
  EXPECT_EQ(z.tokens(), 2);
  EXPECT_EQ(z.dim(), 32);
}

TEST(StamoEncoder, SameImageGivesTheSameLatent) {
  StamoEncoder enc({}, 2);
  const auto img = testing::disc_frame(64, 30, 22, 12, 50);
  const LatentState a = enc.encode(img), b = enc.encode(img.clone());
  EXPECT_EQ(a.matrix(), b.matrix());
  // a different image gives a different latent
  const LatentState c = enc.encode(testing::disc_frame(64, 40, 40, 12, 50));
  EXPECT_GT(a.distance(c), 0.f);
}

TEST(StamoEncoder, ParallelEncodingEqualsSerial) {
  StamoEncoder enc({}, 3);
  const auto imgs = testing::disc_frames(16, 64, 7);
  std::vector<LatentState> serial;
  for (const auto& m : imgs) serial.push_back(enc.encode(m));
  std::vector<LatentState> par(imgs.size());
  std::vector<std::thread> th;
  for (int t = 0; t < 4; ++t)
    th.emplace_back([&, t] {
      for (size_t i = t; i < imgs.size(); i += 4) par[i] = enc.encode(imgs[i]);
    });
  for (auto& t : th) t.join();
  for (size_t i = 0; i < imgs.size(); ++i) EXPECT_EQ(par[i].matrix(), serial[i].matrix()) << i;
  // one batched call agrees with single calls up to float rounding
  const auto batch = enc.encode_batch(imgs);
  ASSERT_EQ(batch.size(), imgs.size());
  for (size_t i = 0; i < imgs.size(); ++i) EXPECT_LT(batch[i].distance(serial[i]), 1e-4f * (1 + serial[i].norm()));
}

TEST(StamoEncoder, OtherSizesAreResizedWithInterArea) {
  StamoEncoder enc({}, 4);
  const auto big = testing::disc_frame(128, 40, 60, 90, 30);
  cv::Mat small;
  cv::resize(big, small, cv::Size(64, 64), 0, 0, cv::INTER_AREA);
  EXPECT_EQ(enc.encode(big).matrix(), enc.encode(small).matrix());
}

TEST(StamoEncoder, BadImagesAreRefusedWithClearErrors) {
  StamoEncoder enc({}, 5);
  EXPECT_THROW(enc.encode(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(enc.encode(cv::Mat(64, 64, CV_8UC1, cv::Scalar(0))), std::invalid_argument);
  EXPECT_THROW(enc.encode(cv::Mat(64, 64, CV_32FC3, cv::Scalar(0, 0, 0))), std::invalid_argument);
  try {
    enc.encode(cv::Mat(64, 64, CV_8UC4, cv::Scalar(0, 0, 0, 0)));
    FAIL() << "a 4-channel image was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("CV_8UC3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(enc.decode(LatentState(3, 32)), std::invalid_argument);
  EXPECT_THROW(StamoEncoder(StamoEncoderOptions{.tokens = 0}), std::invalid_argument);
  StamoEncoderOptions bad;
  bad.compressor = static_cast<StamoCompressor>(7);
  EXPECT_THROW(StamoEncoder(bad, 0), std::invalid_argument);
}

TEST(StamoEncoder, CompressorNamesParseOnlyTheirNames) {
  std::string msg;
  try {
    (void)parse_stamo_compressor("mystery");
  } catch (const std::invalid_argument& e) {
    msg = e.what();
  }
  EXPECT_EQ(msg, "unknown compressor 'mystery' (attention, linear)");
  for (const StamoCompressor c : {StamoCompressor::kAttention, StamoCompressor::kLinear})
    EXPECT_EQ(parse_stamo_compressor(to_string(c)), c);
}

TEST(StamoEncoder, SaveLoadRoundTripKeepsLatentsAndHash) {
  const auto dir = temp_dir("stamo_roundtrip");
  StamoEncoderOptions o;
  o.dim = 16;
  StamoEncoder enc(o, 6);
  enc.save(dir);
  ASSERT_TRUE(fs::exists(dir / kStamoEncoderFile));
  const auto loaded = StamoEncoder::load(dir);
  const auto img = testing::disc_frame(64, 33, 21, 10, 44);
  EXPECT_EQ(loaded->encode(img).matrix(), enc.encode(img).matrix());
  EXPECT_EQ(loaded->info().hash, enc.info().hash);
  EXPECT_EQ(loaded->options().dim, 16);
  // decoder is saved too
  const cv::Mat a = enc.decode(enc.encode(img)), b = loaded->decode(loaded->encode(img));
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  // through the generic entry point
  const std::unique_ptr<Encoder> generic = load_stamo_encoder(dir / kStamoEncoderFile);
  EXPECT_EQ(generic->info().kind, "stamo-builtin");
  EXPECT_NE(dynamic_cast<const StamoEncoder*>(generic.get()), nullptr);
  // different weights give a different hash
  EXPECT_NE(StamoEncoder(o, 7).info().hash, enc.info().hash);
}

TEST(StamoEncoder, MissingTruncatedOrForeignFilesAreRefusedNamingTheFile) {
  const auto dir = temp_dir("stamo_badfiles");
  auto expect_refused = [](const fs::path& p) {
    try {
      StamoEncoder::load(p);
      FAIL() << "loaded " << p;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(p.filename().string()), std::string::npos) << e.what();
    }
  };
  expect_refused(dir / "missing.pt");
  StamoEncoder({}, 8).save(dir / "good.pt");
  {
    std::ifstream in(dir / "good.pt", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream out(dir / "truncated.pt", std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  }
  expect_refused(dir / "truncated.pt");
  {
    std::ofstream out(dir / "foreign.pt");
    out << "this is not a model\n";
  }
  expect_refused(dir / "foreign.pt");
}

TEST(StamoEncoder, InterpolationEndpointsEqualTheTwoEncodings) {
  StamoEncoder enc({}, 9);
  const auto a = testing::disc_frame(64, 15, 15, 50, 50), b = testing::disc_frame(64, 50, 15, 15, 50);
  const LatentState za = enc.encode(a), zb = enc.encode(b);
  const auto path = interpolate(za, zb, 8);
  ASSERT_EQ(path.size(), 9u);
  EXPECT_EQ(path.front().matrix(), za.matrix());
  EXPECT_EQ(path.back().matrix(), zb.matrix());
  EXPECT_EQ(enc.decode_batch(path).size(), 9u);
}

TEST(EncoderTraining, BackgroundIsThePerPixelMedian) {
  const auto frames = testing::disc_frames(101, 64, 10);
  const cv::Mat bg = estimate_background(frames, 1000, 1);
  // discs cover every pixel in far fewer than half the frames: the median is the table
  const cv::Mat table(64, 64, CV_8UC3, cv::Scalar(150, 150, 140));
  EXPECT_EQ(cv::norm(bg, table, cv::NORM_INF), 0.0);
  EXPECT_THROW(estimate_background({}, 10, 1), std::invalid_argument);
}

TEST(EncoderTraining, AFewStepsOnMovingDiscsLowerTheLoss) {
  const auto frames = testing::disc_frames(256, 64, 11);
  EncoderTrainingOptions o;
  o.model.dim = 16;
  o.model.decoder_grid = 16;  // a cheaper decoder keeps the test short
  o.steps = 60;
  o.batch = 8;
  o.lr = 2e-3;
  o.seed = 3;
  o.threads = 2;
  std::vector<float> losses;
  auto res = train_stamo_encoder(frames, o, {}, false, [&](const TrainingProgress& p) { losses.push_back(p.loss); });
  ASSERT_EQ(losses.size(), 60u);
  float first = 0, last = 0;
  for (int i = 0; i < 10; ++i) first += losses[i], last += losses[50 + i];
  EXPECT_LT(last, 0.6f * first) << "first 10 steps " << first / 10 << ", last 10 " << last / 10;
  EXPECT_EQ(res.steps_done, 60);
  EXPECT_EQ(res.background.type(), CV_8UC3);
  // the trained encoder still encodes
  EXPECT_TRUE(res.encoder.encode(frames[0]).all_finite());
}

TEST(EncoderTraining, DecoderCanvasStartsAtTheBackgroundAndRoundTrips) {
  const auto dir = temp_dir("stamo_canvas");
  const auto frames = testing::disc_frames(64, 64, 13);
  EncoderTrainingOptions o;
  o.model.dim = 8;
  o.model.decoder_grid = 8;
  o.model.decoder_canvas = true;
  o.steps = 1;
  o.batch = 4;
  o.lr = 1e-6;  // one tiny step: the canvas is still (almost) its initial value
  o.seed = 5;
  auto res = train_stamo_encoder(frames, o, {}, false);
  // Untrained, the grid part of the decoder outputs small values: with the
  // canvas the decoded frame is the table (the median background), without
  // it a dark image far from the table.
  auto plain = o;
  plain.model.decoder_canvas = false;
  auto res_plain = train_stamo_encoder(frames, plain, {}, false);
  const cv::Mat table(64, 64, CV_8UC3, cv::Scalar(150, 150, 140));
  const double with_canvas = cv::norm(res.encoder.decode(res.encoder.encode(frames[0])), table, cv::NORM_L1);
  const double without = cv::norm(res_plain.encoder.decode(res_plain.encoder.encode(frames[0])), table, cv::NORM_L1);
  EXPECT_LT(with_canvas, 0.5 * without) << "canvas decoder " << with_canvas << " vs plain " << without;
  // save / load keeps the option, the weights and the hash
  save_stamo_encoder(res.encoder, dir);
  const auto loaded = StamoEncoder::load(dir);
  EXPECT_TRUE(loaded->options().decoder_canvas);
  EXPECT_EQ(loaded->info().hash, res.encoder.info().hash);
  EXPECT_NE(loaded->info().hash, res_plain.encoder.info().hash);
  EXPECT_EQ(cv::norm(loaded->decode(loaded->encode(frames[1])), res.encoder.decode(res.encoder.encode(frames[1])),
                     cv::NORM_INF),
            0.0);
}

TEST(EncoderTraining, ResumeFromACheckpointContinuesWhereItStopped) {
  const auto dir = temp_dir("stamo_resume");
  const auto frames = testing::disc_frames(64, 64, 12);
  EncoderTrainingOptions o;
  o.model.dim = 8;
  o.model.decoder_grid = 8;
  o.steps = 12;
  o.batch = 4;
  o.seed = 5;
  o.checkpoint_every = 6;
  const auto ckpt = dir / "checkpoint.pt";
  // a full run
  auto full = train_stamo_encoder(frames, o, ckpt, false);
  // a run that is "interrupted" after 6 steps: stop by throwing from the callback
  fs::remove(ckpt);
  try {
    train_stamo_encoder(frames, o, ckpt, false, [](const TrainingProgress& p) {
      if (p.step == 7) throw std::runtime_error("interrupt");
    });
  } catch (const std::runtime_error&) {
  }
  ASSERT_TRUE(fs::exists(ckpt));
  auto resumed = train_stamo_encoder(frames, o, ckpt, true);
  EXPECT_EQ(resumed.resumed_from, 6);
  EXPECT_EQ(resumed.steps_done, 6);
  const auto img = frames[3];
  EXPECT_LT(resumed.encoder.encode(img).distance(full.encoder.encode(img)), 1e-4f);
  // a checkpoint made with other options is refused
  auto other = o;
  other.model.dim = 9;
  EXPECT_THROW(train_stamo_encoder(frames, other, ckpt, true), std::invalid_argument);
}

TEST(StamoEncoderOptions, ValidateRefusesEachBadSizeNamingItAndTrainingOptionsOutOfRange) {
  EXPECT_NO_THROW(StamoEncoderOptions{}.validate());
  StamoEncoderOptions o;
  o.grid = 4;  // not image_size / 8
  try {
    o.validate();
    ADD_FAILURE() << "grid 4 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("grid"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(EncoderTrainingOptions{}.validate());
  for (auto set : std::vector<void (*)(EncoderTrainingOptions&)>{
           [](EncoderTrainingOptions& t) { t.steps = 0; }, [](EncoderTrainingOptions& t) { t.lr = -1; },
           [](EncoderTrainingOptions& t) { t.warmup_fraction = 1.5; }, [](EncoderTrainingOptions& t) { t.threads = 0; },
           [](EncoderTrainingOptions& t) { t.fg_threshold = 2; }, [](EncoderTrainingOptions& t) { t.checkpoint_every = -1; },
           [](EncoderTrainingOptions& t) { t.model.dim = 0; }}) {
    EncoderTrainingOptions t;
    set(t);
    EXPECT_THROW(t.validate(), std::invalid_argument);
  }
}

}  // namespace
}  // namespace stamo
