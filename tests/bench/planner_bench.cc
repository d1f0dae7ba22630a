// Per-stage latency of the goal-image planner (encode x2, latent path, head,
// refine) at 64x64. With a shipped bundle (STAMO_BENCH_MODEL, default
// models/reach and models/wall) it times the real pipeline; the synthetic
// cases time the stages on a 2 x 32 latent with an untrained StamoEncoder of
// the default architecture, a ridge head and a manifold with a wall, so the
// numbers exist before any bundle is trained.
//
// Run (one core): taskset -c 0 build-path/tests/bench/planner_bench
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <Eigen/Dense>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "bench_main.h"
#include "stamo/latent/stamo_encoder.h"
#include "stamo/models/action_head.h"
#include "stamo/models/forward_model.h"
#include "stamo/path/latent_path.h"
#include "stamo/path/manifold.h"
#include "stamo/planner/planner.h"
#include "stamo/optimize/refiner.h"

namespace stamo {
namespace {

constexpr int kT = 2, kD = 32, kChunk = 4, kA = 2;

/// Latents of a 2-D world with a wall (x in [0.4, 0.6] blocked below y = 0.8),
/// embedded isometrically in 2 x 32.
struct Synthetic {
  Eigen::MatrixXf q;
  Synthetic() {
    std::mt19937 rng(5);
    std::normal_distribution<float> n;
    Eigen::MatrixXf a(kT * kD, kT * kD);
    for (int i = 0; i < a.size(); ++i) a(i) = n(rng);
    Eigen::HouseholderQR<Eigen::MatrixXf> qr(a);
    q = qr.householderQ() * Eigen::MatrixXf::Identity(kT * kD, 2);
  }
  LatentState z(double x, double y) const {
    return LatentState::from_flat(q * Eigen::Vector2f(static_cast<float>(x), static_cast<float>(y)), kT, kD);
  }
  std::shared_ptr<const LatentManifold> manifold() const {
    std::vector<LatentState> pts;
    for (int i = 0; i <= 60; ++i)
      for (int j = 0; j <= 60; ++j) {
        const double x = i / 60.0, y = j / 60.0;
        if (!(x > 0.4 && x < 0.6 && y < 0.8)) pts.push_back(z(x, y));
      }
    std::mt19937_64 rng(1);
    ManifoldOptions o;
    o.max_points = 4000;
    return std::make_shared<LatentManifold>(LatentManifold::build(pts, o, rng, kChunk, 0.05));
  }
};

std::shared_ptr<const StamoEncoder> untrained_encoder() {
  static auto enc = std::make_shared<const StamoEncoder>(StamoEncoderOptions{}, 1);
  return enc;
}

std::shared_ptr<const ActionHead> ridge_head(const std::string& encoder_hash) {
  std::mt19937 rng(2);
  std::normal_distribution<double> n;
  Eigen::MatrixXd x(400, kT * kD), y(400, kChunk * kA);
  for (int i = 0; i < x.size(); ++i) x(i) = n(rng);
  for (int i = 0; i < y.size(); ++i) y(i) = 0.01 * n(rng);
  RidgeRegression r;
  r.fit_fixed(x, y, 1e-2);
  HeadSpec s;
  s.tokens = kT;
  s.dim = kD;
  s.input_dim = kT * kD;
  s.chunk = kChunk;
  s.action_dim = kA;
  s.encoder_hash = encoder_hash;
  return std::make_shared<LinearHead>(s, r);
}

std::unique_ptr<Planner> synthetic_planner(bool with_manifold) {
  static Synthetic syn;
  PlannerParts p;
  p.encoder = untrained_encoder();
  p.linear_head = ridge_head(p.encoder->info().hash);
  if (with_manifold) p.manifold = syn.manifold();
  p.action_low = Eigen::Vector2d::Constant(-0.05);
  p.action_high = Eigen::Vector2d::Constant(0.05);
  p.chunk = kChunk;
  p.motion_length = 0.05;
  return std::make_unique<Planner>(p);
}

cv::Mat image(int seed) {
  cv::Mat m(64, 64, CV_8UC3);
  cv::randu(m, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::circle(m, cv::Point(10 + seed * 7 % 40, 30), 5, cv::Scalar(0, 0, 255), cv::FILLED);
  return m;
}

void report(benchmark::State& st, const PlanTimings& t, int n) {
  st.counters["encode_ms"] = t.encode_ms / n;
  st.counters["path_ms"] = t.path_ms / n;
  st.counters["head_ms"] = t.head_ms / n;
  st.counters["refine_ms"] = t.refine_ms / n;
  st.counters["search_ms"] = t.search_ms / n;
  st.counters["total_ms"] = t.total_ms / n;
}

void accumulate(PlanTimings& a, const PlanTimings& t) {
  a.encode_ms += t.encode_ms, a.path_ms += t.path_ms, a.head_ms += t.head_ms;
  a.refine_ms += t.refine_ms, a.search_ms += t.search_ms, a.total_ms += t.total_ms;
}

void BM_EncodeOne(benchmark::State& st) {
  const auto enc = untrained_encoder();
  const cv::Mat img = image(1);
  for (auto _ : st) benchmark::DoNotOptimize(enc->encode(img));
}
BENCHMARK(BM_EncodeOne)->Unit(benchmark::kMillisecond);

void BM_SyntheticPlanStraight(benchmark::State& st) {
  const auto planner = synthetic_planner(true);
  // Start and goal both off the synthetic manifold would trigger OMPL: plan latents instead of
  // random images for the path, and time the two encodes on images separately in BM_EncodeOne.
  static Synthetic syn;
  PlanOptions o;
  o.refine = st.range(0) != 0;
  PlanTimings sum;
  int n = 0;
  for (auto _ : st) {
    const PlanResult r = planner->plan_latent(syn.z(0.1, 0.1), syn.z(0.3, 0.5), o);
    if (!r) st.SkipWithError(r.message.c_str());
    accumulate(sum, r.timings);
    ++n;
  }
  report(st, sum, n);
}
BENCHMARK(BM_SyntheticPlanStraight)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_SyntheticPlanWallDetour(benchmark::State& st) {
  const auto planner = synthetic_planner(true);
  static Synthetic syn;
  PlanOptions o;
  o.refine = true;
  o.max_waypoints = 64;
  PlanTimings sum;
  int n = 0;
  for (auto _ : st) {
    const PlanResult r = planner->plan_latent(syn.z(0.2, 0.3), syn.z(0.8, 0.3), o);
    if (!r || r.mode != PathMode::kOmpl) st.SkipWithError("no OMPL detour");
    accumulate(sum, r.timings);
    ++n;
  }
  report(st, sum, n);
}
BENCHMARK(BM_SyntheticPlanWallDetour)->Unit(benchmark::kMillisecond);

/// A shipped bundle and its example start/goal pair (examples/data), or null after marking `st`
/// skipped (and running its loop empty) when either is missing.
struct BundleCase {
  std::unique_ptr<Planner> planner;
  cv::Mat start, goal;
};
std::optional<BundleCase> bundle_case(benchmark::State& st, const std::string& env) {
  const std::filesystem::path dir = std::filesystem::path(STAMO_SOURCE_DIR) / "models" / env;
  const std::filesystem::path ex = std::filesystem::path(STAMO_SOURCE_DIR) / "examples" / "data";
  if (!std::filesystem::exists(dir / "manifest.json") || !std::filesystem::exists(ex / (env + "_start.png"))) {
    st.SkipWithError(("no bundle at " + dir.string()).c_str());
    for (auto _ : st) {
    }
    return std::nullopt;
  }
  auto read = [](const std::filesystem::path& p) {
    cv::Mat bgr = cv::imread(p.string(), cv::IMREAD_COLOR), rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    return rgb;
  };
  return BundleCase{Planner::load(dir), read(ex / (env + "_start.png")), read(ex / (env + "_goal.png"))};
}

/// The real pipeline on a shipped bundle, start/goal from examples/data.
void BM_BundlePlan(benchmark::State& st, const std::string& env, const std::string& path) {
  auto c = bundle_case(st, env);
  if (!c) return;
  const auto& planner = c->planner;
  const cv::Mat &a = c->start, &b = c->goal;
  PlanOptions o;
  o.refine = st.range(0) != 0;
  o.path_planner = parse_path_planner(path);
  (void)planner->plan(a, b, o);  // untimed: the first call warms libtorch (Planner::load built the roadmap)
  PlanTimings sum;
  int n = 0, detours = 0;
  for (auto _ : st) {
    const PlanResult r = planner->plan(a, b, o);
    if (!r) st.SkipWithError(r.message.c_str());
    detours += r.mode != PathMode::kStraight;
    accumulate(sum, r.timings);
    ++n;
  }
  report(st, sum, n);
  st.counters["detour"] = n ? static_cast<double>(detours) / n : 0;
}
// Arg: refine off (0) / on (1). "straight": the path planner off (a straight-line plan);
// "rrtconnect" / "roadmap": detour (OMPL's RRTConnect / Dijkstra over the manifold's roadmap) when the
// line leaves the data manifold.
BENCHMARK_CAPTURE(BM_BundlePlan, reach_straight, std::string("reach"), std::string("none"))
    ->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundlePlan, reach_rrtconnect, std::string("reach"), std::string("rrtconnect"))
    ->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundlePlan, wall_rrtconnect, std::string("wall"), std::string("rrtconnect"))
    ->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundlePlan, point_maze_rrtconnect, std::string("point_maze"), std::string("rrtconnect"))
    ->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundlePlan, wall_roadmap, std::string("wall"), std::string("roadmap"))
    ->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundlePlan, point_maze_roadmap, std::string("point_maze"), std::string("roadmap"))
    ->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
// push_cube's bundle default adds the CEM search through its learned latent dynamics.
BENCHMARK_CAPTURE(BM_BundlePlan, push_cube_cem, std::string("push_cube"), std::string("rrtconnect"))
    ->Arg(1)->Unit(benchmark::kMillisecond);


/// The refiner alone on a shipped bundle's plan of the example pair (roadmap path, deterministic), for
/// each NLopt algorithm, with the bundle's refiner weights. Counters: `rel_obj` = objective / the
/// head's (clipped) objective, `gap` = (objective - reference) / reference, the reference being SLSQP
/// run to a tight tolerance (ftol 1e-12, 20000 evaluations), and `evals`. Run:
/// build/tests/bench/planner_bench --benchmark_filter=BM_BundleRefine
void BM_BundleRefine(benchmark::State& st, const std::string& env, const std::string& algorithm) {
  auto c = bundle_case(st, env);
  if (!c) return;
  const auto& planner = c->planner;
  PlanOptions po;
  po.refine = false;
  po.search = PlanSearch::kNone;
  po.path_planner = PathPlanner::kRoadmap;
  const PlanResult pr = planner->plan(c->start, c->goal, po);
  if (!pr) {
    st.SkipWithError(pr.message.c_str());
    for (auto _ : st) {
    }
    return;
  }
  RefineProblem prob;
  prob.head_actions = pr.actions;
  prob.chunk = pr.chunk;
  prob.waypoints = pr.waypoints;
  prob.action_low = planner->action_low();
  prob.action_high = planner->action_high();
  RefinerOptions ro = planner->refiner_options();
  const std::shared_ptr<const ForwardModel> fwd(planner->forward(), [](const ForwardModel*) {});
  RefinerOptions ref = ro;
  ref.algorithm = RefinerAlgorithm::kSlsqp;
  ref.max_eval = 20000;
  ref.ftol_rel = 1e-12;
  ref.xtol_rel = 1e-10;
  const double best = Refiner(fwd, ref).refine(prob).objective;
  ro.algorithm = parse_refiner_algorithm(algorithm.substr(0, algorithm.find(':')));
  if (algorithm.find(':') != std::string::npos) ro.ftol_rel = std::stod(algorithm.substr(algorithm.find(':') + 1));
  const Refiner refiner(fwd, ro);
  RefineResult r;
  for (auto _ : st) r = refiner.refine(prob);
  st.counters["rel_obj"] = r.initial_objective > 0 ? r.objective / r.initial_objective : 0;
  st.counters["gap"] = best > 0 ? (r.objective - best) / best : 0;
  st.counters["evals"] = r.evaluations;
  st.counters["steps"] = static_cast<double>(prob.head_actions.rows());
}
BENCHMARK_CAPTURE(BM_BundleRefine, wall_slsqp, std::string("wall"), std::string("slsqp"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundleRefine, wall_mma, std::string("wall"), std::string("mma"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundleRefine, wall_lbfgs, std::string("wall"), std::string("lbfgs"))->Unit(benchmark::kMillisecond);
// "ALGORITHM:FTOL": another ftol_rel (MMA at the old default 1e-6).
BENCHMARK_CAPTURE(BM_BundleRefine, wall_mma_ftol1e-6, std::string("wall"), std::string("mma:1e-6"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundleRefine, push_cube_mma_ftol1e-6, std::string("push_cube"), std::string("mma:1e-6"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundleRefine, point_maze_slsqp, std::string("point_maze"), std::string("slsqp"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundleRefine, point_maze_mma, std::string("point_maze"), std::string("mma"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundleRefine, point_maze_lbfgs, std::string("point_maze"), std::string("lbfgs"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundleRefine, reach_slsqp, std::string("reach"), std::string("slsqp"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundleRefine, reach_mma, std::string("reach"), std::string("mma"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundleRefine, reach_lbfgs, std::string("reach"), std::string("lbfgs"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundleRefine, push_cube_slsqp, std::string("push_cube"), std::string("slsqp"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundleRefine, push_cube_mma, std::string("push_cube"), std::string("mma"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BundleRefine, push_cube_lbfgs, std::string("push_cube"), std::string("lbfgs"))
    ->Unit(benchmark::kMillisecond);


}  // namespace
}  // namespace stamo

// The goals are for one core: one torch thread (run under `taskset -c 0`).
int main(int argc, char** argv) {
  stamo::set_torch_threads(1);
  return stamo::bench::run_benchmarks(argc, argv);
}
