// Search for action chunks through learned latent dynamics: CEM or gradient descent (as DINO-WM).
#include "stamo/optimize/dynamics_search.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <numeric>
#include <stdexcept>
#include <string>

#include "stamo/common/json_options.h"
#include "stamo/common/timing.h"

namespace stamo {
namespace {

using Clock = std::chrono::steady_clock;
void need(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("DynamicsSearchOptions: " + what);
}

}  // namespace

std::string_view to_string(DynamicsMethod method) { return method == DynamicsMethod::kGd ? "gd" : "cem"; }

DynamicsMethod parse_dynamics_method(std::string_view name) {
  if (name == "cem") return DynamicsMethod::kCem;
  if (name == "gd") return DynamicsMethod::kGd;
  throw std::invalid_argument("unknown dynamics search method '" + printable(std::string(name)) + "' (cem, gd)");
}

std::string_view to_string(DynamicsObjective objective) {
  return objective == DynamicsObjective::kAll ? "all" : "last";
}

DynamicsObjective parse_dynamics_objective(std::string_view name) {
  if (name == "last") return DynamicsObjective::kLast;
  if (name == "all") return DynamicsObjective::kAll;
  throw std::invalid_argument("unknown dynamics search objective '" + printable(std::string(name)) + "' (last, all)");
}

void to_json(nlohmann::json& j, DynamicsMethod v) { j = std::string(to_string(v)); }
void from_json(const nlohmann::json& j, DynamicsMethod& v) { v = parse_dynamics_method(json_name(j, "method")); }
void to_json(nlohmann::json& j, DynamicsObjective v) { j = std::string(to_string(v)); }
void from_json(const nlohmann::json& j, DynamicsObjective& v) {
  v = parse_dynamics_objective(json_name(j, "objective"));
}

void DynamicsSearchOptions::validate() const {
  need(method == DynamicsMethod::kCem || method == DynamicsMethod::kGd,
       "method must be \"cem\" or \"gd\", got " + std::to_string(static_cast<int>(method)));
  need(horizon >= 1 && horizon <= 50, "horizon must be in [1, 50], got " + std::to_string(horizon));
  need(samples >= 2 && samples <= 100000, "samples must be in [2, 100000], got " + std::to_string(samples));
  need(topk >= 1 && topk <= samples,
       "topk must be in [1, samples = " + std::to_string(samples) + "], got " + std::to_string(topk));
  need(iterations >= 1 && iterations <= 10000, "iterations must be in [1, 10000], got " + std::to_string(iterations));
  need(std::isfinite(init_std) && init_std > 0 && init_std <= 10,
       "init_std must be in (0, 10], got " + std::to_string(init_std));
  need(std::isfinite(min_std) && min_std >= 0 && min_std <= init_std,
       "min_std must be in [0, init_std], got " + std::to_string(min_std));
  need(gd_steps >= 1 && gd_steps <= 100000, "gd_steps must be in [1, 100000], got " + std::to_string(gd_steps));
  need(std::isfinite(gd_lr) && gd_lr > 0 && gd_lr <= 10, "gd_lr must be in (0, 10], got " + std::to_string(gd_lr));
  need(gd_restarts >= 1 && gd_restarts <= 1000, "gd_restarts must be in [1, 1000], got " + std::to_string(gd_restarts));
  need(objective == DynamicsObjective::kLast || objective == DynamicsObjective::kAll,
       "objective must be \"last\" or \"all\", got " + std::to_string(static_cast<int>(objective)));
  need(std::isfinite(objective_base) && objective_base > 0 && objective_base <= 100,
       "objective_base must be in (0, 100], got " + std::to_string(objective_base));
}

std::vector<float> DynamicsSearchOptions::step_weights() const {
  if (objective != DynamicsObjective::kAll) return {};
  std::vector<double> w(static_cast<size_t>(std::max(0, horizon)));
  double sum = 0;
  for (size_t i = 0; i < w.size(); ++i) sum += (w[i] = std::pow(objective_base, static_cast<double>(i)));
  std::vector<float> out(w.size());
  for (size_t i = 0; i < w.size(); ++i) out[i] = static_cast<float>(w[i] / sum);
  return out;
}

void from_json(const nlohmann::json& j, DynamicsSearchOptions& o) {
  read_json_options(j, "DynamicsSearchOptions", [&](JsonFields& f) {
    f("method", o.method)
        ("horizon", o.horizon)
        ("samples", o.samples)
        ("topk", o.topk)
        ("iterations", o.iterations)
        ("init_std", o.init_std)
        ("min_std", o.min_std)
        ("gd_steps", o.gd_steps)
        ("gd_lr", o.gd_lr)
        ("gd_restarts", o.gd_restarts)
        ("objective", o.objective)
        ("objective_base", o.objective_base);
  });
}

PlanResult dynamics_search(const LatentDynamics& predictor, const std::vector<MatrixRowF>& history,
                           const MatrixRowF& goal, const DynamicsSearchOptions& options, std::mt19937_64& rng,
                           DynamicsSearchInfo* info, const Eigen::MatrixXd* warm_start,
                           const Deadline& deadline, double step_ms_estimate) {
  options.validate();
  const auto t0 = Clock::now();
  PlanResult r;
  const auto& po = predictor.options();
  const int k = po.frameskip, a = po.action_dim, H = options.horizon, D = H * k * a;
  auto invalid = [&](const std::string& msg) {
    r.status = PlanStatus::kInvalidInput;
    r.message = "dynamics search: " + msg;
    return r;
  };
  if (history.empty()) return invalid("empty feature history");
  try {
    for (const auto& h : history) predictor.check_features(h, "start features");
    predictor.check_features(goal, "goal features");
  } catch (const std::invalid_argument& e) {
    return invalid(e.what());
  }
  if (!goal.allFinite() || !history.back().allFinite()) return invalid("non-finite features");
  const std::vector<float> weights = options.step_weights();
  const Eigen::VectorXf& low = predictor.action_low();
  const Eigen::VectorXf& high = predictor.action_high();
  // Normalised u in [-1, 1] <-> raw actions; element i of a plan is action dim i % a.
  Eigen::RowVectorXf lo(D), span(D);
  for (int i = 0; i < D; ++i) {
    lo[i] = low[i % a];
    span[i] = high[i % a] - low[i % a];
  }
  auto to_raw = [&](const Eigen::RowVectorXf& u) -> Eigen::RowVectorXf {
    return lo.array() + (u.array() + 1.f) * 0.5f * span.array();
  };
  Eigen::RowVectorXf mu = Eigen::RowVectorXf::Zero(D);
  if (warm_start) {
    if (warm_start->cols() != a || warm_start->rows() < 1)
      return invalid("warm start has " + std::to_string(warm_start->cols()) + " columns, expected " +
                     std::to_string(a));
    for (int i = 0; i < D; ++i) {
      const int row = std::min<int>(i / a, static_cast<int>(warm_start->rows()) - 1);
      const float raw = static_cast<float>((*warm_start)(row, i % a));
      mu[i] = std::clamp(2.f * (raw - lo[i]) / span[i] - 1.f, -1.f, 1.f);
    }
  }
  DynamicsSearchInfo local;
  DynamicsSearchInfo* inf = info ? info : &local;
  inf->cost_trace.clear();
  inf->rollouts = 0;
  inf->longest_step_ms = 0;
  std::normal_distribution<float> normal(0.f, 1.f);
  Eigen::RowVectorXf best_u = mu;
  double best_cost = 0;
  // Before each indivisible step (`done` of `total` so far, the longest taking `longest_ms`): whether
  // the deadline leaves room for it; if not, r says so.
  double longest_ms = 0;
  auto out_of_time = [&](int done, int total, const char* step) {
    if (deadline.none()) return false;
    const double left = deadline.remaining_ms();
    if (left > 0 && left >= (done == 0 ? std::max(0.0, step_ms_estimate) : longest_ms)) return false;
    if (done == 0) longest_ms = step_ms_estimate;
    r.status = PlanStatus::kDeadlineExceeded;
    char buf[160];
    std::snprintf(buf, sizeof(buf), "%.1f ms left, a %s takes %.1f ms (stopped after %d of %d)",
                  std::max(0.0, left), step, longest_ms, done, total);
    r.message = std::string("the deadline: ") + buf;
    inf->search_ms = ms_since(t0);
    r.timings.total_ms = inf->search_ms;
    return true;
  };

  if (options.method == DynamicsMethod::kCem) {
    Eigen::RowVectorXf sigma = Eigen::RowVectorXf::Constant(D, static_cast<float>(options.init_std));
    const int S = options.samples, K = options.topk;
    Eigen::MatrixXf u(S, D), raw(S, D);
    std::vector<int> order(S);
    for (int it = 0; it < options.iterations; ++it) {
      if (out_of_time(it, options.iterations, "CEM iteration")) return r;
      const auto ti = Clock::now();
      for (int s = 0; s < S; ++s)
        for (int i = 0; i < D; ++i) {
          // Candidate 0 is the current mean (as DINO-WM's CEM); the rest are drawn.
          const float v = s == 0 ? mu[i] : mu[i] + sigma[i] * normal(rng);
          u(s, i) = std::clamp(v, -1.f, 1.f);
        }
      for (int s = 0; s < S; ++s) raw.row(s) = to_raw(u.row(s));
      const Eigen::VectorXf cost = predictor.rollout_cost(history, raw, H, goal, weights);
      inf->rollouts += S;
      std::iota(order.begin(), order.end(), 0);
      std::partial_sort(order.begin(), order.begin() + K, order.end(),
                        [&](int x, int y) { return cost[x] < cost[y]; });
      if (it == 0 || cost[order[0]] < best_cost) {
        best_cost = cost[order[0]];
        best_u = u.row(order[0]);
      }
      Eigen::RowVectorXf m = Eigen::RowVectorXf::Zero(D);
      for (int j = 0; j < K; ++j) m += u.row(order[j]);
      m /= static_cast<float>(K);
      Eigen::RowVectorXf var = Eigen::RowVectorXf::Zero(D);
      for (int j = 0; j < K; ++j) var.array() += (u.row(order[j]) - m).array().square();
      var /= static_cast<float>(std::max(1, K - 1));
      mu = m;
      sigma = var.array().sqrt().max(static_cast<float>(options.min_std));
      inf->cost_trace.push_back(best_cost);
      longest_ms = std::max(longest_ms, ms_since(ti));
      inf->longest_step_ms = longest_ms;
    }
    // DINO-WM returns the final mean; keep it unless an evaluated candidate was better.
    const Eigen::VectorXf mc = predictor.rollout_cost(history, to_raw(mu), H, goal, weights);
    inf->rollouts += 1;
    if (mc[0] <= best_cost) {
      best_cost = mc[0];
      best_u = mu;
    }
  } else {  // gradient descent with Adam in normalised action units
    const float half = 0.5f;
    for (int rs = 0; rs < options.gd_restarts; ++rs) {
      Eigen::RowVectorXf u = mu;
      if (rs > 0 || !warm_start)
        for (int i = 0; i < D; ++i)
          u[i] = std::clamp(mu[i] + static_cast<float>(options.init_std) * half * normal(rng), -1.f, 1.f);
      Eigen::RowVectorXf m1 = Eigen::RowVectorXf::Zero(D), m2 = Eigen::RowVectorXf::Zero(D), g;
      double rbest = 0;
      Eigen::RowVectorXf rbest_u = u;
      for (int st = 0; st < options.gd_steps; ++st) {
        if (out_of_time(rs * options.gd_steps + st, options.gd_restarts * options.gd_steps, "gradient step")) return r;
        const auto ti = Clock::now();
        const double c = predictor.rollout_cost_grad(history, to_raw(u), H, goal, &g, weights);
        inf->rollouts += 1;
        if (st == 0 || c < rbest) {
          rbest = c;
          rbest_u = u;
        }
        g = g.array() * span.array() * 0.5f;  // d cost / d u
        m1 = 0.9f * m1 + 0.1f * g;
        m2 = 0.999f * m2 + 0.001f * g.cwiseProduct(g);
        const float b1 = 1.f - std::pow(0.9f, st + 1), b2 = 1.f - std::pow(0.999f, st + 1);
        u = (u.array() - static_cast<float>(options.gd_lr) * (m1.array() / b1) / ((m2.array() / b2).sqrt() + 1e-8f))
                .max(-1.f)
                .min(1.f);
        longest_ms = std::max(longest_ms, ms_since(ti));
        inf->longest_step_ms = longest_ms;
      }
      const double c = predictor.rollout_cost(history, to_raw(u), H, goal, weights)[0];
      inf->rollouts += 1;
      if (c < rbest) {
        rbest = c;
        rbest_u = u;
      }
      if (rs == 0 || rbest < best_cost) {
        best_cost = rbest;
        best_u = rbest_u;
      }
      inf->cost_trace.push_back(best_cost);
    }
  }
  const Eigen::RowVectorXf best = to_raw(best_u);
  r.actions.resize(H * k, a);
  for (int i = 0; i < D; ++i)
    r.actions(i / a, i % a) = std::clamp(static_cast<double>(best[i]), static_cast<double>(low[i % a]),
                                         static_cast<double>(high[i % a]));
  r.chunk = k;
  r.status = PlanStatus::kOk;
  r.mode = PathMode::kStraight;
  r.confidence = std::exp(-best_cost);
  inf->cost = best_cost;
  inf->search_ms = ms_since(t0);
  inf->total_ms = inf->search_ms;
  r.timings.path_ms = inf->search_ms;
  r.timings.total_ms = inf->search_ms;
  return r;
}

}  // namespace stamo
