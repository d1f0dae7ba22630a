// LatentDynamics: the ViT dynamics model over N x d tokens (the DINO-WM predictor's architecture; libtorch).
#include "stamo/models/latent_dynamics.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <system_error>

#include "stamo/common/atomic_file.h"

namespace stamo {
namespace fs = std::filesystem;
namespace {

constexpr const char* kKind = "dinowm-predictor";
constexpr int kFormatVersion = 1;

struct BlockImpl : torch::nn::Module {
  BlockImpl(int embed, int heads, int mlp)
      : heads_(heads),
        ln1(register_module("ln1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({embed})))),
        ln2(register_module("ln2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({embed})))),
        qkv(register_module("qkv", torch::nn::Linear(embed, 3 * embed))),
        proj(register_module("proj", torch::nn::Linear(embed, embed))),
        fc1(register_module("fc1", torch::nn::Linear(embed, mlp))),
        fc2(register_module("fc2", torch::nn::Linear(mlp, embed))) {}

  /// x: [B, L, E]; mask: [L, L] bool, true = blocked (or undefined).
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& mask) {
    const auto B = x.size(0), L = x.size(1), E = x.size(2);
    const auto hd = E / heads_;
    auto h = qkv(ln1(x)).view({B, L, 3, heads_, hd}).permute({2, 0, 3, 1, 4});
    auto q = h[0], k = h[1], v = h[2];  // [B, heads, L, hd]
    auto att = torch::matmul(q, k.transpose(-2, -1)) / std::sqrt(static_cast<double>(hd));
    if (mask.defined()) att = att.masked_fill(mask, -1e9);
    att = torch::softmax(att, -1);
    auto y = torch::matmul(att, v).transpose(1, 2).reshape({B, L, E});
    auto out = x + proj(y);
    return out + fc2(torch::gelu(fc1(ln2(out))));
  }

  int64_t heads_;
  torch::nn::LayerNorm ln1, ln2;
  torch::nn::Linear qkv, proj, fc1, fc2;
};
TORCH_MODULE(Block);

struct NetImpl : torch::nn::Module {
  explicit NetImpl(const LatentDynamicsOptions& o) : o_(o) {
    const int E = o.embed_dim;
    in = register_module("inp", torch::nn::Linear(o.feature_dim, E));
    act1 = register_module("act1", torch::nn::Linear(o.frameskip * o.action_dim, E));
    act2 = register_module("act2", torch::nn::Linear(E, E));
    pos = register_parameter("pos", torch::zeros({1, 1, o.tokens, E}));
    time = register_parameter("time", torch::zeros({1, o.history, 1, E}));
    for (int i = 0; i < o.layers; ++i)
      blocks.push_back(register_module("block" + std::to_string(i), Block(E, o.heads, o.mlp_dim)));
    out_ln = register_module("out_ln", torch::nn::LayerNorm(torch::nn::LayerNormOptions({E})));
    out = register_module("out", torch::nn::Linear(E, o.feature_dim));
    if (o.history > 1) {
      auto frame = torch::arange(o.history).repeat_interleave(o.tokens);
      mask = frame.unsqueeze(1) < frame.unsqueeze(0);  // query frame < key frame: blocked
    }
  }

  /// Deterministic initialisation from a local generator (no global RNG).
  void init(uint64_t seed) {
    auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
    torch::NoGradGuard ng;
    for (auto& p : named_parameters()) {
      const auto& name = p.key();
      auto& t = p.value();
      if (name.find("ln") != std::string::npos) {
        t.fill_(name.size() >= 6 && name.substr(name.size() - 6) == "weight" ? 1.0 : 0.0);
      } else if (name.size() >= 4 && name.substr(name.size() - 4) == "bias") {
        t.zero_();
      } else {
        t.normal_(0.0, 0.02, gen);
      }
    }
    // Start as "copy the last frame": the residual output begins at zero.
    out->weight.zero_();
    out->bias.zero_();
  }

  /// feats [B, h, N, d] and acts [B, h, k*a], both normalised -> next features [B, h, N, d].
  torch::Tensor forward(const torch::Tensor& feats, const torch::Tensor& acts) {
    const auto B = feats.size(0), h = feats.size(1), N = feats.size(2);
    auto a = act2(torch::gelu(act1(acts))).unsqueeze(2);  // [B, h, 1, E]
    auto x = in(feats) + pos + time.narrow(1, 0, h) + a;   // [B, h, N, E]
    x = x.reshape({B, h * N, -1});
    torch::Tensor m;
    if (h > 1) m = mask.narrow(0, 0, h * N).narrow(1, 0, h * N);
    for (auto& b : blocks) x = b->forward(x, m);
    auto y = out(out_ln(x)).reshape({B, h, N, -1});
    return feats + y;
  }

  LatentDynamicsOptions o_;
  torch::nn::Linear in{nullptr}, act1{nullptr}, act2{nullptr}, out{nullptr};
  torch::nn::LayerNorm out_ln{nullptr};
  torch::Tensor pos, time, mask;
  std::vector<Block> blocks;
};
TORCH_MODULE(Net);

torch::Tensor to_tensor(const Eigen::VectorXf& v) {
  return torch::from_blob(const_cast<float*>(v.data()), {v.size()}, torch::kFloat32).clone();
}

torch::Tensor frames_tensor(const std::vector<MatrixRowF>& frames, int N, int d) {
  auto t = torch::empty({static_cast<int64_t>(frames.size()), N, d}, torch::kFloat32);
  float* p = t.data_ptr<float>();
  for (size_t i = 0; i < frames.size(); ++i)
    std::copy(frames[i].data(), frames[i].data() + static_cast<size_t>(N) * d,
              p + i * static_cast<size_t>(N) * d);
  return t;
}

MatrixRowF to_matrix(const torch::Tensor& t) {  // [N, d]
  auto c = t.contiguous();
  MatrixRowF m(c.size(0), c.size(1));
  std::copy(c.data_ptr<float>(), c.data_ptr<float>() + m.size(), m.data());
  return m;
}

std::string shape(const MatrixRowF& m) {
  return std::to_string(m.rows()) + "x" + std::to_string(m.cols());
}

}  // namespace

void LatentDynamicsOptions::validate() const {
  auto need = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument("LatentDynamicsOptions: " + what);
  };
  need(tokens >= 1, "tokens must be >= 1, got " + std::to_string(tokens));
  need(feature_dim >= 1, "feature_dim must be >= 1, got " + std::to_string(feature_dim));
  need(action_dim >= 1, "action_dim must be >= 1, got " + std::to_string(action_dim));
  need(frameskip >= 1 && frameskip <= 64, "frameskip must be in [1, 64], got " + std::to_string(frameskip));
  need(history >= 1 && history <= 8, "history must be in [1, 8], got " + std::to_string(history));
  need(embed_dim >= 4, "embed_dim must be >= 4, got " + std::to_string(embed_dim));
  need(layers >= 1 && layers <= 24, "layers must be in [1, 24], got " + std::to_string(layers));
  need(heads >= 1 && embed_dim % heads == 0,
       "heads must divide embed_dim (" + std::to_string(embed_dim) + "), got " + std::to_string(heads));
  need(mlp_dim >= 1, "mlp_dim must be >= 1, got " + std::to_string(mlp_dim));
}

struct LatentDynamics::Impl {
  LatentDynamicsOptions o;
  mutable Net net{nullptr};  // forward in eval mode keeps no state: const calls are thread-safe
  torch::Tensor mean, std;  // [d]
  Eigen::VectorXf low, high;
  torch::Tensor low_t, high_t;  // [a]
  std::string encoder_hash;

  explicit Impl(const LatentDynamicsOptions& opt) : o(opt) {
    o.validate();
    net = Net(o);
    net->eval();
    mean = torch::zeros({o.feature_dim});
    std = torch::ones({o.feature_dim});
    set_bounds(Eigen::VectorXf::Constant(o.action_dim, -1.f), Eigen::VectorXf::Constant(o.action_dim, 1.f));
  }

  void set_bounds(const Eigen::VectorXf& l, const Eigen::VectorXf& h) {
    if (l.size() != o.action_dim || h.size() != o.action_dim)
      throw std::invalid_argument("LatentDynamics: action bounds must have action_dim = " +
                                  std::to_string(o.action_dim) + " entries, got " +
                                  std::to_string(l.size()) + " / " + std::to_string(h.size()));
    for (int i = 0; i < o.action_dim; ++i)
      if (!(h[i] > l[i]))
        throw std::invalid_argument("LatentDynamics: action bound " + std::to_string(i) +
                                    " has high <= low (" + std::to_string(l[i]) + ", " +
                                    std::to_string(h[i]) + ")");
    low = l;
    high = h;
    low_t = to_tensor(l);
    high_t = to_tensor(h);
  }

  torch::Tensor norm_feats(const torch::Tensor& f) const { return (f - mean) / std; }
  /// raw actions [..., k*a] -> [-1, 1]
  torch::Tensor norm_acts(const torch::Tensor& a) const {
    auto shp = a.sizes().vec();
    auto r = a.reshape({-1, o.action_dim});
    auto n = 2.0 * (r - low_t) / (high_t - low_t) - 1.0;
    return n.reshape(shp);
  }

  /// History frames (raw) -> normalised [1, h, N, d], padded by repeating the oldest.
  torch::Tensor history_tensor(const std::vector<MatrixRowF>& hist) const {
    if (hist.empty()) throw std::invalid_argument("LatentDynamics: empty history");
    std::vector<MatrixRowF> frames;
    const int h = o.history;
    const int have = static_cast<int>(hist.size());
    for (int j = 0; j < h; ++j) {
      int idx = have - h + j;
      frames.push_back(hist[std::max(0, idx)]);
    }
    for (auto& f : frames) check(f, "history frame");
    return norm_feats(frames_tensor(frames, o.tokens, o.feature_dim)).unsqueeze(0);
  }

  void check(const MatrixRowF& f, const std::string& what) const {
    if (f.rows() != o.tokens || f.cols() != o.feature_dim)
      throw std::invalid_argument("LatentDynamics: " + what + " has shape " + shape(f) +
                                  ", the predictor was trained on " + std::to_string(o.tokens) +
                                  "x" + std::to_string(o.feature_dim) + " features");
  }

  /// frames [B, h, N, d] (normalised), past [B, h-1, ka] (normalised, may be empty),
  /// plan [B, H, ka] (normalised) -> final predicted features [B, N, d] (normalised).
  /// Autoregressive rollout of `plan` [B, H, k*a]; returns the features after the last chunk.
  /// `each` (optional) sees the features after every chunk i, [B, N, d].
  torch::Tensor roll(torch::Tensor frames, torch::Tensor past, const torch::Tensor& plan,
                     const std::function<void(int64_t, const torch::Tensor&)>& each = nullptr) const {
    const auto H = plan.size(1);
    auto acts = o.history > 1 ? torch::cat({past, plan.narrow(1, 0, 1)}, 1) : plan.narrow(1, 0, 1);
    torch::Tensor next;
    for (int64_t i = 0; i < H; ++i) {
      auto outp = net->forward(frames, acts);
      next = outp.select(1, outp.size(1) - 1);  // [B, N, d]
      if (each) each(i, next);
      if (i + 1 == H) break;
      if (o.history > 1) {
        frames = torch::cat({frames.narrow(1, 1, o.history - 1), next.unsqueeze(1)}, 1);
        acts = torch::cat({acts.narrow(1, 1, o.history - 1), plan.narrow(1, i + 1, 1)}, 1);
      } else {
        frames = next.unsqueeze(1);
        acts = plan.narrow(1, i + 1, 1);
      }
    }
    return next;
  }

  /// Per-candidate objective [B] of rolling `plan` out from `frames`: the MSE (normalised) of the
  /// final features to `g` [1, N, d], or with `w` (H weights) the weighted sum over every chunk.
  torch::Tensor roll_cost(const torch::Tensor& frames, const torch::Tensor& past, const torch::Tensor& plan,
                          const torch::Tensor& g, const std::vector<float>& w) const {
    const auto H = plan.size(1);
    if (!w.empty() && static_cast<int64_t>(w.size()) != H)
      throw std::invalid_argument("LatentDynamics: " + std::to_string(w.size()) + " objective weights for " +
                                  std::to_string(H) + " chunks");
    if (w.empty()) return (roll(frames, past, plan) - g).pow(2).mean({1, 2});
    torch::Tensor cost;
    roll(frames, past, plan, [&](int64_t i, const torch::Tensor& f) {
      if (w[static_cast<size_t>(i)] == 0.f) return;
      auto c = (f - g).pow(2).mean({1, 2}) * w[static_cast<size_t>(i)];
      cost = cost.defined() ? cost + c : c;
    });
    return cost.defined() ? cost : torch::zeros({plan.size(0)});
  }

  torch::Tensor zero_past(int64_t B) const {
    return torch::zeros({B, o.history - 1, o.frameskip * o.action_dim});
  }

  torch::Tensor plans_tensor(const float* data, int64_t B, int horizon) const {
    const int64_t ka = o.frameskip * o.action_dim;
    return torch::from_blob(const_cast<float*>(data), {B, horizon, ka}, torch::kFloat32);
  }

  std::string meta_json() const {
    nlohmann::json j;
    j["kind"] = kKind;
    j["format"] = kFormatVersion;
    j["tokens"] = o.tokens;
    j["feature_dim"] = o.feature_dim;
    j["action_dim"] = o.action_dim;
    j["frameskip"] = o.frameskip;
    j["history"] = o.history;
    j["embed_dim"] = o.embed_dim;
    j["layers"] = o.layers;
    j["heads"] = o.heads;
    j["mlp_dim"] = o.mlp_dim;
    j["encoder_hash"] = encoder_hash;
    return j.dump();
  }
};

LatentDynamics::LatentDynamics(const LatentDynamicsOptions& options, uint64_t seed)
    : impl_(std::make_unique<Impl>(options)) {
  impl_->net->init(seed);
}
LatentDynamics::~LatentDynamics() = default;
LatentDynamics::LatentDynamics(LatentDynamics&&) noexcept = default;
LatentDynamics& LatentDynamics::operator=(LatentDynamics&&) noexcept = default;

const LatentDynamicsOptions& LatentDynamics::options() const { return impl_->o; }
int LatentDynamics::parameter_count() const {
  int64_t n = 0;
  for (const auto& p : impl_->net->parameters()) n += p.numel();
  return static_cast<int>(n);
}
const std::string& LatentDynamics::encoder_hash() const { return impl_->encoder_hash; }
void LatentDynamics::set_encoder_hash(const std::string& hash) { impl_->encoder_hash = hash; }
const Eigen::VectorXf& LatentDynamics::action_low() const { return impl_->low; }
const Eigen::VectorXf& LatentDynamics::action_high() const { return impl_->high; }
void LatentDynamics::set_action_bounds(const Eigen::VectorXf& low, const Eigen::VectorXf& high) {
  impl_->set_bounds(low, high);
}
void LatentDynamics::set_feature_normalisation(const Eigen::VectorXf& mean, const Eigen::VectorXf& std) {
  if (mean.size() != impl_->o.feature_dim || std.size() != impl_->o.feature_dim)
    throw std::invalid_argument("LatentDynamics: normalisation needs feature_dim = " +
                                std::to_string(impl_->o.feature_dim) + " entries");
  impl_->mean = to_tensor(mean);
  impl_->std = to_tensor(std).clamp_min(1e-6);
}
void LatentDynamics::check_features(const MatrixRowF& f, const std::string& what) const {
  impl_->check(f, what);
}

void LatentDynamics::save(const fs::path& dir_or_file) const {
  fs::path file = dir_or_file;
  if (fs::is_directory(dir_or_file) || dir_or_file.extension() != ".pt") file = dir_or_file / kPredictorFile;
  if (file.has_parent_path()) fs::create_directories(file.parent_path());
  write_file_atomic_with(
      file,
      [&](const fs::path& tmp) {
        try {
          torch::serialize::OutputArchive ar;
          impl_->net->save(ar);
          ar.write("meta", c10::IValue(impl_->meta_json()));
          ar.write("feat_mean", impl_->mean);
          ar.write("feat_std", impl_->std);
          ar.write("act_low", impl_->low_t);
          ar.write("act_high", impl_->high_t);
          ar.save_to(tmp.string());
        } catch (const c10::Error& e) {
          throw std::runtime_error("LatentDynamics: cannot write " + tmp.string() + ": " + e.what_without_backtrace());
        }
      },
      AtomicWriteOptions{.force = true});
}

std::unique_ptr<LatentDynamics> LatentDynamics::load(const fs::path& dir_or_file) {
  fs::path file = fs::is_directory(dir_or_file) ? dir_or_file / kPredictorFile : dir_or_file;
  if (!fs::exists(file))
    throw std::runtime_error("LatentDynamics: no predictor file " + file.string() +
                             " (train one with `stamo train-predictor`)");
  torch::serialize::InputArchive ar;
  nlohmann::json j;
  try {
    ar.load_from(file.string());
    c10::IValue meta;
    if (!ar.try_read("meta", meta) || !meta.isString())
      throw std::runtime_error("LatentDynamics: " + file.string() + " is not a DINO-WM predictor (no metadata)");
    j = nlohmann::json::parse(meta.toStringRef());
  } catch (const c10::Error& e) {
    throw std::runtime_error("LatentDynamics: cannot read " + file.string() + ": " + e.what_without_backtrace());
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error("LatentDynamics: bad metadata in " + file.string() + ": " + e.what());
  }
  if (j.value("kind", "") != kKind)
    throw std::runtime_error("LatentDynamics: " + file.string() + " is not a DINO-WM predictor (kind '" +
                             j.value("kind", "") + "')");
  LatentDynamicsOptions o;
  o.tokens = j.at("tokens");
  o.feature_dim = j.at("feature_dim");
  o.action_dim = j.at("action_dim");
  o.frameskip = j.at("frameskip");
  o.history = j.at("history");
  o.embed_dim = j.at("embed_dim");
  o.layers = j.at("layers");
  o.heads = j.at("heads");
  o.mlp_dim = j.at("mlp_dim");
  auto p = std::make_unique<LatentDynamics>(o, 0);
  auto& im = *p->impl_;
  try {
    im.net->load(ar);
    torch::Tensor m, s, l, h;
    ar.read("feat_mean", m);
    ar.read("feat_std", s);
    ar.read("act_low", l);
    ar.read("act_high", h);
    im.mean = m;
    im.std = s;
    Eigen::VectorXf lo(o.action_dim), hi(o.action_dim);
    std::copy(l.data_ptr<float>(), l.data_ptr<float>() + o.action_dim, lo.data());
    std::copy(h.data_ptr<float>(), h.data_ptr<float>() + o.action_dim, hi.data());
    im.set_bounds(lo, hi);
  } catch (const c10::Error& e) {
    throw std::runtime_error("LatentDynamics: truncated or inconsistent " + file.string() + ": " +
                             e.what_without_backtrace());
  }
  im.encoder_hash = j.value("encoder_hash", "");
  im.net->eval();
  return p;
}

std::vector<MatrixRowF> LatentDynamics::predict(const std::vector<std::vector<MatrixRowF>>& histories,
                                                 const std::vector<MatrixRowF>& chunks) const {
  const auto& o = impl_->o;
  if (histories.size() != chunks.size())
    throw std::invalid_argument("LatentDynamics::predict: " + std::to_string(histories.size()) +
                                " histories but " + std::to_string(chunks.size()) + " chunks");
  if (histories.empty()) return {};
  c10::InferenceMode im;  // no autograd bookkeeping: less per-op dispatch on small batches
  const int64_t B = static_cast<int64_t>(histories.size());
  std::vector<torch::Tensor> hs;
  auto plan = torch::empty({B, 1, o.frameskip * o.action_dim});
  for (int64_t b = 0; b < B; ++b) {
    hs.push_back(impl_->history_tensor(histories[b]));
    const auto& c = chunks[b];
    if (c.rows() != o.frameskip || c.cols() != o.action_dim)
      throw std::invalid_argument("LatentDynamics::predict: chunk " + std::to_string(b) + " is " + shape(c) +
                                  ", expected " + std::to_string(o.frameskip) + "x" + std::to_string(o.action_dim));
    std::copy(c.data(), c.data() + c.size(), plan[b].data_ptr<float>());
  }
  auto next = impl_->roll(torch::cat(hs, 0), impl_->zero_past(B), impl_->norm_acts(plan));
  next = next * impl_->std + impl_->mean;
  std::vector<MatrixRowF> out;
  for (int64_t b = 0; b < B; ++b) out.push_back(to_matrix(next[b]));
  return out;
}

Eigen::VectorXf LatentDynamics::rollout_cost(const std::vector<MatrixRowF>& history, const Eigen::MatrixXf& plans,
                                              int horizon, const MatrixRowF& goal,
                                              const std::vector<float>& step_weights) const {
  const auto& o = impl_->o;
  const int64_t ka = o.frameskip * o.action_dim;
  if (horizon < 1 || plans.cols() != horizon * ka)
    throw std::invalid_argument("LatentDynamics::rollout_cost: plans have " + std::to_string(plans.cols()) +
                                " columns, expected horizon " + std::to_string(horizon) + " x " +
                                std::to_string(ka));
  impl_->check(goal, "goal");
  c10::InferenceMode im;  // no autograd bookkeeping: less per-op dispatch on small batches
  const int64_t B = plans.rows();
  // Eigen::MatrixXf is column-major: copy into a row-major buffer.
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm = plans;
  auto plan = impl_->norm_acts(impl_->plans_tensor(rm.data(), B, horizon));
  auto hist = impl_->history_tensor(history).expand({B, -1, -1, -1});
  auto g = impl_->norm_feats(frames_tensor({goal}, o.tokens, o.feature_dim));  // [1, N, d]
  auto cost = impl_->roll_cost(hist, impl_->zero_past(B), plan, g, step_weights).contiguous();
  Eigen::VectorXf out(B);
  std::copy(cost.data_ptr<float>(), cost.data_ptr<float>() + B, out.data());
  return out;
}

double LatentDynamics::rollout_cost_grad(const std::vector<MatrixRowF>& history, const Eigen::RowVectorXf& plan,
                                          int horizon, const MatrixRowF& goal, Eigen::RowVectorXf* grad,
                                          const std::vector<float>& step_weights) const {
  const auto& o = impl_->o;
  const int64_t ka = o.frameskip * o.action_dim;
  if (horizon < 1 || plan.size() != horizon * ka)
    throw std::invalid_argument("LatentDynamics::rollout_cost_grad: plan has " + std::to_string(plan.size()) +
                                " values, expected " + std::to_string(horizon * ka));
  impl_->check(goal, "goal");
  torch::AutoGradMode ag(true);
  auto raw = impl_->plans_tensor(plan.data(), 1, horizon).clone().set_requires_grad(true);
  torch::Tensor hist, g;
  {
    torch::NoGradGuard ng;
    hist = impl_->history_tensor(history);
    g = impl_->norm_feats(frames_tensor({goal}, o.tokens, o.feature_dim));
  }
  auto cost = impl_->roll_cost(hist, impl_->zero_past(1), impl_->norm_acts(raw), g, step_weights).sum();
  if (grad) {
    auto gr = torch::autograd::grad({cost}, {raw})[0].contiguous();
    grad->resize(plan.size());
    std::copy(gr.data_ptr<float>(), gr.data_ptr<float>() + plan.size(), grad->data());
  }
  return cost.item<double>();
}

MatrixRowF LatentDynamics::rollout(const std::vector<MatrixRowF>& history, const Eigen::RowVectorXf& plan,
                                    int horizon) const {
  const auto& o = impl_->o;
  const int64_t ka = o.frameskip * o.action_dim;
  if (horizon < 1 || plan.size() != horizon * ka)
    throw std::invalid_argument("LatentDynamics::rollout: plan has " + std::to_string(plan.size()) +
                                " values, expected " + std::to_string(horizon * ka));
  c10::InferenceMode im;  // no autograd bookkeeping: less per-op dispatch on small batches
  auto p = impl_->norm_acts(impl_->plans_tensor(plan.data(), 1, horizon));
  auto fin = impl_->roll(impl_->history_tensor(history), impl_->zero_past(1), p);
  return to_matrix(fin[0] * impl_->std + impl_->mean);
}

double LatentDynamics::feature_mse(const MatrixRowF& a, const MatrixRowF& b) const {
  impl_->check(a, "features");
  impl_->check(b, "features");
  c10::InferenceMode im;  // no autograd bookkeeping: less per-op dispatch on small batches
  const auto& o = impl_->o;
  auto ta = impl_->norm_feats(frames_tensor({a}, o.tokens, o.feature_dim));
  auto tb = impl_->norm_feats(frames_tensor({b}, o.tokens, o.feature_dim));
  return (ta - tb).pow(2).mean().item<double>();
}

namespace {

/// All episodes' frames in one normalised tensor plus offsets and normalised actions.
struct Packed {
  torch::Tensor feats;  // [total, N, d] normalised
  torch::Tensor acts;   // [total, a] normalised
  std::vector<int64_t> offset, length;
};

Packed pack(const LatentDynamics::Impl& im, const std::vector<FeatureEpisode>& eps) {
  const auto& o = im.o;
  Packed p;
  int64_t total = 0;
  for (size_t e = 0; e < eps.size(); ++e) {
    const auto& ep = eps[e];
    if (ep.actions.rows() != static_cast<int>(ep.features.size()) || ep.actions.cols() != o.action_dim)
      throw std::invalid_argument("predictor data: episode " + std::to_string(e) + " has " +
                                  std::to_string(ep.features.size()) + " frames and actions " +
                                  shape(ep.actions) + " (action_dim " + std::to_string(o.action_dim) + ")");
    for (const auto& f : ep.features) im.check(f, "episode " + std::to_string(e) + " frame");
    p.offset.push_back(total);
    p.length.push_back(static_cast<int64_t>(ep.features.size()));
    total += static_cast<int64_t>(ep.features.size());
  }
  p.feats = torch::empty({total, o.tokens, o.feature_dim});
  p.acts = torch::empty({total, o.action_dim});
  const size_t fsz = static_cast<size_t>(o.tokens) * o.feature_dim;
  for (size_t e = 0; e < eps.size(); ++e) {
    float* fp = p.feats.data_ptr<float>() + p.offset[e] * fsz;
    for (size_t t = 0; t < eps[e].features.size(); ++t)
      std::copy(eps[e].features[t].data(), eps[e].features[t].data() + fsz, fp + t * fsz);
    std::copy(eps[e].actions.data(), eps[e].actions.data() + eps[e].actions.size(),
              p.acts.data_ptr<float>() + p.offset[e] * o.action_dim);
  }
  return p;
}

}  // namespace

void set_predictor_threads(int threads) {
  if (threads < 1) throw std::invalid_argument("set_predictor_threads: threads must be >= 1, got " + std::to_string(threads));
  at::set_num_threads(threads);
}

void PredictorTrainOptions::validate() const {
  const auto fail = [](const std::string& m) { return std::invalid_argument("PredictorTrainOptions: " + m); };
  if (steps < 1) throw fail("steps must be >= 1, got " + std::to_string(steps));
  if (batch < 1) throw fail("batch must be >= 1, got " + std::to_string(batch));
  if (!(lr > 0) || !std::isfinite(lr)) throw fail("lr must be finite and > 0, got " + std::to_string(lr));
  if (!(weight_decay >= 0) || !std::isfinite(weight_decay))
    throw fail("weight_decay must be finite and >= 0, got " + std::to_string(weight_decay));
  if (threads < 0) throw fail("threads must be >= 0, got " + std::to_string(threads));
}

double train_predictor(LatentDynamics& predictor, const std::vector<FeatureEpisode>& train,
                       const PredictorTrainOptions& options, const TrainProgress& progress) {
  options.validate();
  auto& im = *predictor.impl_;
  const auto& o = im.o;
  if (options.threads > 0) at::set_num_threads(options.threads);
  // Feature normalisation from the training frames (per channel).
  Packed p = pack(im, train);
  if (p.feats.size(0) == 0) throw std::invalid_argument("train_predictor: no training frames");
  {
    torch::NoGradGuard ng;
    auto flat = p.feats.view({-1, o.feature_dim});
    im.mean = flat.mean(0);
    im.std = flat.std(0).clamp_min(1e-6);
    flat.sub_(im.mean).div_(im.std);  // in place: the packed frames can be large
  }
  p.acts = im.norm_acts(p.acts);
  // Windows: start t with t + history * k <= T - 1.
  const int h = o.history, k = o.frameskip;
  std::vector<int64_t> starts;
  for (size_t e = 0; e < p.offset.size(); ++e)
    for (int64_t t = 0; t + static_cast<int64_t>(h) * k <= p.length[e] - 1; ++t) starts.push_back(p.offset[e] + t);
  if (starts.empty())
    throw std::invalid_argument("train_predictor: no episode is longer than history x frameskip = " +
                                std::to_string(h * k) + " steps");
  std::mt19937_64 rng(options.seed);
  std::uniform_int_distribution<size_t> pick(0, starts.size() - 1);
  im.net->train();
  torch::optim::AdamW opt(im.net->parameters(),
                          torch::optim::AdamWOptions(options.lr).weight_decay(options.weight_decay));
  const int B = options.batch;
  auto frame_off = torch::arange(h).mul(k);                         // [h]
  auto act_off = torch::arange(h * k);                              // [h*k]
  auto target_off = torch::arange(1, h + 1).mul(k);                 // [h]
  double running = 0;
  const int warm = std::max(1, options.steps / 20);
  for (int step = 0; step < options.steps; ++step) {
    const double lr = step < warm ? options.lr * (step + 1) / warm
                                  : options.lr * 0.5 *
                                        (1 + std::cos(M_PI * (step - warm) / std::max(1, options.steps - warm)));
    for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
    auto s = torch::empty({B}, torch::kLong);
    for (int b = 0; b < B; ++b) s[b] = starts[pick(rng)];
    auto fi = (s.unsqueeze(1) + frame_off.unsqueeze(0)).reshape({-1});
    auto ai = (s.unsqueeze(1) + act_off.unsqueeze(0)).reshape({-1});
    auto ti = (s.unsqueeze(1) + target_off.unsqueeze(0)).reshape({-1});
    auto x = p.feats.index_select(0, fi).view({B, h, o.tokens, o.feature_dim});
    auto a = p.acts.index_select(0, ai).view({B, h, k * o.action_dim});
    auto y = p.feats.index_select(0, ti).view({B, h, o.tokens, o.feature_dim});
    auto loss = torch::mse_loss(im.net->forward(x, a), y);
    opt.zero_grad();
    loss.backward();
    torch::nn::utils::clip_grad_norm_(im.net->parameters(), 1.0);
    opt.step();
    const double l = loss.item<double>();
    running = step == 0 ? l : 0.98 * running + 0.02 * l;
    if (progress) progress(step + 1, options.steps, running);
  }
  im.net->eval();
  return running;
}

PredictorEval evaluate_predictor(const LatentDynamics& predictor, const std::vector<FeatureEpisode>& valid,
                                 int multi_steps, int stride) {
  if (multi_steps < 1 || stride < 1)
    throw std::invalid_argument("evaluate_predictor: multi_steps and stride must be >= 1 (got " +
                                std::to_string(multi_steps) + ", " + std::to_string(stride) + ")");
  const auto& im = *predictor.impl_;
  const auto& o = im.o;
  torch::NoGradGuard ng;
  Packed p = pack(im, valid);
  p.feats = im.norm_feats(p.feats);
  p.acts = im.norm_acts(p.acts);
  const int h = o.history, k = o.frameskip, ka = k * o.action_dim;
  PredictorEval ev;
  ev.multi_steps = multi_steps;
  double s1 = 0, c1 = 0, sm = 0, cm = 0;
  for (size_t e = 0; e < p.offset.size(); ++e) {
    const int64_t T = p.length[e], off = p.offset[e];
    std::vector<int> horizons{1};
    if (multi_steps != 1) horizons.push_back(multi_steps);
    for (int steps : horizons) {
      std::vector<int64_t> ts;
      // Frames before t are taken from the data (history > 1), so t starts at (h-1)*k.
      for (int64_t t = static_cast<int64_t>(h - 1) * k; t + static_cast<int64_t>(steps) * k <= T - 1; t += stride)
        ts.push_back(t);
      if (ts.empty()) continue;
      const int64_t B = static_cast<int64_t>(ts.size());
      auto tt = torch::tensor(ts, torch::kLong) + off;
      auto fi = (tt.unsqueeze(1) + torch::arange(-(h - 1), 1).mul(k).unsqueeze(0)).reshape({-1});
      auto frames = p.feats.index_select(0, fi).view({B, h, o.tokens, o.feature_dim});
      torch::Tensor past = torch::zeros({B, h - 1, ka});
      if (h > 1) {
        auto pi = (tt.unsqueeze(1) + torch::arange(-(h - 1) * k, 0).unsqueeze(0)).reshape({-1});
        past = p.acts.index_select(0, pi).view({B, h - 1, ka});
      }
      auto qi = (tt.unsqueeze(1) + torch::arange(0, steps * k).unsqueeze(0)).reshape({-1});
      auto plan = p.acts.index_select(0, qi).view({B, steps, ka});
      auto fin = im.roll(frames, past, plan);
      auto truth = p.feats.index_select(0, tt + steps * k);
      auto cur = p.feats.index_select(0, tt);
      const double err = (fin - truth).pow(2).mean({1, 2}).sum().item<double>();
      const double copy = (cur - truth).pow(2).mean({1, 2}).sum().item<double>();
      if (steps == 1) {
        s1 += err;
        c1 += copy;
        ev.one_step_samples += static_cast<int>(B);
      }
      if (steps == multi_steps) {
        sm += err;
        cm += copy;
        ev.multi_step_samples += static_cast<int>(B);
      }
    }
  }
  if (ev.one_step_samples == 0) throw std::invalid_argument("evaluate_predictor: no held-out episode is long enough");
  ev.one_step_mse = s1 / ev.one_step_samples;
  ev.one_step_copy_mse = c1 / ev.one_step_samples;
  if (ev.multi_step_samples > 0) {
    ev.multi_step_mse = sm / ev.multi_step_samples;
    ev.multi_step_copy_mse = cm / ev.multi_step_samples;
  }
  return ev;
}

}  // namespace stamo
