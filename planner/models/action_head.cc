#include "stamo/models/action_head.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "stamo/common/atomic_file.h"
#include "stamo/models/mlp_head.h"

namespace stamo {

nlohmann::json to_json(const HeadSpec& s) {
  nlohmann::json j;
  j["tokens"] = s.tokens;
  j["dim"] = s.dim;
  j["input_dim"] = s.input_dim;
  j["chunk"] = s.chunk;
  j["action_dim"] = s.action_dim;
  j["with_state"] = s.with_state;
  j["encoder_hash"] = s.encoder_hash;
  j["test_mse"] = std::isfinite(s.test_mse) ? nlohmann::json(s.test_mse) : nlohmann::json();
  return j;
}

HeadSpec head_spec_from_json(const nlohmann::json& j) {
  HeadSpec s;
  s.tokens = j.value("tokens", 0);
  s.dim = j.value("dim", 0);
  s.input_dim = j.at("input_dim").get<int>();
  s.chunk = j.at("chunk").get<int>();
  s.action_dim = j.at("action_dim").get<int>();
  s.with_state = j.value("with_state", false);
  s.encoder_hash = j.value("encoder_hash", std::string());
  if (j.contains("test_mse") && j["test_mse"].is_number()) s.test_mse = j["test_mse"].get<double>();
  if (s.input_dim <= 0 || s.chunk <= 0 || s.action_dim <= 0)
    throw std::runtime_error("head spec: bad shape input_dim=" + std::to_string(s.input_dim) +
                             " chunk=" + std::to_string(s.chunk) +
                             " action_dim=" + std::to_string(s.action_dim));
  return s;
}

Eigen::MatrixXd ActionHead::predict(const LatentState& z, const LatentState& dz) const {
  const HeadSpec& s = spec();
  if (s.tokens > 0 && (dz.tokens() != s.tokens || dz.dim() != s.dim))
    throw std::invalid_argument("action head: motion is " + std::to_string(dz.tokens()) + "x" +
                                std::to_string(dz.dim()) + ", the head expects " +
                                std::to_string(s.tokens) + "x" + std::to_string(s.dim));
  if (!dz.all_finite()) throw std::invalid_argument("action head: non-finite latent motion");
  if (s.with_state) {
    if (z.tokens() != dz.tokens() || z.dim() != dz.dim())
      throw std::invalid_argument("action head: state is " + std::to_string(z.tokens()) + "x" +
                                  std::to_string(z.dim()) + ", the motion " +
                                  std::to_string(dz.tokens()) + "x" + std::to_string(dz.dim()));
    if (!z.all_finite()) throw std::invalid_argument("action head: non-finite latent state");
  }
  const Eigen::VectorXd x = head_input(z, dz, s.with_state);
  if (x.size() != s.input_dim)
    throw std::invalid_argument("action head: input has " + std::to_string(x.size()) +
                                " values, the head expects " + std::to_string(s.input_dim));
  const Eigen::MatrixXd row = predict_rows(x.transpose());
  Eigen::MatrixXd chunk(s.chunk, s.action_dim);
  for (int t = 0; t < s.chunk; ++t) chunk.row(t) = row.row(0).segment(t * s.action_dim, s.action_dim);
  return chunk;
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::unique_ptr<ActionHead> load_action_head(const std::filesystem::path& path) {
  const std::string bytes = read_file(path);
  if (bytes.rfind(MlpHead::kMagic, 0) == 0) return MlpHead::load(path);
  if (!bytes.empty() && bytes.find_first_not_of(" \t\r\n") != std::string::npos &&
      bytes[bytes.find_first_not_of(" \t\r\n")] == '{')
    return LinearHead::load(path);
  throw std::runtime_error(path.string() + ": not an action head file (neither linear JSON nor mlp binary)");
}

LinearHead::LinearHead(HeadSpec spec, RidgeRegression ridge)
    : spec_(std::move(spec)), ridge_(std::move(ridge)) {
  if (ridge_.input_dim() != spec_.input_dim || ridge_.output_dim() != spec_.chunk * spec_.action_dim)
    throw std::invalid_argument("linear head: ridge " + std::to_string(ridge_.output_dim()) + "x" +
                                std::to_string(ridge_.input_dim()) + " does not fit spec input " +
                                std::to_string(spec_.input_dim) + ", chunk " +
                                std::to_string(spec_.chunk) + "x" + std::to_string(spec_.action_dim));
}

std::unique_ptr<LinearHead> LinearHead::fit(const Tuples& fit, const Tuples& val, HeadSpec spec,
                                            const RidgeOptions& options) {
  if (fit.inputs.cols() != spec.input_dim || fit.targets.cols() != spec.chunk * spec.action_dim)
    throw std::invalid_argument("linear head: tuples " + std::to_string(fit.inputs.cols()) + " -> " +
                                std::to_string(fit.targets.cols()) + " do not match spec " +
                                std::to_string(spec.input_dim) + " -> " +
                                std::to_string(spec.chunk * spec.action_dim));
  RidgeRegression r;
  r.fit(fit.inputs, fit.targets, val.inputs, val.targets, options);
  return std::make_unique<LinearHead>(std::move(spec), std::move(r));
}

Eigen::MatrixXd LinearHead::predict_rows(const Eigen::MatrixXd& inputs) const {
  if (inputs.cols() != spec_.input_dim)
    throw std::invalid_argument("linear head: input rows have " + std::to_string(inputs.cols()) +
                                " values, the head expects " + std::to_string(spec_.input_dim));
  return ridge_.predict(inputs);
}

void LinearHead::save(const std::filesystem::path& path) const {
  nlohmann::json j;
  j["format"] = "stamo-head";
  j["kind"] = "linear";
  j["spec"] = to_json(spec_);
  j["ridge"] = ridge_.to_json();
  write_file_atomic(path, j.dump(), AtomicWriteOptions{.force = true});
}

std::unique_ptr<LinearHead> LinearHead::load(const std::filesystem::path& path) {
  const std::string text = read_file(path);
  try {
    const auto j = nlohmann::json::parse(text);
    if (j.value("kind", std::string()) != "linear")
      throw std::runtime_error("kind is '" + j.value("kind", std::string()) + "', not 'linear'");
    return std::make_unique<LinearHead>(head_spec_from_json(j.at("spec")),
                                        RidgeRegression::from_json(j.at("ridge")));
  } catch (const std::exception& e) {
    throw std::runtime_error(path.string() + ": not a valid linear head: " + e.what());
  }
}

}  // namespace stamo
