#include "stamo/sim/environment.h"

#include <cmath>
#include <functional>
#include <map>
#include <stdexcept>

#include "tasks.h"

namespace stamo::sim {
namespace {

using Factory = std::function<std::unique_ptr<Environment>(const EnvOptions&)>;

const std::vector<std::pair<std::string, Factory>>& registry() {
  static const std::vector<std::pair<std::string, Factory>> r = {
      {"reach", &tasks::make_reach},
      {"push_cube", &tasks::make_push_cube},
      {"wall", &tasks::make_wall},
      {"point_maze", &tasks::make_point_maze},
  };
  return r;
}

std::string joined_names() {
  std::string out;
  for (const auto& n : environment_names()) out += (out.empty() ? "" : ", ") + n;
  return out;
}

Eigen::VectorXd clip(const Eigen::VectorXd& a, const ActionSpec& spec) {
  return a.cwiseMax(spec.low).cwiseMin(spec.high);
}

/// A scripted expert plus Gaussian noise of std noise * (high - low) / 2, then clipped.
class NoisyExpert final : public Policy {
 public:
  NoisyExpert(std::unique_ptr<Policy> expert, ActionSpec spec, double noise, uint64_t seed)
      : expert_(std::move(expert)), spec_(std::move(spec)), noise_(noise), rng_(seed) {}

  Eigen::VectorXd act(const Environment& env) override {
    Eigen::VectorXd a = clip(expert_->act(env), spec_);
    if (noise_ > 0) {
      std::normal_distribution<double> normal(0.0, 1.0);
      for (int i = 0; i < a.size(); ++i) a[i] += noise_ * 0.5 * (spec_.high[i] - spec_.low[i]) * normal(rng_);
    }
    return clip(a, spec_);
  }
  void reset() override { expert_->reset(); }

 private:
  std::unique_ptr<Policy> expert_;
  ActionSpec spec_;
  double noise_;
  std::mt19937_64 rng_;
};

/// Uniform in the action bounds.
class RandomPolicy final : public Policy {
 public:
  RandomPolicy(ActionSpec spec, uint64_t seed) : spec_(std::move(spec)), rng_(seed) {}
  Eigen::VectorXd act(const Environment&) override {
    Eigen::VectorXd a(spec_.dim);
    for (int i = 0; i < spec_.dim; ++i) a[i] = std::uniform_real_distribution<double>(spec_.low[i], spec_.high[i])(rng_);
    return a;
  }

 private:
  ActionSpec spec_;
  std::mt19937_64 rng_;
};

}  // namespace

std::vector<std::string> environment_names() {
  std::vector<std::string> names;
  for (const auto& [n, f] : registry()) names.push_back(n);
  return names;
}

void EnvOptions::validate() const {
  if (max_episode_steps < 0)
    throw std::invalid_argument("max_episode_steps must be >= 0, got " + std::to_string(max_episode_steps));
}

void RenderOptions::validate() const {
  if (width < 1 || height < 1 || width > 4096 || height > 4096)
    throw std::invalid_argument("render size " + std::to_string(width) + "x" + std::to_string(height) +
                                " is out of range [1, 4096]");
  if (supersample < 1 || supersample > 4)
    throw std::invalid_argument("render supersample must be in [1, 4], got " + std::to_string(supersample));
}

std::unique_ptr<Environment> make_environment(const std::string& name, const EnvOptions& options) {
  options.validate();
  for (const auto& [n, factory] : registry())
    if (n == name) return factory(options);
  throw std::invalid_argument("unknown environment '" + name + "' (known: " + joined_names() + ")");
}

std::unique_ptr<Policy> make_policy(const Environment& env, const std::string& kind, double noise, uint64_t seed) {
  if (!std::isfinite(noise) || noise < 0)
    throw std::invalid_argument("policy noise must be finite and >= 0, got " + std::to_string(noise));
  if (kind == "expert") return std::make_unique<NoisyExpert>(tasks::make_expert(env), env.action_spec(), noise, seed);
  if (kind == "random") return std::make_unique<RandomPolicy>(env.action_spec(), seed);
  throw std::invalid_argument("unknown policy '" + kind + "' (known: expert, random)");
}

}  // namespace stamo::sim
