// Benchmark of the DDS planning service (issue 5):
//  - in-process plan (PNG decode + backend) vs round trip over DDS to a server
//    process on loopback, two 64x64 PNGs per request: p50 / p99;
//  - throughput with 1, 4 and 8 client participants (one thread each).
// The server is a separate process (service_test_server, test backend, or
// `stamo serve --models DIR` when STAMO_BENCH_MODELS=DIR and
// STAMO_BENCH_MODEL=NAME are set), on loopback, domain 90.
// Run: build-svc/tests/bench/service_bench
#include <benchmark/benchmark.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>
#include <vector>

#include "stamo/service/plan_client.h"
#include "stamo/service/plan_server.h"

namespace {
using namespace stamo::service;
using Clock = std::chrono::steady_clock;
constexpr int kDomain = 90;

std::string loopback_config() {
  return "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/>"
         "</Interfaces></General><Discovery><MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>"
         "<LeaseDuration>1s</LeaseDuration></Discovery><Internal><SPDPResponseMaxDelay>20ms</SPDPResponseMaxDelay>"
         "</Internal></Domain></CycloneDDS>";
}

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

PlanRequestData request() {
  PlanRequestData q;
  q.model = model_name();
  q.start = ImageData::png(gradient(0));
  q.goal = ImageData::png(gradient(17));
  return q;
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
/// RGB + the backend's plan).
void BM_InProcessPlan(benchmark::State& state) {
  auto backend = make_test_backend();
  const PlanRequestData q = request();
  std::vector<double> us;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    PlanInput in;
    cv::cvtColor(cv::imdecode(q.start.bytes, cv::IMREAD_COLOR), in.start_image, cv::COLOR_BGR2RGB);
    cv::cvtColor(cv::imdecode(q.goal.bytes, cv::IMREAD_COLOR), in.goal_image, cv::COLOR_BGR2RGB);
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
  const PlanRequestData q = request();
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
  for (auto& c : clients) {
    if (!c->wait_for_service(std::chrono::seconds(20))) {
      state.SkipWithError("no service");
      return;
    }
    for (int i = 0; i < 10; ++i) c->plan(request());
  }
  const int per_client = static_cast<int>(state.range(1));
  std::atomic<int> failed{0};
  for (auto _ : state) {
    const auto t0 = Clock::now();
    std::vector<std::thread> ts;
    for (int i = 0; i < n; ++i) {
      ts.emplace_back([&, i] {
        const PlanRequestData q = request();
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
