// Benchmark of the DDS planning service (issue 5):
//  - in-process plan (PNG decode + backend) vs round trip over DDS to a server
//    process on loopback, two 64x64 PNGs per request: p50 / p99;
//  - throughput with 1, 4 and 8 client participants (one thread each).
// The server is a separate process on loopback, domain 90. Two modes, the
// same request and the same backend on both sides of the comparison:
//  - default: service_test_server with the synthetic test backend, request
//    images are synthetic gradients;
//  - STAMO_BENCH_MODELS=DIR STAMO_BENCH_MODEL=NAME: `stamo serve --models DIR`;
//    the request images are examples/data/NAME_start.png / NAME_goal.png
//    (read with OpenCV, PNG-encoded as a client sends them) with the default
//    PlanOptions, and BM_InProcessPlan plans with the bundle backend of
//    `stamo serve` (load_bundle_backends(DIR), model NAME).
// DDS overhead = BM_RoundTrip p50 - BM_InProcessPlan p50.
// Run: build/tests/bench/service_bench [--benchmark_filter=InProcess|RoundTrip]
#include <benchmark/benchmark.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>
#include <vector>

#include "stamo/service/bundle_backend.h"
#include "stamo/service/plan_client.h"
#include "stamo/service/plan_server.h"

#include "../unit/service/test_dds_env.h"

namespace {
using namespace stamo::service;
using Clock = std::chrono::steady_clock;
constexpr int kDomain = 90;

using stamo::service::testing::loopback_config;  // tests/unit/service/test_dds_env.h

cv::Mat gradient(int shift) {
  cv::Mat m(64, 64, CV_8UC3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) m.at<cv::Vec3b>(y, x) = cv::Vec3b((x + shift) * 3, y * 4, (x * y + shift) % 251);
  return m;
}

std::string model_name() {
  const char* m = std::getenv("STAMO_BENCH_MODEL");
  return m ? m : "test";
}

/// STAMO_BENCH_MODELS (the bundle directory served), or nullptr: test backend.
const char* models_dir() { return std::getenv("STAMO_BENCH_MODELS"); }

/// A shipped example image, read with OpenCV and PNG-encoded as a client does.
ImageData shipped_png(const std::string& name, const char* which) {
  const std::filesystem::path file =
      std::filesystem::path(STAMO_SOURCE_DIR) / "examples" / "data" / (name + "_" + which + ".png");
  const cv::Mat bgr = cv::imread(file.string(), cv::IMREAD_COLOR);
  if (bgr.empty()) throw std::invalid_argument("cannot read image '" + file.string() + "'");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return ImageData::png(rgb);
}

/// The one request every benchmark sends (built once; default PlanOptions).
/// Throws std::invalid_argument if the shipped images cannot be read.
const PlanRequestData& request() {
  static const PlanRequestData q = [] {
    PlanRequestData r;
    r.model = model_name();
    if (models_dir()) {
      if (!std::getenv("STAMO_BENCH_MODEL")) throw std::invalid_argument("STAMO_BENCH_MODELS needs STAMO_BENCH_MODEL=NAME");
      r.start = shipped_png(r.model, "start");
      r.goal = shipped_png(r.model, "goal");
    } else {
      r.start = ImageData::png(gradient(0));
      r.goal = ImageData::png(gradient(17));
    }
    return r;
  }();
  return q;
}

/// request(), or nullptr after SkipWithError with the reason.
const PlanRequestData* request_or_skip(benchmark::State& state) {
  try {
    return &request();
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return nullptr;
  }
}

/// The backend the server plans with: the test backend, or the bundle backend
/// of `stamo serve --models DIR` for model NAME. Throws std::invalid_argument.
std::shared_ptr<const PlanBackend> server_backend() {
  const char* dir = models_dir();
  if (!dir) return make_test_backend();
  const BackendRegistry reg = load_bundle_backends(dir);
  auto b = reg.find(model_name());
  if (!b) throw std::invalid_argument("model '" + model_name() + "' is not among the bundles in '" + dir + "'");
  return b;
}

/// The actions of the first in-process plan (model mode), to check that the
/// server plans the same (bit for bit) as BM_InProcessPlan.
Eigen::MatrixXd& in_process_actions() {
  static Eigen::MatrixXd a;
  return a;
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

/// The server process, started once for all benchmarks.
struct Server {
  pid_t pid = -1;
  Server() {
    setenv("CYCLONEDDS_URI", loopback_config().c_str(), 1);
    const char* models = std::getenv("STAMO_BENCH_MODELS");
    std::vector<std::string> argv;
    if (models) {
      argv = {STAMO_CLI, "serve", "--models", models, "--domain", std::to_string(kDomain), "--quiet"};
    } else {
      argv = {STAMO_TEST_SERVER, "--domain", std::to_string(kDomain), "--test-backend", "test", "--quiet"};
    }
    pid = fork();
    if (pid == 0) {
      std::vector<char*> a;
      for (auto& s : argv) a.push_back(s.data());
      a.push_back(nullptr);
      execv(a[0], a.data());
      _exit(127);
    }
  }
  ~Server() {
    kill(pid, SIGTERM);
    waitpid(pid, nullptr, 0);
  }
};
Server& server() {
  static Server s;
  return s;
}

/// In-process: what the server does per request, minus DDS (PNG decode to
/// RGB + the backend's plan with the request's options).
void BM_InProcessPlan(benchmark::State& state) {
  const PlanRequestData* q = request_or_skip(state);
  if (!q) return;
  std::shared_ptr<const PlanBackend> backend;
  try {
    backend = server_backend();
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  const auto decode = [&q](PlanInput& in) {
    cv::cvtColor(cv::imdecode(q->start.bytes, cv::IMREAD_COLOR), in.start_image, cv::COLOR_BGR2RGB);
    cv::cvtColor(cv::imdecode(q->goal.bytes, cv::IMREAD_COLOR), in.goal_image, cv::COLOR_BGR2RGB);
    in.options = q->options;
  };
  if (models_dir()) {  // one plan outside the timing: show that it is real and OK
    PlanInput in;
    decode(in);
    const stamo::PlanResult r = backend->plan(in);
    in_process_actions() = r.actions;
    static bool printed = false;
    if (!printed) {
      printed = true;
      std::fprintf(stderr, "in-process plan: model '%s' status %s, %ld actions (%ld x %ld, chunk %d), path %s (%s)\n",
                   q->model.c_str(), to_string(r.status), static_cast<long>(r.actions.size()),
                   static_cast<long>(r.actions.rows()), static_cast<long>(r.actions.cols()), r.chunk,
                   to_string(r.mode), std::string(to_string(in.options.path_planner)).c_str());
    }
    if (!r) {
      state.SkipWithError(("in-process plan is " + std::string(to_string(r.status)) + ": " + r.message).c_str());
      return;
    }
  }
  std::vector<double> us;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    PlanInput in;
    decode(in);
    auto r = backend->plan(in);
    benchmark::DoNotOptimize(r);
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  state.counters["p50_us"] = percentile(us, 0.5);
  state.counters["p99_us"] = percentile(us, 0.99);
}
BENCHMARK(BM_InProcessPlan)->Iterations(2000)->Unit(benchmark::kMicrosecond);

/// Round trip over DDS, one client, one request at a time.
void BM_RoundTrip(benchmark::State& state) {
  server();
  ClientOptions co;
  co.domain = kDomain;
  PlanClient c(co);
  if (!c.wait_for_service(std::chrono::seconds(20))) {
    state.SkipWithError("no service");
    return;
  }
  const PlanRequestData* qp = request_or_skip(state);
  if (!qp) return;
  const PlanRequestData& q = *qp;
  if (models_dir()) {  // the first reply: show that it is real and OK
    const PlanReplyData r = c.plan(q);
    static bool printed = false;
    if (!printed) {
      printed = true;
      const Eigen::MatrixXd& local = in_process_actions();
      const char* same = local.size() == 0 ? "not planned in process"
                         : local.rows() == r.result.actions.rows() && local.cols() == r.result.actions.cols() &&
                                 local == r.result.actions
                             ? "bit-identical to the in-process plan"
                             : "DIFFERENT from the in-process plan";
      std::fprintf(stderr, "round-trip plan: model '%s' status %s, %ld actions (%ld x %ld, chunk %d), path %s, %s\n",
                   q.model.c_str(), to_string(r.status), static_cast<long>(r.result.actions.size()),
                   static_cast<long>(r.result.actions.rows()), static_cast<long>(r.result.actions.cols()),
                   r.result.chunk, to_string(r.result.mode), same);
    }
    if (!r) {
      state.SkipWithError(("round-trip plan is " + std::string(to_string(r.status)) + ": " + r.message).c_str());
      return;
    }
  }
  for (int i = 0; i < 50; ++i) c.plan(q);  // warm-up
  std::vector<double> us;
  int failed = 0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    const PlanReplyData r = c.plan(q);
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    failed += !r;
  }
  state.counters["p50_us"] = percentile(us, 0.5);
  state.counters["p99_us"] = percentile(us, 0.99);
  state.counters["failed"] = failed;
  state.counters["resends"] = static_cast<double>(c.resends());
}
BENCHMARK(BM_RoundTrip)->Iterations(2000)->Unit(benchmark::kMicrosecond);

/// Throughput: N client participants, each sending back-to-back requests.
void BM_Throughput(benchmark::State& state) {
  server();
  const int n = static_cast<int>(state.range(0));
  std::vector<std::unique_ptr<PlanClient>> clients;
  for (int i = 0; i < n; ++i) {
    ClientOptions co;
    co.domain = kDomain;
    clients.push_back(std::make_unique<PlanClient>(co));
  }
  const PlanRequestData* qp = request_or_skip(state);
  if (!qp) return;
  for (auto& c : clients) {
    if (!c->wait_for_service(std::chrono::seconds(20))) {
      state.SkipWithError("no service");
      return;
    }
    for (int i = 0; i < 10; ++i) c->plan(*qp);
  }
  const int per_client = static_cast<int>(state.range(1));
  std::atomic<int> failed{0};
  for (auto _ : state) {
    const auto t0 = Clock::now();
    std::vector<std::thread> ts;
    for (int i = 0; i < n; ++i) {
      ts.emplace_back([&, i] {
        const PlanRequestData q = *qp;
        for (int k = 0; k < per_client; ++k) failed += !clients[i]->plan(q);
      });
    }
    for (auto& t : ts) t.join();
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    state.SetIterationTime(s);
    state.counters["plans_per_s"] = n * per_client / s;
  }
  state.counters["failed"] = failed.load();
}
BENCHMARK(BM_Throughput)->Args({1, 2000})->Args({4, 500})->Args({8, 250})->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
