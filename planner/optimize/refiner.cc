#include "stamo/optimize/refiner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <nlopt.hpp>
#include <stdexcept>

#include "stamo/common/json_options.h"
#include "stamo/models/plan.h"

namespace stamo {

std::string_view to_string(RefinerAlgorithm algorithm) {
  switch (algorithm) {
    case RefinerAlgorithm::kMma: return "mma";
    case RefinerAlgorithm::kSlsqp: return "slsqp";
    case RefinerAlgorithm::kLbfgs: return "lbfgs";
  }
  return "unknown";
}

RefinerAlgorithm parse_refiner_algorithm(std::string_view name) {
  for (const RefinerAlgorithm a : {RefinerAlgorithm::kSlsqp, RefinerAlgorithm::kMma, RefinerAlgorithm::kLbfgs})
    if (to_string(a) == name) return a;
  throw std::invalid_argument("refiner: unknown algorithm '" + printable(std::string(name)) + "' (slsqp, mma, lbfgs)");
}

void to_json(nlohmann::json& j, RefinerAlgorithm v) { j = std::string(to_string(v)); }
void from_json(const nlohmann::json& j, RefinerAlgorithm& v) {
  v = parse_refiner_algorithm(json_name(j, "refiner: algorithm"));
}

void RefinerOptions::validate() const {
  const auto fail = [](const std::string& m) { return std::invalid_argument("RefinerOptions: " + m); };
  if (algorithm != RefinerAlgorithm::kMma && algorithm != RefinerAlgorithm::kSlsqp && algorithm != RefinerAlgorithm::kLbfgs)
    throw fail("algorithm must be mma, slsqp or lbfgs, got " + std::to_string(static_cast<int>(algorithm)));
  for (const auto& [name, w] : {std::pair{"w_head", w_head}, std::pair{"w_smooth", w_smooth},
                                std::pair{"w_goal", w_goal}, std::pair{"max_step_norm", max_step_norm}})
    if (!(w >= 0) || !std::isfinite(w)) throw fail(std::string(name) + " must be finite and >= 0, got " + std::to_string(w));
  if (max_eval < 1) throw fail("max_eval must be >= 1, got " + std::to_string(max_eval));
  if (!(max_time_ms >= 0)) throw fail("max_time_ms must be >= 0, got " + std::to_string(max_time_ms));
  for (const auto& [name, t] : {std::pair{"ftol_rel", ftol_rel}, std::pair{"xtol_rel", xtol_rel}})
    if (!(t >= 0) || !std::isfinite(t)) throw fail(std::string(name) + " must be finite and >= 0, got " + std::to_string(t));
  if (algorithm == RefinerAlgorithm::kLbfgs && max_step_norm > 0)
    throw fail("lbfgs takes bounds only; max_step_norm needs slsqp or mma");
}

void to_json(nlohmann::json& j, const RefinerOptions& o) {
  j = nlohmann::json{{"algorithm", o.algorithm},   {"w_head", o.w_head},
                     {"w_smooth", o.w_smooth},     {"w_goal", o.w_goal},
                     {"max_step_norm", o.max_step_norm}, {"max_eval", o.max_eval},
                     {"max_time_ms", o.max_time_ms}, {"ftol_rel", o.ftol_rel},
                     {"xtol_rel", o.xtol_rel}};
}

void from_json(const nlohmann::json& j, RefinerOptions& o) {
  read_json_options(j, "refiner options", [&](JsonFields& f) {
    f("algorithm", o.algorithm)
        ("w_head", o.w_head)
        ("w_smooth", o.w_smooth)
        ("w_goal", o.w_goal)
        ("max_step_norm", o.max_step_norm)
        ("max_eval", o.max_eval)
        ("max_time_ms", o.max_time_ms)
        ("ftol_rel", o.ftol_rel)
        ("xtol_rel", o.xtol_rel);
  });
}

namespace {

nlopt::algorithm algorithm_of(RefinerAlgorithm a) {
  switch (a) {
    case RefinerAlgorithm::kSlsqp: return nlopt::LD_SLSQP;
    case RefinerAlgorithm::kMma: return nlopt::LD_MMA;
    case RefinerAlgorithm::kLbfgs: return nlopt::LD_LBFGS;
  }
  throw std::invalid_argument("refiner: unknown algorithm " + std::to_string(static_cast<int>(a)) + " (slsqp, mma, lbfgs)");
}

const char* result_name(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "success";
    case nlopt::STOPVAL_REACHED: return "stopval_reached";
    case nlopt::FTOL_REACHED: return "ftol_reached";
    case nlopt::XTOL_REACHED: return "xtol_reached";
    case nlopt::MAXEVAL_REACHED: return "maxeval_reached";
    case nlopt::MAXTIME_REACHED: return "maxtime_reached";
    default: return "failure";
  }
}

/// Everything the callbacks need, precomputed once per refine() call.
struct Problem {
  int steps = 0, adim = 0, chunk = 0, chunks = 0;
  Eigen::VectorXd h;        // head actions, flat (steps*adim)
  Eigen::VectorXd inv_s2;   // 1 / s^2 per flat element
  Eigen::VectorXd low, high;  // flat bounds
  double c_head = 0, c_smooth = 0, c_goal = 0;
  Eigen::MatrixXd b;        // forward action jacobian (L x k*a)
  Eigen::VectorXd r0;       // constant part of the goal residual
  double max_norm2 = 0;     // 0 = off

  // Objective; grad (size n) optional. Parts returned through `parts` if not null.
  double eval(const double* x, double* grad, double parts[3]) const {
    const int n = steps * adim;
    Eigen::Map<const Eigen::VectorXd> xv(x, n);
    double fh = 0, fs = 0, fg = 0;
    Eigen::VectorXd g;
    if (grad) g = Eigen::VectorXd::Zero(n);
    const Eigen::VectorXd d = xv - h;
    fh = c_head * (d.array().square() * inv_s2.array()).sum();
    if (grad) g.array() += 2 * c_head * d.array() * inv_s2.array();
    if (c_smooth > 0 && steps > 1) {
      for (int t = 0; t + 1 < steps; ++t)
        for (int j = 0; j < adim; ++j) {
          const int i0 = t * adim + j, i1 = i0 + adim;
          const double diff = x[i1] - x[i0];
          fs += c_smooth * diff * diff * inv_s2[i0];
          if (grad) {
            const double gd = 2 * c_smooth * diff * inv_s2[i0];
            g[i1] += gd;
            g[i0] -= gd;
          }
        }
    }
    if (c_goal > 0) {
      const int ca = chunk * adim;
      Eigen::VectorXd sum_a = Eigen::VectorXd::Zero(ca);
      for (int i = 0; i < chunks; ++i) sum_a += xv.segment(i * ca, ca);
      const Eigen::VectorXd r = r0 + b * sum_a;
      fg = c_goal * r.squaredNorm();
      if (grad) {
        const Eigen::VectorXd gr = 2 * c_goal * (b.transpose() * r);
        for (int i = 0; i < chunks; ++i) g.segment(i * ca, ca) += gr;
      }
    }
    if (grad) std::copy(g.data(), g.data() + n, grad);
    if (parts) {
      parts[0] = fh;
      parts[1] = fs;
      parts[2] = fg;
    }
    return fh + fs + fg;
  }

  bool feasible(const double* x) const {
    const int n = steps * adim;
    for (int i = 0; i < n; ++i)
      if (!(x[i] >= low[i] - 1e-12 && x[i] <= high[i] + 1e-12)) return false;
    if (max_norm2 > 0)
      for (int t = 0; t < steps; ++t) {
        double s = 0;
        for (int j = 0; j < adim; ++j) s += x[t * adim + j] * x[t * adim + j];
        if (s > max_norm2 * (1 + 1e-9) + 1e-15) return false;
      }
    return true;
  }
};

/// NLopt searches u = (x - mid) / half (each action scaled to [-1, 1] by its bounds) on
/// the objective divided by the head term's curvature, so that the head term's Hessian is
/// the identity: SLSQP's initial Hessian guess is then close and it converges in a few
/// iterations instead of learning n curvatures one by one.
struct Search {
  const Problem* p = nullptr;
  Eigen::VectorXd mid, half;  // x = mid + half .* u
  double f_scale = 1;         // objective multiplier in u space
  std::vector<double> best_x;
  double best_f = std::numeric_limits<double>::infinity();
  int evals = 0;
  Deadline deadline;
  bool expired = false;
  std::vector<double> x, gx;  // scratch

  void to_x(const double* u) {
    for (Eigen::Index i = 0; i < mid.size(); ++i) x[static_cast<size_t>(i)] = mid[i] + half[i] * u[i];
  }
};

double objective_cb(unsigned n, const double* u, double* grad, void* data) {
  auto* s = static_cast<Search*>(data);
  if (s->deadline.expired()) {
    s->expired = true;
    throw nlopt::forced_stop();  // NLopt's C++ wrapper turns this into its forced stop
  }
  ++s->evals;
  s->to_x(u);
  const double f = s->p->eval(s->x.data(), grad ? s->gx.data() : nullptr, nullptr);
  if (grad)
    for (unsigned i = 0; i < n; ++i) grad[i] = s->gx[i] * s->half[i] * s->f_scale;
  if (std::isfinite(f) && f < s->best_f && s->p->feasible(s->x.data())) {
    s->best_f = f;
    s->best_x = s->x;
  }
  return f * s->f_scale;
}

void norm_cb(unsigned m, double* result, unsigned n, const double* u, double* grad, void* data) {
  auto* s = static_cast<Search*>(data);
  const Problem* p = s->p;
  s->to_x(u);
  const double* x = s->x.data();
  const int a = p->adim;
  for (unsigned t = 0; t < m; ++t) {
    double q = 0;
    for (int j = 0; j < a; ++j) q += x[t * a + j] * x[t * a + j];
    result[t] = (q - p->max_norm2) / p->max_norm2;
    if (grad) {
      std::fill(grad + static_cast<size_t>(t) * n, grad + static_cast<size_t>(t + 1) * n, 0.0);
      for (int j = 0; j < a; ++j) {
        const int i = static_cast<int>(t) * a + j;
        grad[static_cast<size_t>(t) * n + static_cast<size_t>(i)] = 2 * x[i] * s->half[i] / p->max_norm2;
      }
    }
  }
}

Problem build(const RefineProblem& pr, const ForwardModel* model, const RefinerOptions& o) {
  const auto fail = [](const std::string& m) { return std::invalid_argument("refiner: " + m); };
  o.validate();

  const int a = static_cast<int>(pr.head_actions.cols());
  const int steps = static_cast<int>(pr.head_actions.rows());
  if (pr.chunk < 1) throw fail("chunk must be >= 1, got " + std::to_string(pr.chunk));
  if (pr.waypoints.size() < 2) throw fail("need at least 2 waypoints, got " + std::to_string(pr.waypoints.size()));
  const int chunks = static_cast<int>(pr.waypoints.size()) - 1;
  if (a < 1 || steps != chunks * pr.chunk)
    throw fail("head actions are " + std::to_string(steps) + "x" + std::to_string(a) + ", expected " +
               std::to_string(chunks * pr.chunk) + " rows (" + std::to_string(chunks) + " chunks x " +
               std::to_string(pr.chunk) + ")");
  if (!pr.head_actions.allFinite()) throw fail("non-finite head actions");
  if (pr.action_low.size() != a || pr.action_high.size() != a)
    throw fail("bounds have " + std::to_string(pr.action_low.size()) + "/" +
               std::to_string(pr.action_high.size()) + " values, actions have " + std::to_string(a));
  for (int j = 0; j < a; ++j)
    if (!std::isfinite(pr.action_low[j]) || !std::isfinite(pr.action_high[j]) ||
        !(pr.action_low[j] <= pr.action_high[j]))
      throw fail("bad bounds for action " + std::to_string(j) + ": [" + std::to_string(pr.action_low[j]) +
                 ", " + std::to_string(pr.action_high[j]) + "]");
  const LatentState& z0 = pr.waypoints.front();
  for (size_t i = 0; i < pr.waypoints.size(); ++i) {
    const auto& w = pr.waypoints[i];
    if (w.tokens() != z0.tokens() || w.dim() != z0.dim() || w.empty())
      throw fail("waypoint " + std::to_string(i) + " is " + std::to_string(w.tokens()) + "x" +
                 std::to_string(w.dim()) + ", waypoint 0 is " + std::to_string(z0.tokens()) + "x" +
                 std::to_string(z0.dim()));
    if (!w.all_finite()) throw fail("waypoint " + std::to_string(i) + " has non-finite values");
  }

  Problem p;
  p.steps = steps;
  p.adim = a;
  p.chunk = pr.chunk;
  p.chunks = chunks;
  const int n = steps * a;
  p.h.resize(n);
  p.inv_s2.resize(n);
  p.low.resize(n);
  p.high.resize(n);
  for (int t = 0; t < steps; ++t)
    for (int j = 0; j < a; ++j) {
      const double half = 0.5 * (pr.action_high[j] - pr.action_low[j]);
      p.h[t * a + j] = pr.head_actions(t, j);
      p.inv_s2[t * a + j] = half > 0 ? 1.0 / (half * half) : 1.0;
      p.low[t * a + j] = pr.action_low[j];
      p.high[t * a + j] = pr.action_high[j];
    }
  p.c_head = o.w_head / steps;
  p.c_smooth = steps > 1 ? o.w_smooth / (steps - 1) : 0.0;
  p.max_norm2 = o.max_step_norm * o.max_step_norm;
  if (model && o.w_goal > 0) {
    const auto& s = model->spec();
    if (z0.tokens() != s.tokens || z0.dim() != s.dim)
      throw fail("waypoints are " + std::to_string(z0.tokens()) + "x" + std::to_string(z0.dim()) +
                 ", the forward model expects " + std::to_string(s.tokens) + "x" + std::to_string(s.dim));
    if (pr.chunk != s.chunk || a != s.action_dim)
      throw fail("chunks are " + std::to_string(pr.chunk) + "x" + std::to_string(a) +
                 ", the forward model expects " + std::to_string(s.chunk) + "x" + std::to_string(s.action_dim));
    p.c_goal = o.w_goal / s.motion_scale2;
    p.b = model->action_jacobian();
    const Eigen::VectorXd zero_a = Eigen::VectorXd::Zero(model->chunk_size());
    p.r0 = -(pr.waypoints.back().flat() - z0.flat()).cast<double>();
    for (int i = 0; i < chunks; ++i) p.r0 += model->predict_flat(pr.waypoints[i].flat().cast<double>(), zero_a);
  }
  return p;
}

}  // namespace

Refiner::Refiner(std::shared_ptr<const ForwardModel> model, RefinerOptions options)
    : model_(std::move(model)), options_(std::move(options)) {}

double Refiner::objective(const RefineProblem& problem, const Eigen::MatrixXd& actions,
                          Eigen::MatrixXd* gradient) const {
  const Problem p = build(problem, model_.get(), options_);
  if (actions.rows() != p.steps || actions.cols() != p.adim)
    throw std::invalid_argument("refiner: actions are " + std::to_string(actions.rows()) + "x" +
                                std::to_string(actions.cols()) + ", expected " +
                                std::to_string(p.steps) + "x" + std::to_string(p.adim));
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> x = actions;
  std::vector<double> g(static_cast<size_t>(x.size()));
  const double f = p.eval(x.data(), gradient ? g.data() : nullptr, nullptr);
  if (gradient)
    *gradient = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        g.data(), p.steps, p.adim);
  return f;
}

RefineResult Refiner::refine(const RefineProblem& problem, const Deadline& deadline) const {
  const auto t0 = std::chrono::steady_clock::now();
  const Problem p = build(problem, model_.get(), options_);
  const int n = p.steps * p.adim;

  // Start: the head's actions, clipped into the bounds and the norm limit.
  std::vector<double> x0(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) x0[i] = std::clamp(p.h[i], p.low[i], p.high[i]);
  if (p.max_norm2 > 0)
    for (int t = 0; t < p.steps; ++t) {
      double s = 0;
      for (int j = 0; j < p.adim; ++j) s += x0[t * p.adim + j] * x0[t * p.adim + j];
      if (s > p.max_norm2) {
        const double f = std::sqrt(p.max_norm2 / s) * (1 - 1e-12);
        for (int j = 0; j < p.adim; ++j) {
          const int i = t * p.adim + j;
          x0[i] = std::clamp(x0[i] * f, p.low[i], p.high[i]);
        }
      }
    }

  Search search;
  search.p = &p;
  search.deadline = deadline;
  RefineResult out;
  out.initial_objective = p.eval(x0.data(), nullptr, nullptr);
  {
    double parts[3];
    p.eval(x0.data(), nullptr, parts);
    out.initial_goal_term = parts[2];
  }
  if (p.feasible(x0.data())) {
    search.best_f = out.initial_objective;
    search.best_x = x0;
  }

  search.mid = 0.5 * (p.high + p.low);
  search.half = (0.5 * (p.high - p.low)).cwiseMax(1e-12);
  search.x.assign(static_cast<size_t>(n), 0.0);
  search.gx.assign(static_cast<size_t>(n), 0.0);
  // Head term: c_head * sum (x - h)^2 * inv_s2 = c_head * sum (u - u_h)^2 with inv_s2 = 1/half^2;
  // dividing by 2 c_head makes its Hessian in u the identity.
  search.f_scale = p.c_head > 0 ? 1.0 / (2 * p.c_head) : 1.0;
  std::vector<double> u(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) u[i] = std::clamp((x0[i] - search.mid[i]) / search.half[i], -1.0, 1.0);
  try {
    nlopt::opt opt(algorithm_of(options_.algorithm), static_cast<unsigned>(n));
    opt.set_lower_bounds(std::vector<double>(static_cast<size_t>(n), -1.0));
    opt.set_upper_bounds(std::vector<double>(static_cast<size_t>(n), 1.0));
    opt.set_min_objective(objective_cb, &search);
    if (p.max_norm2 > 0) {
      const std::vector<double> tol(static_cast<size_t>(p.steps), 1e-10);
      opt.add_inequality_mconstraint(norm_cb, &search, tol);
    }
    opt.set_maxeval(options_.max_eval);
    if (options_.max_time_ms > 0) opt.set_maxtime(options_.max_time_ms / 1000.0);
    opt.set_ftol_rel(options_.ftol_rel);
    opt.set_xtol_rel(options_.xtol_rel);
    double f = 0;
    const nlopt::result r = opt.optimize(u, f);
    out.termination = result_name(r);
  } catch (const nlopt::roundoff_limited&) {
    out.termination = "roundoff_limited";
  } catch (const nlopt::forced_stop&) {
    out.termination = search.expired ? "deadline" : "forced_stop";
  } catch (const std::bad_alloc&) {
    out.termination = "out_of_memory";
  } catch (const std::exception& e) {
    out.termination = std::string("failure: ") + e.what();
  }
  std::vector<double> x(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) x[i] = search.mid[i] + search.half[i] * u[i];
  // The last iterate, clamped, competes with the best feasible point seen.
  for (int i = 0; i < n; ++i) x[i] = std::clamp(x[i], p.low[i], p.high[i]);
  const double fx = p.eval(x.data(), nullptr, nullptr);
  if (p.feasible(x.data()) && std::isfinite(fx) && fx < search.best_f) {
    search.best_f = fx;
    search.best_x = x;
  }
  std::vector<double> chosen = search.best_x.empty() ? x0 : search.best_x;
  for (int i = 0; i < n; ++i) chosen[i] = std::clamp(chosen[i], p.low[i], p.high[i]);
  out.feasible = p.feasible(chosen.data());
  double parts[3];
  out.objective = p.eval(chosen.data(), nullptr, parts);
  out.head_term = parts[0];
  out.smooth_term = parts[1];
  out.goal_term = parts[2];
  out.evaluations = search.evals;
  out.deadline_exceeded = search.expired;
  out.actions = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      chosen.data(), p.steps, p.adim);
  out.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace stamo
