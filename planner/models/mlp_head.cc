// The only torch translation unit of the heads: training. Inference is Eigen.
#include "stamo/models/mlp_head.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>
#include <stdexcept>

#include "stamo/common/atomic_file.h"
#include "stamo/common/json_options.h"
#include "stamo/models/plan.h"
#include "stamo/common/timing.h"

namespace stamo {
namespace {

torch::Tensor to_tensor(const Eigen::MatrixXd& m) {
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> f = m.cast<float>();
  return torch::from_blob(f.data(), {f.rows(), f.cols()}, torch::kFloat32).clone();
}

Eigen::MatrixXf from_tensor(const torch::Tensor& t) {
  auto c = t.detach().to(torch::kFloat32).contiguous();
  Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> m(
      c.data_ptr<float>(), c.size(0), c.dim() > 1 ? c.size(1) : 1);
  return m;
}

void column_stats(const Eigen::MatrixXd& x, Eigen::VectorXf* mean, Eigen::VectorXf* sd) {
  const Eigen::RowVectorXd mu = x.colwise().mean();
  Eigen::RowVectorXd s =
      ((x.rowwise() - mu).array().square().colwise().sum() / static_cast<double>(x.rows())).sqrt();
  for (Eigen::Index j = 0; j < s.size(); ++j)
    if (!(s[j] > 1e-12)) s[j] = 1.0;
  *mean = mu.transpose().cast<float>();
  *sd = s.transpose().cast<float>();
}

void check_tuples(const Tuples& t, const HeadSpec& spec, const char* what) {
  if (t.rows() == 0) throw std::invalid_argument(std::string("mlp head: no ") + what + " tuples");
  if (t.inputs.cols() != spec.input_dim || t.targets.cols() != spec.chunk * spec.action_dim)
    throw std::invalid_argument(std::string("mlp head: ") + what + " tuples " +
                                std::to_string(t.inputs.cols()) + " -> " +
                                std::to_string(t.targets.cols()) + " do not match spec " +
                                std::to_string(spec.input_dim) + " -> " +
                                std::to_string(spec.chunk * spec.action_dim));
  if (!t.inputs.allFinite() || !t.targets.allFinite())
    throw std::invalid_argument(std::string("mlp head: non-finite ") + what + " tuples");
}

}  // namespace

std::string_view to_string(MlpActivation activation) {
  return activation == MlpActivation::kRelu ? "relu" : "gelu";
}

MlpActivation parse_mlp_activation(std::string_view name) {
  if (name == "gelu") return MlpActivation::kGelu;
  if (name == "relu") return MlpActivation::kRelu;
  throw std::invalid_argument("unknown activation '" + printable(std::string(name)) + "' (gelu, relu)");
}

void to_json(nlohmann::json& j, MlpActivation v) { j = std::string(to_string(v)); }
void from_json(const nlohmann::json& j, MlpActivation& v) { v = parse_mlp_activation(json_name(j, "activation")); }

namespace {
bool known(MlpActivation a) { return a == MlpActivation::kGelu || a == MlpActivation::kRelu; }
}  // namespace

MlpHead::MlpHead(HeadSpec spec, MlpActivation activation, Eigen::VectorXf in_mean,
                 Eigen::VectorXf in_std, Eigen::VectorXf out_mean, Eigen::VectorXf out_std,
                 std::vector<Layer> layers)
    : spec_(std::move(spec)),
      activation_(activation),
      in_mean_(std::move(in_mean)),
      in_std_(std::move(in_std)),
      out_mean_(std::move(out_mean)),
      out_std_(std::move(out_std)),
      layers_(std::move(layers)) {
  if (!known(activation_))
    throw std::invalid_argument("mlp head: activation must be gelu or relu, got " +
                                std::to_string(static_cast<int>(activation_)));
  const int out = spec_.chunk * spec_.action_dim;
  bool ok = !layers_.empty() && in_mean_.size() == spec_.input_dim &&
            in_std_.size() == spec_.input_dim && out_mean_.size() == out && out_std_.size() == out;
  Eigen::Index width = spec_.input_dim;
  for (const Layer& l : layers_) {
    ok = ok && l.w.cols() == width && l.b.size() == l.w.rows();
    width = l.w.rows();
  }
  ok = ok && width == out;
  if (!ok)
    throw std::invalid_argument("mlp head: layer shapes do not fit input " +
                                std::to_string(spec_.input_dim) + " -> output " + std::to_string(out));
}

void MlpOptions::validate() const {
  const auto fail = [](const std::string& m) { return std::invalid_argument("MlpOptions: " + m); };
  if (hidden < 1 || hidden > 65536) throw fail("hidden must be in [1, 65536], got " + std::to_string(hidden));
  if (layers < 1 || layers > 64) throw fail("layers must be in [1, 64], got " + std::to_string(layers));
  if (!known(activation))
    throw fail("activation must be gelu or relu, got " + std::to_string(static_cast<int>(activation)));
  if (!(learning_rate > 0) || !std::isfinite(learning_rate))
    throw fail("learning_rate must be finite and > 0, got " + std::to_string(learning_rate));
  if (!(weight_decay >= 0) || !std::isfinite(weight_decay))
    throw fail("weight_decay must be finite and >= 0, got " + std::to_string(weight_decay));
  if (batch < 1) throw fail("batch must be >= 1, got " + std::to_string(batch));
  if (max_epochs < 1) throw fail("max_epochs must be >= 1, got " + std::to_string(max_epochs));
  if (patience < 1) throw fail("patience must be >= 1, got " + std::to_string(patience));
  if (!(max_seconds >= 0) || !std::isfinite(max_seconds))
    throw fail("max_seconds must be finite and >= 0 (0: none), got " + std::to_string(max_seconds));
  if (threads < 0) throw fail("threads must be >= 0, got " + std::to_string(threads));
}

std::unique_ptr<MlpHead> MlpHead::fit(const Tuples& fit, const Tuples& val, HeadSpec spec,
                                      const MlpOptions& o) {
  check_tuples(fit, spec, "training");
  check_tuples(val, spec, "validation");
  o.validate();
  at::set_num_threads(std::max(1, o.threads));
  torch::manual_seed(o.seed);
  std::mt19937_64 rng(o.seed ^ 0x9E3779B97F4A7C15ull);

  Eigen::VectorXf in_mean, in_std, out_mean, out_std;
  column_stats(fit.inputs, &in_mean, &in_std);
  column_stats(fit.targets, &out_mean, &out_std);
  auto standardise = [](const Eigen::MatrixXd& m, const Eigen::VectorXf& mu, const Eigen::VectorXf& sd) {
    return ((m.rowwise() - mu.cast<double>().transpose()).array().rowwise() /
            sd.cast<double>().transpose().array())
        .matrix();
  };
  const torch::Tensor xf = to_tensor(standardise(fit.inputs, in_mean, in_std));
  const torch::Tensor yf = to_tensor(standardise(fit.targets, out_mean, out_std));
  const torch::Tensor xv = to_tensor(standardise(val.inputs, in_mean, in_std));
  const torch::Tensor yv = to_tensor(standardise(val.targets, out_mean, out_std));
  // Validation MSE in raw units: weight each output by its variance.
  const torch::Tensor out_var =
      to_tensor((out_std.cast<double>().array().square()).matrix().transpose());

  torch::nn::Sequential net;
  int64_t width = spec.input_dim;
  for (int l = 0; l < o.layers; ++l) {
    net->push_back(torch::nn::Linear(width, o.hidden));
    if (o.activation == MlpActivation::kGelu)
      net->push_back(torch::nn::GELU());
    else
      net->push_back(torch::nn::ReLU());
    width = o.hidden;
  }
  net->push_back(torch::nn::Linear(width, spec.chunk * spec.action_dim));
  torch::optim::Adam opt(net->parameters(),
                         torch::optim::AdamOptions(o.learning_rate).weight_decay(o.weight_decay));

  const int64_t n = xf.size(0);
  std::vector<int64_t> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  double best = std::numeric_limits<double>::infinity();
  std::vector<torch::Tensor> best_params;
  int since_best = 0, epochs = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int epoch = 0; epoch < o.max_epochs; ++epoch) {
    net->train();
    std::shuffle(order.begin(), order.end(), rng);
    const torch::Tensor perm = torch::from_blob(order.data(), {n}, torch::kInt64);
    bool out_of_time = false;
    for (int64_t b = 0; b < n; b += o.batch) {
      if (o.max_seconds > 0 && epoch > 0 &&
          seconds_since(t0) > o.max_seconds) {
        out_of_time = true;  // the budget is checked per batch; the first epoch always completes
        break;
      }
      const auto idx = perm.slice(0, b, std::min(n, b + o.batch));
      const auto pred = net->forward(xf.index_select(0, idx));
      const auto loss = torch::mse_loss(pred, yf.index_select(0, idx));
      opt.zero_grad();
      loss.backward();
      opt.step();
    }
    if (out_of_time) break;
    ++epochs;
    double mse;
    {
      torch::NoGradGuard ng;
      net->eval();
      mse = ((net->forward(xv) - yv).square() * out_var).mean().item<double>();
    }
    if (mse < best * (1 - 1e-4)) {
      best = mse;
      since_best = 0;
      best_params.clear();
      for (const auto& p : net->parameters()) best_params.push_back(p.detach().clone());
    } else if (++since_best >= o.patience) {
      break;
    }
    const double secs =
        seconds_since(t0);
    if (o.max_seconds > 0 && secs > o.max_seconds) {
      spdlog::debug("mlp head: time budget {:.0f} s reached after {} epochs", o.max_seconds, epochs);
      break;
    }
  }
  // Export the kept weights (Linear layers sit at even positions of `net`).
  std::vector<Layer> layers;
  for (size_t i = 0; i + 1 < best_params.size(); i += 2) {
    Layer l;
    l.w = from_tensor(best_params[i]);
    l.b = from_tensor(best_params[i + 1].reshape({-1, 1})).col(0);
    layers.push_back(std::move(l));
  }
  auto head = std::make_unique<MlpHead>(std::move(spec), o.activation, in_mean, in_std, out_mean,
                                        out_std, std::move(layers));
  head->val_mse_ = best;
  head->epochs_ = epochs;
  return head;
}

Eigen::MatrixXd MlpHead::predict_rows(const Eigen::MatrixXd& inputs) const {
  if (inputs.cols() != spec_.input_dim)
    throw std::invalid_argument("mlp head: input rows have " + std::to_string(inputs.cols()) +
                                " values, the head expects " + std::to_string(spec_.input_dim));
  // Column per sample.
  Eigen::MatrixXf h = ((inputs.cast<float>().transpose().colwise() - in_mean_).array().colwise() /
                       in_std_.array())
                          .matrix();
  for (size_t l = 0; l < layers_.size(); ++l) {
    Eigen::MatrixXf y = (layers_[l].w * h).colwise() + layers_[l].b;
    if (l + 1 < layers_.size()) {
      if (activation_ == MlpActivation::kRelu) {
        y = y.cwiseMax(0.0f);
      } else {
        y = y.unaryExpr([](float v) { return 0.5f * v * (1.0f + std::erf(v * 0.70710678118654752f)); });
      }
    }
    h = std::move(y);
  }
  h = (h.array().colwise() * out_std_.array()).matrix().colwise() + out_mean_;
  return h.transpose().cast<double>();
}

void MlpHead::save(const std::filesystem::path& path) const {
  nlohmann::json j;
  j["format"] = "stamo-head";
  j["kind"] = "mlp";
  j["spec"] = to_json(spec_);
  j["activation"] = activation_;  // its name
  j["validation_mse"] = val_mse_;
  j["epochs"] = epochs_;
  nlohmann::json shapes = nlohmann::json::array();
  for (const Layer& l : layers_) shapes.push_back({l.w.rows(), l.w.cols()});
  j["layers"] = shapes;
  const std::string header = j.dump();
  std::string bytes(kMagic);
  const uint64_t len = header.size();
  bytes.append(reinterpret_cast<const char*>(&len), sizeof(len));
  bytes += header;
  auto put = [&bytes](const float* p, Eigen::Index count) {
    bytes.append(reinterpret_cast<const char*>(p), static_cast<size_t>(count) * sizeof(float));
  };
  put(in_mean_.data(), in_mean_.size());
  put(in_std_.data(), in_std_.size());
  put(out_mean_.data(), out_mean_.size());
  put(out_std_.data(), out_std_.size());
  for (const Layer& l : layers_) {
    const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> w = l.w;
    put(w.data(), w.size());
    put(l.b.data(), l.b.size());
  }
  write_file_atomic(path, bytes, AtomicWriteOptions{.force = true});
}

std::unique_ptr<MlpHead> MlpHead::load(const std::filesystem::path& path) {
  const std::string bytes = read_file(path);
  const size_t magic = std::strlen(kMagic);
  auto fail = [&path](const std::string& why) -> std::runtime_error {
    return std::runtime_error(path.string() + ": not a valid mlp head: " + why);
  };
  if (bytes.size() < magic + 8 || bytes.compare(0, magic, kMagic) != 0) throw fail("bad magic");
  uint64_t len = 0;
  std::memcpy(&len, bytes.data() + magic, sizeof(len));
  size_t pos = magic + sizeof(len);
  if (len > bytes.size() - pos) throw fail("truncated header");
  nlohmann::json j;
  HeadSpec spec;
  MlpActivation activation = MlpActivation::kGelu;  // heads written before the field
  std::vector<std::pair<int, int>> shapes;
  try {
    j = nlohmann::json::parse(bytes.substr(pos, len));
    spec = head_spec_from_json(j.at("spec"));
    if (j.contains("activation")) activation = j.at("activation").get<MlpActivation>();
    for (const auto& s : j.at("layers")) shapes.emplace_back(s.at(0).get<int>(), s.at(1).get<int>());
  } catch (const std::exception& e) {
    throw fail(e.what());
  }
  pos += len;
  auto take = [&](Eigen::Index count) {
    if (count < 0 || static_cast<size_t>(count) * sizeof(float) > bytes.size() - pos)
      throw fail("truncated weights");
    Eigen::VectorXf v(count);
    std::memcpy(v.data(), bytes.data() + pos, static_cast<size_t>(count) * sizeof(float));
    pos += static_cast<size_t>(count) * sizeof(float);
    return v;
  };
  const int out = spec.chunk * spec.action_dim;
  Eigen::VectorXf in_mean = take(spec.input_dim), in_std = take(spec.input_dim);
  Eigen::VectorXf out_mean = take(out), out_std = take(out);
  std::vector<Layer> layers;
  for (const auto& [r, c] : shapes) {
    Layer l;
    const Eigen::VectorXf w = take(static_cast<Eigen::Index>(r) * c);
    l.w = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        w.data(), r, c);
    l.b = take(r);
    layers.push_back(std::move(l));
  }
  if (pos != bytes.size()) throw fail("trailing bytes");
  try {
    auto head = std::make_unique<MlpHead>(spec, activation, in_mean,
                                          in_std, out_mean, out_std, std::move(layers));
    head->val_mse_ = j.value("validation_mse", 0.0);
    head->epochs_ = j.value("epochs", 0);
    return head;
  } catch (const std::invalid_argument& e) {
    throw fail(e.what());
  }
}

}  // namespace stamo
