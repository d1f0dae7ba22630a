// Benchmark of DDS Security's cost on the planning service (issue 20, part 3):
// round trip of one plan request over loopback to a service_test_server
// process (synthetic test backend), with security off and on (PKI-DH,
// signed governance and permissions, AES-GCM on discovery, metadata and data;
// credentials made by scripts/make-security.sh into a temp dir).
// Two requests: two 64x64 PNG images (what `stamo request` sends) and two
// 2x8 latents (the smallest request: the fixed per-message cost).
// Counters: p50_us / p99_us of the round trip, failed, resends.
// Run: build/tests/bench/security_bench
#include <benchmark/benchmark.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "stamo/service/plan_client.h"

#include "../unit/service/test_dds_env.h"

namespace {
using namespace stamo::service;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
constexpr int kPlainDomain = 150;
constexpr int kSecureDomain = 151;

cv::Mat gradient(int shift) {
  cv::Mat m(64, 64, CV_8UC3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) m.at<cv::Vec3b>(y, x) = cv::Vec3b((x + shift) * 3, y * 4, (x * y + shift) % 251);
  return m;
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

pid_t spawn(std::vector<std::string> argv) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> a;
    for (auto& s : argv) a.push_back(s.data());
    a.push_back(nullptr);
    execv(a[0], a.data());
    _exit(127);
  }
  return pid;
}

/// Credentials and the two servers (plain and secured), made once.
struct Fixture {
  fs::path pki;
  pid_t plain = -1, secure = -1;
  std::string error;
  Fixture() {
    stamo::service::testing::use_loopback_dds();
    std::string tmpl = (fs::temp_directory_path() / "stamo-security-bench-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) {
      error = "mkdtemp failed";
      return;
    }
    pki = fs::path(tmpl) / "pki";
    const std::string cmd =
        "bash " + std::string(STAMO_SOURCE_DIR) + "/scripts/make-security.sh " + pki.string() + " > /dev/null";
    if (std::system(cmd.c_str()) != 0) {
      error = "scripts/make-security.sh failed";
      return;
    }
    plain = spawn({STAMO_TEST_SERVER, "--domain", std::to_string(kPlainDomain), "--test-backend", "test", "--quiet"});
    secure = spawn({STAMO_TEST_SERVER, "--domain", std::to_string(kSecureDomain), "--test-backend", "test", "--quiet",
                    "--security", (pki / "planner").string()});
  }
  ~Fixture() {
    for (pid_t p : {plain, secure}) {
      if (p > 0) {
        kill(p, SIGTERM);
        waitpid(p, nullptr, 0);
      }
    }
    if (!pki.empty()) fs::remove_all(pki.parent_path());
  }
};
Fixture& fixture() {
  static Fixture f;
  return f;
}

/// Args: {secure 0/1, request 0 = two PNGs, 1 = two latents}.
void BM_RoundTrip(benchmark::State& state) {
  Fixture& f = fixture();
  if (!f.error.empty()) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  const bool secure = state.range(0) != 0;
  ClientOptions co;
  co.domain = secure ? kSecureDomain : kPlainDomain;
  if (secure) co.security.dir = (f.pki / "client").string();
  PlanClient c(co);
  if (!c.wait_for_service(std::chrono::seconds(20))) {
    state.SkipWithError("no service");
    return;
  }
  PlanRequestData q;
  q.model = "test";
  if (state.range(1) == 0) {
    q.start = ImageData::png(gradient(0));
    q.goal = ImageData::png(gradient(17));
  } else {
    q.start_latent = stamo::LatentState(2, 8);
    q.goal_latent = stamo::LatentState(2, 8);
    q.goal_latent.matrix().setConstant(0.5f);
  }
  for (int i = 0; i < 50; ++i) c.plan(q);  // warm-up (the first ones also wait for key exchange)
  std::vector<double> us;
  int failed = 0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    const PlanReplyData r = c.plan(q);
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    failed += !r;
  }
  state.SetLabel(std::string(secure ? "security on" : "security off") + (state.range(1) == 0 ? ", 2 PNGs" : ", 2 latents"));
  state.counters["p50_us"] = percentile(us, 0.5);
  state.counters["p99_us"] = percentile(us, 0.99);
  state.counters["failed"] = failed;
  state.counters["resends"] = static_cast<double>(c.resends());
}
BENCHMARK(BM_RoundTrip)
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Iterations(2000)
    ->Unit(benchmark::kMicrosecond);

/// Time to a matched service: participant creation, discovery and, with
/// security, authentication handshake and key exchange. Arg: secure 0/1.
void BM_TimeToMatch(benchmark::State& state) {
  Fixture& f = fixture();
  if (!f.error.empty()) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  const bool secure = state.range(0) != 0;
  std::vector<double> ms;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    ClientOptions co;
    co.domain = secure ? kSecureDomain : kPlainDomain;
    if (secure) co.security.dir = (f.pki / "client").string();
    PlanClient c(co);
    if (!c.wait_for_service(std::chrono::seconds(20))) {
      state.SkipWithError("no service");
      return;
    }
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  state.SetLabel(secure ? "security on" : "security off");
  state.counters["p50_ms"] = percentile(ms, 0.5);
}
BENCHMARK(BM_TimeToMatch)->Arg(0)->Arg(1)->Iterations(20)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
