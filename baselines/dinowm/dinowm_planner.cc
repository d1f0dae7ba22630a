// The DINO-WM baseline: dense patch features of the bundle's encoder, its dense predictor, and the
// neutral dynamics search (stamo/optimize/dynamics_search.h).
#include "stamo/dinowm/dinowm_planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <numeric>
#include <stdexcept>
#include <string>

#include "stamo/common/timing.h"
#include "stamo/latent/bundle.h"

namespace stamo {
namespace {

using Clock = std::chrono::steady_clock;

}  // namespace

DinoWmPlanner::DinoWmPlanner(std::shared_ptr<const Encoder> encoder, std::shared_ptr<const LatentDynamics> predictor,
                             DinoWmBundleDefaults defaults)
    : encoder_(std::move(encoder)), predictor_(std::move(predictor)), defaults_(std::move(defaults)) {
  if (!encoder_ || !predictor_) throw std::invalid_argument("DinoWmPlanner: null encoder or predictor");
  const auto info = encoder_->info();
  const auto& o = predictor_->options();
  if (info.dense_tokens != o.tokens || info.dense_dim != o.feature_dim)
    throw std::invalid_argument("DinoWmPlanner: the encoder's dense features are " + std::to_string(info.dense_tokens) +
                                "x" + std::to_string(info.dense_dim) + " but the predictor was trained on " +
                                std::to_string(o.tokens) + "x" + std::to_string(o.feature_dim));
}

PlanResult DinoWmPlanner::plan(const cv::Mat& start, const cv::Mat& goal, const DynamicsSearchOptions& options,
                               std::mt19937_64& rng, DynamicsSearchInfo* info) const {
  options.validate();
  const auto t0 = Clock::now();
  PlanResult r;
  if (start.empty() || goal.empty() || start.type() != CV_8UC3 || goal.type() != CV_8UC3) {
    r.status = PlanStatus::kInvalidInput;
    r.message = std::string("DinoWmPlanner: ") + (start.empty() || start.type() != CV_8UC3 ? "start" : "goal") +
                " image is empty or not RGB CV_8UC3";
    return r;
  }
  std::vector<MatrixRowF> f;
  try {
    f = encoder_->dense_features_batch({start, goal});
  } catch (const std::invalid_argument& e) {
    r.status = PlanStatus::kInvalidInput;
    r.message = e.what();
    return r;
  }
  const double enc = ms_since(t0);
  DynamicsSearchInfo local;
  DynamicsSearchInfo* inf = info ? info : &local;
  r = plan_features({f[0]}, f[1], options, rng, inf);
  inf->encode_ms = enc;
  inf->total_ms = ms_since(t0);
  r.timings.encode_ms = enc;
  r.timings.total_ms = inf->total_ms;
  return r;
}

PlanResult DinoWmPlanner::plan_features(const std::vector<MatrixRowF>& history, const MatrixRowF& goal,
                                        const DynamicsSearchOptions& options, std::mt19937_64& rng,
                                        DynamicsSearchInfo* info, const Eigen::MatrixXd* warm_start) const {
  return dynamics_search(*predictor_, history, goal, options, rng, info, warm_start);
}

DinoWmPlanner load_dinowm_planner(const std::string& bundle_dir) {
  const Manifest m = read_manifest(bundle_dir);
  DinoWmBundleDefaults defaults =
      dinowm_bundle_defaults(m, (std::filesystem::path(bundle_dir) / kManifestFileName).string());
  if (!m.has_part("predictor")) {
    std::string have;
    for (const auto& [name, spec] : m.parts) have += (have.empty() ? "" : ", ") + name;
    throw std::runtime_error("bundle " + bundle_dir + " has no \"predictor\" part (parts: " +
                             (have.empty() ? "none" : have) +
                             "); train one with `stamo train-predictor --model " + bundle_dir + " --data FILE`");
  }
  check_part(m, "predictor");
  const auto& part = m.part("predictor");
  const std::filesystem::path file = std::filesystem::path(bundle_dir) / (part.file.empty() ? kPredictorFile : part.file);
  if (!part.hash.empty() && std::filesystem::exists(file) && file_hash(file) != part.hash)
    throw std::runtime_error("predictor file " + file.string() + " has hash " + file_hash(file) +
                             " but the manifest lists " + part.hash);
  auto predictor = std::shared_ptr<const LatentDynamics>(LatentDynamics::load(file));
  if (!predictor->encoder_hash().empty() && predictor->encoder_hash() != m.encoder.id)
    throw std::runtime_error("predictor " + file.string() + " was trained for encoder " + predictor->encoder_hash() +
                             " but bundle " + bundle_dir + " has encoder " + m.encoder.id);
  auto encoder = std::shared_ptr<const Encoder>(load_encoder(bundle_dir, m));
  const auto info = encoder->info();
  const auto& o = predictor->options();
  if (info.dense_tokens != o.tokens || info.dense_dim != o.feature_dim)
    throw std::runtime_error("predictor " + file.string() + " expects " + std::to_string(o.tokens) + "x" +
                             std::to_string(o.feature_dim) + " dense features but the encoder of " + bundle_dir +
                             " gives " + std::to_string(info.dense_tokens) + "x" + std::to_string(info.dense_dim));
  if (o.action_dim != m.action.dim)
    throw std::runtime_error("predictor " + file.string() + " has action_dim " + std::to_string(o.action_dim) +
                             " but bundle " + bundle_dir + " has action dim " + std::to_string(m.action.dim));
  return DinoWmPlanner(encoder, predictor, std::move(defaults));
}

}  // namespace stamo
