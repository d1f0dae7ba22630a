// Latency of the built-in StaMo encoder: one image at 64x64 and 128x128
// (resized to 64x64 inside encode), batch throughput, dense features, decode,
// and one training step. Untrained weights of the default architecture
// (2 x 32, attention compressor) unless STAMO_BENCH_ENCODER names a bundle
// folder or encoder.pt. Encode runs on one torch thread.
//
// Run (one core): taskset -c 0 build-enc/tests/bench/stamo_bench_encoder
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <random>
#include <thread>

#include "bench_main.h"
#include "stamo/latent/encoder_training.h"
#include "stamo/latent/stamo_encoder.h"

namespace stamo {
namespace {

std::unique_ptr<StamoEncoder> bench_encoder() {
  if (const char* p = std::getenv("STAMO_BENCH_ENCODER")) return StamoEncoder::load(p);
  return std::make_unique<StamoEncoder>(StamoEncoderOptions{}, 1);
}

const StamoEncoder& encoder() {
  static const std::unique_ptr<StamoEncoder> e = bench_encoder();
  return *e;
}

cv::Mat scene(int size, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.15 * size, 0.85 * size);
  cv::Mat m(size, size, CV_8UC3, cv::Scalar(150, 150, 140));
  cv::circle(m, cv::Point(int(u(rng)), int(u(rng))), size / 10, cv::Scalar(220, 40, 40), cv::FILLED);
  cv::circle(m, cv::Point(int(u(rng)), int(u(rng))), size / 12, cv::Scalar(40, 60, 230), cv::FILLED);
  return m;
}

void set_one_thread() { set_torch_threads(1); }

void BM_EncodeOne(benchmark::State& st) {
  set_one_thread();
  const int size = static_cast<int>(st.range(0));
  const cv::Mat img = scene(size, 3);
  const auto& enc = encoder();
  for (auto _ : st) benchmark::DoNotOptimize(enc.encode(img));
  st.SetLabel(std::to_string(size) + "x" + std::to_string(size));
}
BENCHMARK(BM_EncodeOne)->Arg(64)->Arg(128)->Unit(benchmark::kMillisecond);

void BM_EncodeBatch(benchmark::State& st) {
  set_one_thread();
  const int n = static_cast<int>(st.range(0));
  std::vector<cv::Mat> imgs;
  for (int i = 0; i < n; ++i) imgs.push_back(scene(64, uint64_t(i)));
  const auto& enc = encoder();
  for (auto _ : st) benchmark::DoNotOptimize(enc.encode_batch(imgs));
  st.SetItemsProcessed(st.iterations() * n);
}
BENCHMARK(BM_EncodeBatch)->Arg(16)->Arg(64)->Unit(benchmark::kMillisecond);

void BM_DenseFeatures(benchmark::State& st) {
  set_one_thread();
  const cv::Mat img = scene(64, 4);
  const auto& enc = encoder();
  for (auto _ : st) benchmark::DoNotOptimize(enc.dense_features(img));
}
BENCHMARK(BM_DenseFeatures)->Unit(benchmark::kMillisecond);

void BM_Decode(benchmark::State& st) {
  set_one_thread();
  const auto& enc = encoder();
  const LatentState z = enc.encode(scene(64, 5));
  for (auto _ : st) benchmark::DoNotOptimize(enc.decode(z));
}
BENCHMARK(BM_Decode)->Unit(benchmark::kMillisecond);

/// Steps of training at batch 32 with `range(0)` torch threads (per step time).
void BM_TrainStep(benchmark::State& st) {
  std::vector<cv::Mat> frames;
  for (int i = 0; i < 256; ++i) frames.push_back(scene(64, uint64_t(100 + i)));
  EncoderTrainingOptions o;
  o.steps = 10;
  o.batch = 32;
  o.threads = static_cast<int>(st.range(0));
  o.background_frames = 64;
  for (auto _ : st) {
    auto r = train_stamo_encoder(frames, o);
    benchmark::DoNotOptimize(r.final_loss_ema);
  }
  st.SetItemsProcessed(st.iterations() * o.steps);
  st.SetLabel("items = training steps of batch 32");
}
BENCHMARK(BM_TrainStep)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace stamo

int main(int argc, char** argv) { return stamo::bench::run_benchmarks(argc, argv); }
