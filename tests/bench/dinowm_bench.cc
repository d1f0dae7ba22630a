// DINO-WM baseline latency: one batched predictor step (300 candidates) and one
// CEM planning call with DINO-WM's defaults (H=5, 300 samples, top-30, 30
// iterations), at the built-in encoder's dense shape (64 patches x 64) and the
// train-predictor default model (width 64, 3 blocks). Weights are untrained:
// latency does not depend on them.
#include <benchmark/benchmark.h>

#include <random>

#include "bench_main.h"
#include "stamo/latent/stamo_encoder.h"
#include "stamo/dinowm/dinowm_planner.h"

namespace {

stamo::LatentDynamicsOptions options() {
  stamo::LatentDynamicsOptions o;
  o.tokens = 64;
  o.feature_dim = 64;
  o.action_dim = 2;
  o.frameskip = 4;
  return o;
}

class FixedEncoder : public stamo::Encoder {
 public:
  stamo::EncoderInfo info() const override {
    stamo::EncoderInfo i;
    i.kind = "bench";
    i.dense_tokens = 64;
    i.dense_dim = 64;
    return i;
  }
  stamo::LatentState encode(const cv::Mat&) const override { return stamo::LatentState(2, 32); }
  stamo::MatrixRowF dense_features(const cv::Mat&) const override { return stamo::MatrixRowF::Random(64, 64); }
};

void BM_PredictorBatchedStep(benchmark::State& state) {
  stamo::set_predictor_threads(static_cast<int>(state.range(1)));
  stamo::LatentDynamics p(options(), 1);
  const stamo::MatrixRowF f = stamo::MatrixRowF::Random(64, 64);
  const Eigen::MatrixXf plans = Eigen::MatrixXf::Random(state.range(0), 8) * 0.05f;
  for (auto _ : state) benchmark::DoNotOptimize(p.rollout_cost({f}, plans, 1, f));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_PredictorBatchedStep)->Args({300, 1})->Args({300, 2})->Unit(benchmark::kMillisecond);

// The planner's "cem" search shape: the same architecture over the compact latent (2 tokens x 32,
// as models/push_cube's latent_predictor), B candidates rolled H = 5 chunks; one thread.
void BM_LatentPredictorRollout(benchmark::State& state) {
  stamo::set_predictor_threads(1);
  stamo::LatentDynamicsOptions o = options();
  o.tokens = 2;
  o.feature_dim = 32;
  stamo::LatentDynamics p(o, 1);
  const stamo::MatrixRowF f = stamo::MatrixRowF::Random(2, 32);
  const Eigen::MatrixXf plans = Eigen::MatrixXf::Random(state.range(0), 5 * 8) * 0.05f;
  for (auto _ : state) benchmark::DoNotOptimize(p.rollout_cost({f}, plans, 5, f));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_LatentPredictorRollout)->Arg(1)->Arg(20)->Arg(50)->Arg(100)->Arg(200)->Unit(benchmark::kMillisecond);

void BM_DinoWmCemCallDefaults(benchmark::State& state) {
  stamo::set_predictor_threads(static_cast<int>(state.range(0)));
  auto p = std::make_shared<const stamo::LatentDynamics>(options(), 1);
  stamo::DinoWmPlanner planner(std::make_shared<FixedEncoder>(), p);
  const stamo::MatrixRowF s = stamo::MatrixRowF::Random(64, 64), g = stamo::MatrixRowF::Random(64, 64);
  stamo::DynamicsSearchOptions o;  // DINO-WM defaults
  std::mt19937_64 rng(1);
  for (auto _ : state) benchmark::DoNotOptimize(planner.plan_features({s}, g, o, rng));
}
BENCHMARK(BM_DinoWmCemCallDefaults)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

int main(int argc, char** argv) { return stamo::bench::run_benchmarks(argc, argv); }
