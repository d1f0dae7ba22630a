#include "stamo/models/forward_model.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "stamo/common/atomic_file.h"
#include "stamo/models/action_head.h"

namespace stamo {
namespace {

Eigen::MatrixXd model_inputs(const Tuples& t, int latent, bool use_state) {
  const Eigen::Index ca = t.targets.cols();
  Eigen::MatrixXd x(t.rows(), (use_state ? latent : 0) + ca);
  if (use_state) x.leftCols(latent) = t.inputs.rightCols(latent);
  x.rightCols(ca) = t.targets;
  return x;
}

void check_tuples(const Tuples& t, const ForwardModelSpec& s, const char* what) {
  const int latent = s.tokens * s.dim;
  if (t.rows() == 0) throw std::invalid_argument(std::string("forward model: no ") + what + " tuples");
  if (t.inputs.cols() != 2 * latent || t.targets.cols() != s.chunk * s.action_dim)
    throw std::invalid_argument(std::string("forward model: ") + what + " tuples have inputs " +
                                std::to_string(t.inputs.cols()) + " and targets " +
                                std::to_string(t.targets.cols()) + "; expected [dz, z] of 2x" +
                                std::to_string(latent) + " and " +
                                std::to_string(s.chunk * s.action_dim) + " (make them with_state)");
}

}  // namespace

ForwardModel::ForwardModel(ForwardModelSpec spec, RidgeRegression ridge)
    : spec_(std::move(spec)), ridge_(std::move(ridge)) {
  const int in = (spec_.use_state ? latent_size() : 0) + chunk_size();
  if (spec_.tokens <= 0 || spec_.dim <= 0 || spec_.chunk <= 0 || spec_.action_dim <= 0 ||
      ridge_.input_dim() != in || ridge_.output_dim() != latent_size())
    throw std::invalid_argument("forward model: ridge " + std::to_string(ridge_.output_dim()) + "x" +
                                std::to_string(ridge_.input_dim()) + " does not fit latent " +
                                std::to_string(spec_.tokens) + "x" + std::to_string(spec_.dim) +
                                ", chunk " + std::to_string(spec_.chunk) + "x" +
                                std::to_string(spec_.action_dim));
  if (!(spec_.motion_scale2 > 0) || !std::isfinite(spec_.motion_scale2)) spec_.motion_scale2 = 1.0;
}

std::unique_ptr<ForwardModel> ForwardModel::fit(const Tuples& fit, const Tuples& val,
                                                ForwardModelSpec spec, const RidgeOptions& options) {
  check_tuples(fit, spec, "training");
  check_tuples(val, spec, "validation");
  const int latent = spec.tokens * spec.dim;
  const Eigen::MatrixXd dz = fit.inputs.leftCols(latent);
  spec.motion_scale2 = dz.rowwise().squaredNorm().mean();
  RidgeRegression r;
  r.fit(model_inputs(fit, latent, spec.use_state), dz, model_inputs(val, latent, spec.use_state),
        val.inputs.leftCols(latent), options);
  return std::make_unique<ForwardModel>(std::move(spec), std::move(r));
}

LatentState ForwardModel::predict(const LatentState& z, const Eigen::MatrixXd& chunk) const {
  if (z.tokens() != spec_.tokens || z.dim() != spec_.dim)
    throw std::invalid_argument("forward model: latent is " + std::to_string(z.tokens()) + "x" +
                                std::to_string(z.dim()) + ", the model expects " +
                                std::to_string(spec_.tokens) + "x" + std::to_string(spec_.dim));
  if (chunk.rows() != spec_.chunk || chunk.cols() != spec_.action_dim)
    throw std::invalid_argument("forward model: chunk is " + std::to_string(chunk.rows()) + "x" +
                                std::to_string(chunk.cols()) + ", the model expects " +
                                std::to_string(spec_.chunk) + "x" + std::to_string(spec_.action_dim));
  if (!z.all_finite() || !chunk.allFinite())
    throw std::invalid_argument("forward model: non-finite latent or action");
  Eigen::VectorXd a(chunk_size());
  for (int t = 0; t < spec_.chunk; ++t) a.segment(t * spec_.action_dim, spec_.action_dim) = chunk.row(t);
  const Eigen::VectorXd dz = predict_flat(z.flat().cast<double>(), a);
  return LatentState::from_flat(dz.cast<float>(), spec_.tokens, spec_.dim);
}

Eigen::VectorXd ForwardModel::predict_flat(const Eigen::VectorXd& z, const Eigen::VectorXd& a) const {
  if (z.size() != latent_size() || a.size() != chunk_size())
    throw std::invalid_argument("forward model: flat inputs of " + std::to_string(z.size()) + " and " +
                                std::to_string(a.size()) + " values, expected " +
                                std::to_string(latent_size()) + " and " + std::to_string(chunk_size()));
  const Eigen::MatrixXd& w = ridge_.weights();
  Eigen::VectorXd dz = ridge_.bias() + w.rightCols(chunk_size()) * a;
  if (spec_.use_state) dz.noalias() += w.leftCols(latent_size()) * z;
  return dz;
}

Eigen::MatrixXd ForwardModel::predict_tuples(const Tuples& t) const {
  check_tuples(t, spec_, "prediction");
  return ridge_.predict(model_inputs(t, latent_size(), spec_.use_state));
}

Eigen::MatrixXd ForwardModel::action_jacobian() const { return ridge_.weights().rightCols(chunk_size()); }

Eigen::MatrixXd ForwardModel::state_jacobian() const {
  if (!spec_.use_state) return Eigen::MatrixXd::Zero(latent_size(), latent_size());
  return ridge_.weights().leftCols(latent_size());
}

void ForwardModel::save(const std::filesystem::path& path) const {
  nlohmann::json j;
  j["format"] = "stamo-forward";
  j["kind"] = "ridge";
  j["tokens"] = spec_.tokens;
  j["dim"] = spec_.dim;
  j["chunk"] = spec_.chunk;
  j["action_dim"] = spec_.action_dim;
  j["use_state"] = spec_.use_state;
  j["encoder_hash"] = spec_.encoder_hash;
  j["motion_scale2"] = spec_.motion_scale2;
  j["test_mse"] = std::isfinite(spec_.test_mse) ? nlohmann::json(spec_.test_mse) : nlohmann::json();
  j["ridge"] = ridge_.to_json();
  write_file_atomic(path, j.dump(), AtomicWriteOptions{.force = true});
}

std::unique_ptr<ForwardModel> ForwardModel::load(const std::filesystem::path& path) {
  const std::string text = read_file(path);
  try {
    const auto j = nlohmann::json::parse(text);
    if (j.value("format", std::string()) != "stamo-forward")
      throw std::runtime_error("format is not 'stamo-forward'");
    ForwardModelSpec s;
    s.tokens = j.at("tokens").get<int>();
    s.dim = j.at("dim").get<int>();
    s.chunk = j.at("chunk").get<int>();
    s.action_dim = j.at("action_dim").get<int>();
    s.use_state = j.value("use_state", true);
    s.encoder_hash = j.value("encoder_hash", std::string());
    s.motion_scale2 = j.value("motion_scale2", 1.0);
    if (j.contains("test_mse") && j["test_mse"].is_number()) s.test_mse = j["test_mse"].get<double>();
    return std::make_unique<ForwardModel>(s, RidgeRegression::from_json(j.at("ridge")));
  } catch (const std::exception& e) {
    throw std::runtime_error(path.string() + ": not a valid forward model: " + e.what());
  }
}

}  // namespace stamo
