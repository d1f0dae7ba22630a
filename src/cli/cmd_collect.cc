// `stamo collect`: roll out a policy in a built-in environment and write an HDF5 dataset.
//
// Episode i (0-based) resets the environment with seed s_i = seed * 1000003 + i (uint64
// arithmetic) and draws the policy's noise from seed s_i ^ 0x9E3779B97F4A7C15. Each worker
// thread owns one Environment (and GL context); episodes are written in index order, so the
// file does not depend on the number of threads.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <exception>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "cli_util.h"
#include "commands.h"
#include "stamo/data/dataset.h"
#include "stamo/sim/environment.h"
#include "stamo/common/timing.h"

namespace stamo::cli {

namespace {

std::atomic<bool> g_interrupted{false};

extern "C" void on_interrupt(int sig) {
  g_interrupted.store(true);
  std::signal(sig, SIG_DFL);  // a second Ctrl-C kills at once (the destination stays untouched)
}

/// Installs on_interrupt for SIGINT/SIGTERM for its lifetime.
class InterruptGuard {
 public:
  InterruptGuard() {
    g_interrupted.store(false);
    old_int_ = std::signal(SIGINT, on_interrupt);
    old_term_ = std::signal(SIGTERM, on_interrupt);
  }
  ~InterruptGuard() {
    std::signal(SIGINT, old_int_);
    std::signal(SIGTERM, old_term_);
  }
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

 private:
  void (*old_int_)(int);
  void (*old_term_)(int);
};

struct CollectArgs {
  std::string env;
  int episodes = 200;
  std::string policy = "expert";
  double noise = 0.3;
  uint64_t seed = 1;
  std::string out;
  int size = 64;
  std::string camera = "top";
  bool variation = false;
  uint64_t variation_seed = 0;
  bool variation_seed_set = false;
  int max_steps = 0;
  int threads = 0;
  bool full_episodes = false;
  int valid_every = 10;
  bool force = false;
};

constexpr uint64_t kSeedMultiplier = 1000003ull;
constexpr uint64_t kPolicySeedXor = 0x9E3779B97F4A7C15ull;

uint64_t episode_seed(uint64_t seed, int i) { return seed * kSeedMultiplier + static_cast<uint64_t>(i); }

/// Rolls out one episode: images[t], states[t] observed before actions[t] (clipped) is applied.
data::Episode rollout(sim::Environment& env, const CollectArgs& a, int index) {
  const uint64_t s = episode_seed(a.seed, index);
  env.reset(s);
  auto policy = sim::make_policy(env, a.policy, a.noise, s ^ kPolicySeedXor);
  policy->reset();
  const sim::ActionSpec spec = env.action_spec();
  const sim::RenderOptions ro{a.size, a.size, a.camera};
  const int limit = env.max_episode_steps();
  std::vector<Eigen::VectorXd> actions, states;
  data::Episode ep;
  ep.seed = s;
  ep.goal = env.goal().cast<float>();
  for (int t = 0; t < limit && !g_interrupted.load(); ++t) {
    ep.images.push_back(env.render(ro).clone());
    states.push_back(env.state());
    const Eigen::VectorXd act = policy->act(env).cwiseMax(spec.low).cwiseMin(spec.high);
    actions.push_back(act);
    const sim::StepResult r = env.step(act);
    if (r.success) ep.success = true;
    if ((r.success && !a.full_episodes) || r.truncated) break;
  }
  if (!ep.success) ep.success = env.success();
  const auto T = static_cast<Eigen::Index>(actions.size());
  ep.actions = data::MatrixRowF(T, spec.dim);
  ep.states = data::MatrixRowF(T, T ? states[0].size() : 0);
  for (Eigen::Index t = 0; t < T; ++t) {
    ep.actions.row(t) = actions[static_cast<size_t>(t)].cast<float>().transpose();
    ep.states.row(t) = states[static_cast<size_t>(t)].cast<float>().transpose();
  }
  return ep;
}

std::string policy_label(const CollectArgs& a) {
  if (a.policy != "expert") return a.policy;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s noise=%g", a.policy.c_str(), a.noise);
  return buf;
}

/// Shared state between the worker threads and the writer (the calling thread).
struct Pipeline {
  std::mutex mutex;
  std::condition_variable cv;
  std::map<int, data::Episode> ready;
  int next_claim = 0;
  int next_write = 0;
  std::exception_ptr error;
  bool stop = false;
};

struct CollectResult {
  bool interrupted = false;
  int episodes = 0;
  long steps = 0;
  int successes = 0;
  double seconds = 0;
};

CollectResult run_collect(const CollectArgs& a, int threads) {
  sim::EnvOptions eo;
  eo.variation.enabled = a.variation;
  eo.variation.seed = a.variation_seed_set ? a.variation_seed : a.seed;
  eo.max_episode_steps = a.max_steps;

  // A probe environment in this thread gives the metadata and checks the camera and size early.
  data::DatasetMeta meta;
  {
    auto probe = sim::make_environment(a.env, eo);
    probe->reset(episode_seed(a.seed, 0));
    (void)probe->render({a.size, a.size, a.camera});
    (void)sim::make_policy(*probe, a.policy, a.noise, 0);
    const sim::ActionSpec spec = probe->action_spec();
    meta.env = a.env;
    meta.action_meaning = spec.meaning;
    meta.state_names = probe->state_names();
    meta.action_low = spec.low.cast<float>();
    meta.action_high = spec.high.cast<float>();
    meta.control_hz = spec.control_hz;
    meta.camera = a.camera;
    meta.width = meta.height = a.size;
    meta.policy = policy_label(a);
    meta.seed = a.seed;
    const nlohmann::json extra = {
        {"episode_seed_rule", "seed * 1000003 + i (uint64)"},
        {"policy_seed_rule", "episode_seed ^ 0x9E3779B97F4A7C15"},
        {"policy_kind", a.policy},
        {"noise", a.noise},
        {"variation", a.variation},
        {"variation_seed", eo.variation.seed},
        {"max_episode_steps", probe->max_episode_steps()},
        {"stop_on_success", !a.full_episodes},
        {"goal_indices", probe->goal_indices()},
        {"success_threshold", probe->success_threshold()},
    };
    meta.extra_json = extra.dump();
  }

  std::optional<data::DatasetWriter> writer_slot;
  try {
    AtomicWriteOptions wo;
    wo.force = a.force;
    writer_slot.emplace(a.out, meta, wo);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());  // e.g. an unwritable destination folder
  }
  data::DatasetWriter& writer = *writer_slot;
  Pipeline p;
  const int max_ahead = 4 * threads;
  auto worker = [&] {
    try {
      auto env = sim::make_environment(a.env, eo);
      for (;;) {
        int i;
        {
          std::unique_lock lock(p.mutex);
          p.cv.wait(lock, [&] {
            return p.stop || p.next_claim >= a.episodes || p.next_claim - p.next_write < max_ahead;
          });
          if (p.stop || p.next_claim >= a.episodes) return;
          i = p.next_claim++;
        }
        data::Episode ep = rollout(*env, a, i);
        {
          std::lock_guard lock(p.mutex);
          p.ready.emplace(i, std::move(ep));
        }
        p.cv.notify_all();
      }
    } catch (...) {
      std::lock_guard lock(p.mutex);
      if (!p.error) p.error = std::current_exception();
      p.stop = true;
      p.cv.notify_all();
    }
  };

  CollectResult r;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k) pool.emplace_back(worker);
  auto stop_workers = [&] {
    {
      std::lock_guard lock(p.mutex);
      p.stop = true;
    }
    p.cv.notify_all();
    for (auto& t : pool)
      if (t.joinable()) t.join();
  };
  ProgressBar bar("collect " + a.env, a.episodes);
  try {
    while (p.next_write < a.episodes) {
      data::Episode ep;
      {
        std::unique_lock lock(p.mutex);
        p.cv.wait_for(lock, std::chrono::milliseconds(100), [&] {
          return p.error || p.ready.count(p.next_write) > 0;
        });
        if (p.error) break;
        if (g_interrupted.load()) break;
        auto it = p.ready.find(p.next_write);
        if (it == p.ready.end()) continue;
        ep = std::move(it->second);
        p.ready.erase(it);
      }
      p.cv.notify_all();
      writer.append(ep);
      r.steps += ep.length();
      r.successes += ep.success ? 1 : 0;
      int written;
      {
        std::lock_guard lock(p.mutex);
        written = ++p.next_write;
      }
      p.cv.notify_all();
      const double secs =
          seconds_since(t0);
      char suffix[96];
      std::snprintf(suffix, sizeof suffix, "%.1f ep/s, success %d%%", written / std::max(secs, 1e-9),
                    100 * r.successes / written);
      bar.update(written, suffix);
    }
  } catch (...) {
    stop_workers();
    throw;
  }
  stop_workers();
  if (p.error) std::rethrow_exception(p.error);
  if (g_interrupted.load()) {
    r.interrupted = true;
    return r;  // the writer's destructor removes the partial file
  }
  writer.finish(a.valid_every);
  r.episodes = p.next_write;
  r.seconds = seconds_since(t0);
  bar.finish();
  return r;
}

}  // namespace

void add_collect_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<CollectArgs>();
  CLI::App* cmd = app.add_subcommand(
      "collect",
      "Roll out a policy in a built-in environment and write an HDF5 dataset "
      "(robomimic/LIBERO layout). Episode i uses env seed = seed*1000003+i.");
  cmd->add_option("--env", a->env, "Environment (reach, push_cube, wall, point_maze)")->required();
  cmd->add_option("--episodes,-n", a->episodes, "Number of episodes")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000000));
  cmd->add_option("--policy", a->policy, "expert (scripted, noisy) or random (uniform in bounds)")
      ->capture_default_str();
  cmd->add_option("--noise", a->noise, "Expert action noise std, relative to half the action range")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 10.0));
  cmd->add_option("--seed", a->seed, "Base seed")->capture_default_str();
  cmd->add_option("--out,-o", a->out,
                  "Output HDF5 file (written under a temporary name in its folder, renamed when complete)")
      ->required();
  add_force_flag(cmd, a->force);
  cmd->add_option("--size", a->size, "Image width = height [px]")
      ->capture_default_str()
      ->check(CLI::Range(8, 1024));
  cmd->add_option("--camera", a->camera, "Camera name (obs key <camera>_image)")->capture_default_str();
  cmd->add_flag("--variation", a->variation,
                "Seeded visual variation (table colour, light, camera jitter, distractor)");
  cmd->add_option("--variation-seed", a->variation_seed, "Seed of the visual variation (default: --seed)")
      ->each([a](const std::string&) { a->variation_seed_set = true; });
  cmd->add_option("--max-steps", a->max_steps, "Step budget per episode (0: the environment's default)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000000));
  cmd->add_option("--threads,-j", a->threads,
                  "Worker threads, one environment each (0: min(2, cores)); the output does not "
                  "depend on it")
      ->capture_default_str()
      ->check(CLI::Range(0, 64));
  cmd->add_flag("--full-episodes", a->full_episodes,
                "Keep stepping after success until the step budget is used up");
  cmd->add_option("--valid-every", a->valid_every,
                  "Hold out every N-th episode in mask/valid (the rest in mask/train)")
      ->capture_default_str()
      ->check(CLI::Range(2, 1000000));

  cmd->callback([a, &g] {
    const auto names = sim::environment_names();
    if (std::find(names.begin(), names.end(), a->env) == names.end()) {
      std::string known;
      for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
      throw UsageError("unknown environment '" + a->env + "' (known: " + known + ")");
    }
    if (a->policy != "expert" && a->policy != "random")
      throw UsageError("unknown policy '" + a->policy + "' (known: expert, random)");
    const std::filesystem::path out(a->out);
    if (out.empty() || std::filesystem::is_directory(out))
      throw UsageError("--out '" + a->out + "' must be a file path");
    check_outputs({out}, a->force);  // before any episode is rolled out
    int threads = a->threads;
    if (threads == 0)
      threads = static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 2u));
    threads = std::min(threads, a->episodes);

    CollectResult r;
    {
      InterruptGuard guard;
      r = run_collect(*a, threads);
    }
    if (r.interrupted) {
      std::fprintf(stderr, "stamo: interrupted; nothing written to '%s'\n", a->out.c_str());
      std::fflush(stdout);
      std::exit(130);
    }
    std::error_code ec;
    const auto bytes = std::filesystem::file_size(out, ec);
    if (g.json) {
      const nlohmann::json j = {{"out", a->out},
                                {"env", a->env},
                                {"episodes", r.episodes},
                                {"steps", r.steps},
                                {"successes", r.successes},
                                {"success_rate", static_cast<double>(r.successes) / r.episodes},
                                {"seconds", r.seconds},
                                {"episodes_per_s", r.episodes / r.seconds},
                                {"frames_per_s", static_cast<double>(r.steps) / r.seconds},
                                {"threads", threads},
                                {"file_bytes", ec ? 0 : bytes}};
      std::printf("%s\n", j.dump(2).c_str());
    } else {
      std::printf(
          "wrote %s: %d episodes, %ld steps, success %.1f%%, %.1f s (%.2f episodes/s, %.0f "
          "frames/s, %d threads), %.1f MB\n",
          a->out.c_str(), r.episodes, r.steps, 100.0 * r.successes / r.episodes, r.seconds,
          r.episodes / r.seconds, static_cast<double>(r.steps) / r.seconds, threads,
          ec ? 0.0 : static_cast<double>(bytes) / 1e6);
    }
  });
}

}  // namespace stamo::cli
