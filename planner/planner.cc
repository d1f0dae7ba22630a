#include "stamo/planner/planner.h"

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include "stamo/latent/bundle.h"
#include "stamo/models/action_head.h"
#include "stamo/models/forward_model.h"
#include "stamo/path/manifold.h"
#include "stamo/path/transition_graph.h"
#include "stamo/models/tuples.h"
#include "stamo/common/json_options.h"
#include "stamo/common/timing.h"

namespace stamo {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

std::string shape(int t, int d) { return std::to_string(t) + "x" + std::to_string(d); }

/// `v` with one decimal (messages).
std::string fmt_ms(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", v);
  return buf;
}

std::string deadline_message(double deadline_ms, const std::string& stage) {
  return "deadline of " + fmt_ms(deadline_ms) + " ms exceeded during " + stage;
}

}  // namespace

std::string_view to_string(SeedSpacing spacing) { return spacing == SeedSpacing::kLength ? "length" : "steps"; }

SeedSpacing parse_seed_spacing(std::string_view name) {
  if (name == "steps") return SeedSpacing::kSteps;
  if (name == "length") return SeedSpacing::kLength;
  throw std::invalid_argument("unknown search seed spacing '" + printable(std::string(name)) + "' (steps, length)");
}

void to_json(nlohmann::json& j, SeedSpacing v) { j = std::string(to_string(v)); }
void from_json(const nlohmann::json& j, SeedSpacing& v) { v = parse_seed_spacing(json_name(j, "search seed spacing")); }

DynamicsSearchOptions default_latent_search_options() {
  DynamicsSearchOptions o;
  o.method = DynamicsMethod::kCem;
  o.horizon = 5;
  o.samples = 100;
  o.topk = 10;
  o.iterations = 8;
  o.init_std = 0.5;
  return o;
}

struct Planner::Impl {
  PlannerParts p;
  std::unique_ptr<LatentPathPlanner> path;
  std::unique_ptr<Manifest> manifest;
  fs::path dir;
  int tokens = 0, dim = 0, action_dim = 0;
  /// The encoder's info, read once: the built-in encoder's info() hashes every weight (~1 ms),
  /// too slow for each plan; a planner's encoder does not change.
  EncoderInfo encoder_info;
  /// The last calls' durations of the indivisible steps a deadline cannot interrupt: one encode, one
  /// CEM iteration per searched chunk. A call gives up before such a step when what is left of its
  /// deadline would not hold it (only ever turning a late answer into an early kDeadlineExceeded).
  mutable std::atomic<double> encode_ms{0}, cem_iteration_ms_per_chunk{0};
};

Planner::Planner(PlannerParts parts) : impl_(std::make_unique<Impl>()) {
  auto& p = impl_->p;
  p = std::move(parts);
  const std::string who = p.name.empty() ? std::string("Planner") : "Planner(" + p.name + ")";
  const ActionHead* any = p.linear_head ? p.linear_head.get() : p.mlp_head.get();
  if (!any) throw std::invalid_argument(who + ": no action head");
  const HeadSpec& hs = any->spec();
  impl_->tokens = hs.tokens;
  impl_->dim = hs.dim;
  impl_->action_dim = hs.action_dim;
  if (p.chunk == 0) p.chunk = hs.chunk;
  for (const ActionHead* h : {p.linear_head.get(), p.mlp_head.get()}) {
    if (!h) continue;
    const HeadSpec& s = h->spec();
    if (s.chunk != p.chunk || s.action_dim != hs.action_dim || s.tokens != hs.tokens || s.dim != hs.dim)
      throw std::invalid_argument(who + ": " + h->kind() + " head is for latents " +
                                  shape(s.tokens, s.dim) + ", chunk " + std::to_string(s.chunk) +
                                  ", action dim " + std::to_string(s.action_dim) + "; planner has " +
                                  shape(hs.tokens, hs.dim) + ", chunk " + std::to_string(p.chunk) +
                                  ", action dim " + std::to_string(hs.action_dim));
  }
  if (p.encoder) {
    impl_->encoder_info = p.encoder->info();
    const EncoderInfo& info = impl_->encoder_info;
    if (info.tokens != impl_->tokens || info.dim != impl_->dim)
      throw std::invalid_argument(who + ": encoder produces " + shape(info.tokens, info.dim) +
                                  " latents, the head expects " + shape(impl_->tokens, impl_->dim));
    for (const ActionHead* h : {p.linear_head.get(), p.mlp_head.get()})
      if (h && !h->spec().encoder_hash.empty() && !info.hash.empty() && h->spec().encoder_hash != info.hash)
        throw std::invalid_argument(who + ": " + h->kind() + " head was trained for encoder " +
                                    h->spec().encoder_hash + ", the encoder is " + info.hash);
  }
  if (p.action_low.size() == 0) {
    p.action_low = Eigen::VectorXd::Constant(impl_->action_dim, -std::numeric_limits<double>::infinity());
    p.action_high = Eigen::VectorXd::Constant(impl_->action_dim, std::numeric_limits<double>::infinity());
  }
  if (p.action_low.size() != impl_->action_dim || p.action_high.size() != impl_->action_dim)
    throw std::invalid_argument(who + ": action bounds have " + std::to_string(p.action_low.size()) +
                                " / " + std::to_string(p.action_high.size()) +
                                " entries, the head's action dim is " + std::to_string(impl_->action_dim));
  if (p.manifold && (p.manifold->tokens() != impl_->tokens || p.manifold->dim() != impl_->dim))
    throw std::invalid_argument(who + ": manifold latents are " +
                                shape(p.manifold->tokens(), p.manifold->dim()) + ", the head expects " +
                                shape(impl_->tokens, impl_->dim));
  // A model over (latent, chunk): the forward model and the latent dynamics must fit the heads.
  auto check_fits = [&](const char* what, int tokens, int dim, int chunk, int action_dim) {
    if (tokens != impl_->tokens || dim != impl_->dim || chunk != p.chunk || action_dim != impl_->action_dim)
      throw std::invalid_argument(who + ": " + what + " is for " + shape(tokens, dim) + ", chunk " +
                                  std::to_string(chunk) + ", action dim " + std::to_string(action_dim) +
                                  "; the heads for " + shape(impl_->tokens, impl_->dim) + ", chunk " +
                                  std::to_string(p.chunk) + ", action dim " + std::to_string(impl_->action_dim));
  };
  if (p.forward) {
    const auto& f = p.forward->spec();
    check_fits("forward model", f.tokens, f.dim, f.chunk, f.action_dim);
  }
  if (p.latent_predictor) {
    const auto& o = p.latent_predictor->options();
    check_fits("latent predictor", o.tokens, o.feature_dim, o.frameskip, o.action_dim);
  }
  if (!(std::isfinite(p.path.time_limit_s) && p.path.time_limit_s > 0))
    throw std::invalid_argument(who + ": path time limit must be > 0 s, got " + std::to_string(p.path.time_limit_s));
  if (!(std::isfinite(p.path.fallback_time_limit_s) && p.path.fallback_time_limit_s >= 0))
    throw std::invalid_argument(who + ": path fallback time limit must be >= 0 s, got " +
                                std::to_string(p.path.fallback_time_limit_s));
  if (p.search == PlanSearch::kCem && !p.latent_predictor)
    throw std::invalid_argument(who + ": default search 'cem' needs a latent predictor");
  if (p.search_seed == SearchSeed::kGraph && !p.transitions)
    throw std::invalid_argument(who + ": search seed 'graph' needs the '" + std::string(kTransitionsPart) +
                                "' part (run `stamo build-transitions`)");
  if (p.search_seed_join < 1 || p.search_seed_join > 64)
    throw std::invalid_argument(who + ": search_seed_join must be in [1, 64], got " +
                                std::to_string(p.search_seed_join));
  if (p.transitions && (p.transitions->tokens() != impl_->tokens || p.transitions->dim() != impl_->dim))
    throw std::invalid_argument(who + ": transition graph latents are " +
                                shape(p.transitions->tokens(), p.transitions->dim()) + ", the head expects " +
                                shape(impl_->tokens, impl_->dim));
  try {
    p.search_options.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(who + ": search options: " + e.what());
  }
  try {
    p.refiner.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(who + ": refiner options: " + e.what());
  }
  if (p.default_head.empty()) {
    if (p.linear_head && p.mlp_head) {
      const double l = p.linear_head->spec().test_mse, m = p.mlp_head->spec().test_mse;
      p.default_head = (std::isfinite(m) && (!std::isfinite(l) || m < l)) ? "mlp" : "linear";
    } else {
      p.default_head = p.linear_head ? "linear" : "mlp";
    }
  }
  if (p.default_head != "linear" && p.default_head != "mlp")
    throw std::invalid_argument(who + ": unknown default head '" + p.default_head + "'");
  if (p.motion_length <= 0 && p.manifold) p.motion_length = p.manifold->motion_length();
  impl_->path = std::make_unique<LatentPathPlanner>(p.manifold, p.motion_length);
}

Planner::~Planner() = default;

std::unique_ptr<Planner> Planner::load(const fs::path& dir) {
  Manifest m = read_manifest(dir);
  verify(dir, m);
  PlannerParts p;
  p.name = dir.filename().empty() ? dir.parent_path().filename().string() : dir.filename().string();
  p.encoder = std::shared_ptr<const Encoder>(load_encoder(dir, m));
  p.chunk = m.chunk;
  p.action_low = Eigen::Map<const Eigen::VectorXd>(m.action.low.data(), static_cast<long>(m.action.low.size()));
  p.action_high =
      Eigen::Map<const Eigen::VectorXd>(m.action.high.data(), static_cast<long>(m.action.high.size()));
  const std::string src = (dir / kManifestFileName).string();
  for (const auto& [name, part] : m.parts) {
    if (name.rfind("head", 0) != 0 || part.file.empty()) continue;
    check_part(m, name);
    std::shared_ptr<const ActionHead> h(load_action_head(dir / part.file));
    const HeadSpec& s = h->spec();
    if (s.tokens != m.encoder.tokens || s.dim != m.encoder.dim || s.chunk != m.chunk ||
        s.action_dim != m.action.dim)
      throw std::runtime_error(src + ": part '" + name + "' (" + part.file + ") is for latents " +
                               shape(s.tokens, s.dim) + ", chunk " + std::to_string(s.chunk) +
                               ", action dim " + std::to_string(s.action_dim) + "; the bundle has " +
                               shape(m.encoder.tokens, m.encoder.dim) + ", chunk " +
                               std::to_string(m.chunk) + ", action dim " + std::to_string(m.action.dim));
    // The head file records the encoder's weight hash (EncoderInfo::hash), checked against the
    // loaded encoder in Planner's constructor; check_part above ties the part to the encoder file.
    (h->kind() == "mlp" ? p.mlp_head : p.linear_head) = h;
    const auto extra = nlohmann::json::parse(part.extra, nullptr, false);
    if (extra.is_object() && extra.value("default", false)) p.default_head = h->kind();
  }
  const auto top = nlohmann::json::parse(m.extra, nullptr, false);
  if (p.default_head.empty() && top.is_object() && top.contains("default_head") &&
      top["default_head"].is_string())
    p.default_head = top["default_head"].get<std::string>();
  if (!p.linear_head && !p.mlp_head)
    throw std::runtime_error(src + ": the bundle has no action head (parts 'head_linear' / 'head_mlp'; "
                             "run `stamo train-head --model " + dir.string() + "`)");
  if ((p.default_head == "mlp" && !p.mlp_head) || (p.default_head == "linear" && !p.linear_head))
    p.default_head.clear();
  if (m.has_part(kForwardPart) && !m.part(kForwardPart).file.empty()) {
    check_part(m, kForwardPart);
    p.forward = std::shared_ptr<const ForwardModel>(ForwardModel::load(dir / m.part(kForwardPart).file));
  }
  if (m.has_part(kLatentsPart) && !m.part(kLatentsPart).file.empty()) {
    check_part(m, kLatentsPart);
    p.manifold = std::make_shared<const LatentManifold>(LatentManifold::load(dir / m.part(kLatentsPart).file));
    p.motion_length = p.manifold->motion_length();
  }
  if (m.has_part(kTransitionsPart) && !m.part(kTransitionsPart).file.empty()) {
    check_part(m, kTransitionsPart);
    p.transitions = std::make_shared<const TransitionGraph>(TransitionGraph::load(dir / m.part(kTransitionsPart).file));
  }
  if (m.has_part(kLatentPredictorPart) && !m.part(kLatentPredictorPart).file.empty()) {
    check_part(m, kLatentPredictorPart);
    const fs::path f = dir / m.part(kLatentPredictorPart).file;
    auto lp = std::shared_ptr<const LatentDynamics>(LatentDynamics::load(f));
    if (!lp->encoder_hash().empty() && lp->encoder_hash() != m.encoder.id)
      throw std::runtime_error(src + ": latent predictor " + f.string() + " was trained for encoder " +
                               lp->encoder_hash() + " but the bundle's encoder is " + m.encoder.id);
    p.latent_predictor = std::move(lp);
  }
  const auto planner_cfg = top.is_object() && top.contains("planner") ? top["planner"] : nlohmann::json();
  if (!planner_cfg.is_null()) {
    // Every key of the manifest's "planner" object is read here by name: a wrong type names the key,
    // and a key nothing reads (a typo, or a setting of another version) is refused, not ignored.
    try {
      read_json_options(planner_cfg, "planner", [&](JsonFields& f) {
        f("path_time_limit_s", p.path.time_limit_s)
            ("path_fallback_time_limit_s", p.path.fallback_time_limit_s)
            ("path_roadmap_join_nearest", p.path.roadmap_join_nearest)
            ("path_resolution", p.path.resolution)
            ("path_range", p.path.range)
            ("motion_length", p.motion_length)
            ("search", p.search)
            ("search_cap_to_path", p.search_cap_to_path)
            ("search_seed", p.search_seed)
            ("search_seed_join", p.search_seed_join)
            ("search_seed_spacing", p.search_seed_spacing)
            ("segments_fit_bounds", p.segments_fit_bounds);
        if (const auto* r = f.object("refiner")) from_json(*r, p.refiner);
        if (const auto* so = f.object("search_options")) {
          try {
            from_json(*so, p.search_options);
          } catch (const std::invalid_argument& e) {
            throw std::invalid_argument(std::string("search_options: ") + e.what());
          }
        }
      });
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(src + ": " + e.what());
    }
  }
  std::unique_ptr<Planner> out;
  try {
    out = std::make_unique<Planner>(std::move(p));
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(src + ": " + e.what());
  }
  out->impl_->manifest = std::make_unique<Manifest>(std::move(m));
  out->impl_->dir = dir;
  // The manifold's roadmap (the default path planner's graph) is part of the loaded model: built here,
  // once, not inside the first call that detours. Otherwise that call carried a one-time cost no other
  // call has (~0.5 s on the shipped bundles): the first plan of every `stamo plan`, and the first StaMo
  // call of every `stamo compare` process, i.e. every StaMo open-loop call of a one-episode part.
  if (const LatentRoadmap* rm = out->impl_->path->roadmap())
    spdlog::debug("{}: roadmap of {} nodes, {} edges built in {:.0f} ms", src, rm->nodes(), rm->edges(),
                  out->impl_->path->roadmap_build_ms());
  return out;
}

PlanResult Planner::plan(const cv::Mat& start, const cv::Mat& goal, const PlanOptions& options) const {
  const auto t0 = Clock::now();
  PlanResult r;
  r.chunk = impl_->p.chunk;
  r.status = PlanStatus::kInvalidInput;
  auto refuse = [&](std::string msg) {
    r.message = std::move(msg);
    r.timings.total_ms = ms_since(t0);
    return r;
  };
  // Limits before work: the options are checked before anything is encoded.
  if (std::string why = validate_plan_options(options); !why.empty()) return refuse(std::move(why));
  const Encoder* enc = impl_->p.encoder.get();
  if (!enc) return refuse("this planner has no encoder: plan from latents");
  const EncoderInfo& info = impl_->encoder_info;
  for (const auto& [img, what] : {std::pair<const cv::Mat*, const char*>{&start, "start"},
                                  std::pair<const cv::Mat*, const char*>{&goal, "goal"}}) {
    if (img->empty()) return refuse(std::string(what) + " image is empty");
    if (img->type() != CV_8UC3)
      return refuse(std::string(what) + " image is not 8-bit 3-channel RGB (type " + std::to_string(img->type()) + ")");
    if (img->cols != info.width || img->rows != info.height)
      return refuse(std::string(what) + " image is " + std::to_string(img->cols) + "x" + std::to_string(img->rows) +
                    ", the model expects " + std::to_string(info.width) + "x" + std::to_string(info.height));
  }
  const Deadline deadline = Deadline::after_ms(options.deadline_ms, t0);
  auto too_late = [&](const char* stage) {
    r.status = PlanStatus::kDeadlineExceeded;
    r.message = deadline_message(options.deadline_ms, stage) + " (an encode takes " +
                fmt_ms(impl_->encode_ms.load()) + " ms; " + fmt_ms(ms_since(t0)) + " ms in)";
    r.timings.encode_ms = r.timings.total_ms = ms_since(t0);
    return r;
  };
  LatentState z0, zg;
  try {
    // Two single encodes, not one batch of two: a batch agrees only up to float rounding, and
    // plans (and the closed-loop figures) would then depend on how images were grouped.
    // An encode cannot be interrupted: if one would not fit in what is left, stop now.
    if (!deadline.holds(impl_->encode_ms.load())) return too_late("encoding");
    auto te = Clock::now();
    z0 = enc->encode(start);
    impl_->encode_ms.store(ms_since(te));
    if (!deadline.holds(impl_->encode_ms.load())) return too_late("encoding");
    te = Clock::now();
    zg = enc->encode(goal);
    impl_->encode_ms.store(ms_since(te));
  } catch (const std::invalid_argument& e) {
    return refuse(std::string("encoding failed: ") + e.what());
  }
  const double encode_ms = ms_since(t0);
  if (deadline.expired()) return too_late("encoding");
  r = plan_latent(z0, zg, options, deadline, t0);
  r.timings.encode_ms = encode_ms;
  r.timings.total_ms = ms_since(t0);
  return r;
}

PlanResult Planner::plan_latent(const LatentState& z0, const LatentState& zg, const PlanOptions& o) const {
  const auto t0 = Clock::now();
  if (std::string why = validate_plan_options(o); !why.empty()) {
    PlanResult r;
    r.chunk = impl_->p.chunk;
    r.status = PlanStatus::kInvalidInput;
    r.message = std::move(why);
    r.timings.total_ms = ms_since(t0);
    return r;
  }
  return plan_latent(z0, zg, o, Deadline::after_ms(o.deadline_ms, t0), t0);
}

PlanResult Planner::plan_latent(const LatentState& z0, const LatentState& zg, const PlanOptions& o,
                                const Deadline& deadline, Clock::time_point t_call) const {
  const auto t0 = Clock::now();
  const auto& p = impl_->p;
  PlanResult r;
  r.chunk = p.chunk;
  r.status = PlanStatus::kInvalidInput;
  auto done = [&](PlanStatus s, std::string msg) {
    r.status = s;
    if (!msg.empty()) r.message = std::move(msg);
    r.timings.total_ms = ms_since(t0);
    return r;
  };
  auto over_deadline = [&] { return deadline.expired(); };
  auto too_late = [&](const char* stage) {
    return done(PlanStatus::kDeadlineExceeded,
                deadline_message(o.deadline_ms, stage) + " (" + fmt_ms(ms_since(t_call)) + " ms in)");
  };
  for (const auto& [z, what] : {std::pair<const LatentState*, const char*>{&z0, "start"},
                                std::pair<const LatentState*, const char*>{&zg, "goal"}}) {
    if (z->tokens() != impl_->tokens || z->dim() != impl_->dim)
      return done(PlanStatus::kInvalidInput, std::string(what) + " latent is " +
                                                 shape(z->tokens(), z->dim()) + ", the model's is " +
                                                 shape(impl_->tokens, impl_->dim));
    if (!z->all_finite())
      return done(PlanStatus::kInvalidInput, std::string(what) + " latent has a NaN or infinite value");
    const float big = z->matrix().cwiseAbs().maxCoeff();
    if (big > kMaxLatentAbs)
      return done(PlanStatus::kInvalidInput, std::string(what) + " latent has a value of magnitude " + fmt_ms(big) +
                                                 ", beyond the limit " + fmt_ms(kMaxLatentAbs));
  }
  const std::string head_name = o.head.empty() ? p.default_head : o.head;
  const ActionHead* head = this->head(head_name);
  if (!head)
    return done(PlanStatus::kInvalidInput, "head '" + printable(head_name) + "' is not in this model (have: " +
                                               (p.linear_head ? std::string("linear ") : "") +
                                               (p.mlp_head ? "mlp" : "") + ")");
  const PlanSearch search = o.search.value_or(p.search);
  if (search == PlanSearch::kCem && !p.latent_predictor)
    return done(PlanStatus::kInvalidInput,
                "search 'cem' needs learned latent dynamics: this model has no '" +
                    std::string(kLatentPredictorPart) + "' part (run `stamo train-predictor --features latent`)");

  // Latent path.
  PathOptions po = p.path;
  po.planner = o.path_planner;
  po.min_segments = o.min_waypoints;
  po.max_segments = o.max_waypoints;
  po.seed = o.seed;
  po.max_checks = o.max_path_checks;
  po.deadline = deadline;  // the OMPL solve gets min(its time limit, what is left)
  const auto tp = Clock::now();
  LatentPathResult path;
  try {
    path = impl_->path->plan(z0, zg, po);
  } catch (const std::invalid_argument& e) {
    return done(PlanStatus::kInvalidInput, e.what());
  }
  r.timings.path_ms = ms_since(tp);
  r.path_checks = path.checks;
  r.mode = path.mode;
  r.confidence = path.confidence;
  r.message = path.message;
  if (path.deadline_exceeded) {
    r.message.clear();
    return too_late(path.message.c_str());
  }
  if (!path.found) {
    if (over_deadline()) return too_late("the latent path");
    return done(PlanStatus::kNoPath, path.message);
  }
  r.waypoints = std::move(path.waypoints);
  if (over_deadline()) return too_late("the latent path");

  // Head: one chunk per segment, in one batch.
  const auto th = Clock::now();
  const int K = static_cast<int>(r.waypoints.size()) - 1;
  const int k = p.chunk, a = impl_->action_dim;
  const HeadSpec& hs = head->spec();
  // The head's chunks for the motions between consecutive waypoints, clipped to the bounds; *over (if
  // given) is set to the largest factor by which a raw action exceeds its bound (<= 1: none does).
  auto decode = [&](const std::vector<LatentState>& wps, double* over = nullptr) {
    const int segments = static_cast<int>(wps.size()) - 1;
    Eigen::MatrixXd inputs(segments, hs.input_dim);
    for (int i = 0; i < segments; ++i) {
      const LatentState dz = wps[static_cast<size_t>(i)].motion_to(wps[static_cast<size_t>(i) + 1]);
      inputs.row(i) = head_input(wps[static_cast<size_t>(i)], dz, hs.with_state).transpose();
    }
    const Eigen::MatrixXd flat = head->predict_rows(inputs);  // segments x (k*a), step after step
    Eigen::MatrixXd out(segments * k, a);
    double worst = 0;
    for (int i = 0; i < segments; ++i)
      for (int s = 0; s < k; ++s)
        for (int j = 0; j < a; ++j) {
          const double v = flat(i, s * a + j);
          if (v > 0 && p.action_high[j] > 0 && std::isfinite(p.action_high[j])) worst = std::max(worst, v / p.action_high[j]);
          if (v < 0 && p.action_low[j] < 0 && std::isfinite(p.action_low[j])) worst = std::max(worst, v / p.action_low[j]);
          out(i * k + s, j) = std::clamp(v, p.action_low[j], p.action_high[j]);
        }
    if (over) *over = worst;
    return out;
  };
  double over = 0;
  Eigen::MatrixXd actions = decode(r.waypoints, &over);
  if (p.segments_fit_bounds && over > 1 + 1e-9 && K < o.max_waypoints) {
    // The same query with enough segments that each chunk's motion fits the bounds.
    PathOptions fit = po;
    fit.min_segments = std::min(o.max_waypoints, static_cast<int>(std::ceil(K * over)));
    LatentPathResult again;
    try {
      again = impl_->path->plan(z0, zg, fit);
    } catch (const std::invalid_argument&) {
      again.found = false;
    }
    r.path_checks += again.checks;
    if (again.deadline_exceeded || over_deadline()) return too_late("the latent path (fitting the bounds)");
    if (again.found) {
      r.waypoints = std::move(again.waypoints);
      actions = decode(r.waypoints);
    }
  }
  const int K_head = static_cast<int>(r.waypoints.size()) - 1;
  r.timings.head_ms = ms_since(th);
  if (!actions.allFinite()) return done(PlanStatus::kInvalidInput, "the head produced a non-finite action");
  r.actions = actions;
  if (over_deadline()) return too_late("the head");

  // Refinement (bounds, smoothness, latent-goal consistency).
  if (o.refine && p.action_low.allFinite() && p.action_high.allFinite()) {
    const auto tr = Clock::now();
    bool cut = false;
    try {
      const Refiner refiner(p.forward, p.refiner);
      RefineProblem prob;
      prob.head_actions = actions;
      prob.chunk = k;
      prob.waypoints = r.waypoints;
      prob.action_low = p.action_low;
      prob.action_high = p.action_high;
      const RefineResult rr = refiner.refine(prob, deadline);
      cut = rr.deadline_exceeded;
      if (!cut && rr.actions.allFinite()) r.actions = rr.actions;
    } catch (const std::exception& e) {
      r.message += std::string(r.message.empty() ? "" : "; ") + "refinement skipped: " + e.what();
    }
    r.timings.refine_ms = ms_since(tr);
    if (cut || over_deadline()) return too_late("refinement");
  }

  // Search: CEM over the first H chunks through the learned latent dynamics, from the actions so
  // far; the objective is the predicted latent's distance to the goal after H chunks (DINO-WM's
  // "last" objective on the compact latent). H is the bundle's horizon, capped at the path's K
  // segments unless search_cap_to_path is off (going around an object can take longer than the
  // line suggests; measured on push_cube tuning episodes, the cap did better). The waypoints
  // become the predicted latents after each searched chunk; chunks after H (if K > H) stay as
  // the head decoded them, with their path waypoints.
  if (search == PlanSearch::kCem) {
    const auto ts = Clock::now();
    // The first mean: the actions so far along the latent path, or (search_seed "graph") the head's
    // actions along the data's transition graph, whose K segments then cap the horizon.
    int seed_k = K_head;
    Eigen::MatrixXd seed_actions = r.actions;
    std::vector<LatentState> seed_waypoints = r.waypoints;
    const SearchSeed seed_from = o.search_seed.value_or(p.search_seed);
    if (seed_from == SearchSeed::kGraph && !p.transitions)
      return done(PlanStatus::kInvalidInput, "search seed 'graph' needs the model's '" + std::string(kTransitionsPart) +
                                                 "' part (run `stamo build-transitions`)");
    if (seed_from == SearchSeed::kGraph) {
      const GraphPath gp = p.transitions->shortest_path(z0.flat(), zg.flat(), p.search_seed_join);
      if (gp.found) {
        std::vector<LatentState> line{z0};
        for (int node : gp.nodes)
          line.push_back(LatentState::from_flat(p.transitions->points().row(node).transpose(), impl_->tokens, impl_->dim));
        line.push_back(zg);
        if (p.search_seed_spacing == SeedSpacing::kSteps) {
          // Waypoints at every chunk-th node (each a recorded step of the data), the goal last.
          const int stride = std::max(1, p.chunk / std::max(1, p.transitions->stride()));
          const int nodes = static_cast<int>(gp.nodes.size());
          seed_k = std::clamp((nodes + stride - 1) / stride, o.min_waypoints, o.max_waypoints);
          seed_waypoints.assign({z0});
          for (int i = 1; i < seed_k; ++i) {
            const int at = std::min(nodes - 1, (i * nodes) / seed_k);
            seed_waypoints.push_back(line[static_cast<size_t>(at) + 1]);
          }
          seed_waypoints.push_back(zg);
        } else {
          seed_k = choose_segments(path_length(line), impl_->path->motion_length(), o.min_waypoints, o.max_waypoints);
          seed_waypoints = resample_by_arc_length(line, seed_k);
        }
        seed_actions = decode(seed_waypoints);
        r.message += std::string(r.message.empty() ? "" : "; ") + "search seeded by the transition graph (" +
                     std::to_string(gp.nodes.size()) + " nodes, " + std::to_string(gp.links) + " links, " +
                     std::to_string(seed_k) + " segments)";
      } else {
        r.message += std::string(r.message.empty() ? "" : "; ") + "search seeded by the line: " + gp.message;
      }
    }
    DynamicsSearchOptions so = p.search_options;
    if (p.search_cap_to_path) so.horizon = std::clamp(seed_k, 1, so.horizon);
    const int H = so.horizon;
    std::mt19937_64 rng(o.seed ^ 0x5EA2C4ull);
    DynamicsSearchInfo info;
    const PlanResult s = dynamics_search(*p.latent_predictor, {z0.matrix()}, zg.matrix(), so, rng, &info,
                                          &seed_actions, deadline, impl_->cem_iteration_ms_per_chunk.load() * H);
    if (info.longest_step_ms > 0) impl_->cem_iteration_ms_per_chunk.store(info.longest_step_ms / H);
    if (s.status == PlanStatus::kDeadlineExceeded) {
      r.timings.search_ms = ms_since(ts);
      return too_late(("the CEM search (" + s.message + ")").c_str());
    }
    if (!s) return done(s.status, "search: " + s.message);
    const int rows = std::max(H, seed_k) * k;
    Eigen::MatrixXd acts(rows, a);
    acts.topRows(H * k) = s.actions;
    if (seed_k > H) acts.bottomRows((seed_k - H) * k) = seed_actions.bottomRows((seed_k - H) * k);
    std::vector<LatentState> wps{z0};
    const Eigen::RowVectorXf flat_plan = [&] {
      Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> f = s.actions.cast<float>();
      return Eigen::RowVectorXf(Eigen::Map<const Eigen::RowVectorXf>(f.data(), f.size()));
    }();
    for (int h = 1; h <= H; ++h) {
      if (over_deadline()) break;
      wps.emplace_back(p.latent_predictor->rollout({z0.matrix()}, flat_plan.head(h * k * a), h));
    }
    for (int i = H + 1; i <= seed_k; ++i) wps.push_back(seed_waypoints[static_cast<size_t>(i)]);
    r.timings.search_ms = ms_since(ts);
    if (over_deadline()) return too_late("the search's waypoints");
    r.actions = std::move(acts);
    r.waypoints = std::move(wps);
  }
  return done(PlanStatus::kOk, "");
}

const Encoder* Planner::encoder() const { return impl_->p.encoder.get(); }
const LatentManifold* Planner::manifold() const { return impl_->p.manifold.get(); }
const ForwardModel* Planner::forward() const { return impl_->p.forward.get(); }
const LatentDynamics* Planner::latent_predictor() const { return impl_->p.latent_predictor.get(); }
const TransitionGraph* Planner::transitions() const { return impl_->p.transitions.get(); }
PlanSearch Planner::default_search() const { return impl_->p.search; }
SearchSeed Planner::default_search_seed() const { return impl_->p.search_seed; }
const DynamicsSearchOptions& Planner::search_options() const { return impl_->p.search_options; }
const RefinerOptions& Planner::refiner_options() const { return impl_->p.refiner; }
const ActionHead* Planner::head(const std::string& name) const {
  const std::string n = name.empty() ? impl_->p.default_head : name;
  if (n == "linear") return impl_->p.linear_head.get();
  if (n == "mlp") return impl_->p.mlp_head.get();
  return nullptr;
}
std::vector<std::string> Planner::heads() const {
  std::vector<std::string> out;
  if (impl_->p.linear_head) out.push_back("linear");
  if (impl_->p.mlp_head) out.push_back("mlp");
  return out;
}
const std::string& Planner::default_head() const { return impl_->p.default_head; }
int Planner::chunk() const { return impl_->p.chunk; }
int Planner::action_dim() const { return impl_->action_dim; }
const Eigen::VectorXd& Planner::action_low() const { return impl_->p.action_low; }
const Eigen::VectorXd& Planner::action_high() const { return impl_->p.action_high; }
double Planner::motion_length() const { return impl_->p.motion_length; }
int Planner::tokens() const { return impl_->tokens; }
int Planner::dim() const { return impl_->dim; }
const Manifest* Planner::manifest() const { return impl_->manifest.get(); }
const fs::path& Planner::bundle_dir() const { return impl_->dir; }

}  // namespace stamo
