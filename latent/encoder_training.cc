#include "stamo/latent/encoder_training.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <numeric>
#include <random>
#include <stdexcept>

#include "stamo/common/atomic_file.h"
#include "stamo_net.h"
#include "stamo/common/timing.h"

namespace stamo {

namespace {

double one_cycle_lr(const EncoderTrainingOptions& o, int step) {
  const double lo = o.lr / 25.0, fin = lo / 1e4;
  const double warm = std::max(1.0, o.warmup_fraction * o.steps);
  if (step < warm) return lo + (o.lr - lo) * 0.5 * (1 - std::cos(M_PI * step / warm));
  const double t = std::min(1.0, (step - warm) / std::max(1.0, o.steps - warm));
  return fin + (o.lr - fin) * 0.5 * (1 + std::cos(M_PI * t));
}

std::string training_key(const EncoderTrainingOptions& o) {
  return options_to_json(o.model) + " steps=" + std::to_string(o.steps) + " batch=" + std::to_string(o.batch) +
         " seed=" + std::to_string(o.seed);
}

void set_backbone_frozen(StamoNet& net, bool frozen) {
  for (auto& p : net->backbone->parameters()) {
    p.set_requires_grad(!frozen);
    if (frozen) p.mutable_grad() = torch::Tensor();
  }
}

}  // namespace

void EncoderTrainingOptions::validate() const {
  auto bad = [](const std::string& what, auto v) {
    throw std::invalid_argument("train_stamo_encoder: " + what + " " + std::to_string(v));
  };
  if (steps < 1) bad("steps", steps);
  if (batch < 1) bad("batch", batch);
  if (!(lr > 0) || !std::isfinite(lr)) bad("lr", lr);
  if (!(warmup_fraction >= 0 && warmup_fraction <= 1)) bad("warmup_fraction (must be in [0, 1])", warmup_fraction);
  if (threads < 1) bad("threads", threads);
  if (!(fg_weight >= 0) || !std::isfinite(fg_weight)) bad("fg_weight (must be >= 0)", fg_weight);
  if (!(fg_threshold >= 0 && fg_threshold <= 1)) bad("fg_threshold (must be in [0, 1])", fg_threshold);
  if (!(freeze_backbone_at >= 0 && freeze_backbone_at <= 1)) bad("freeze_backbone_at (must be in [0, 1])", freeze_backbone_at);
  if (checkpoint_every < 0) bad("checkpoint_every (must be >= 0)", checkpoint_every);
  if (background_frames < 1) bad("background_frames", background_frames);
  model.validate();
}

TrainingResult train_stamo_encoder(const std::vector<cv::Mat>& frames, const EncoderTrainingOptions& o,
                                   const std::filesystem::path& checkpoint, bool resume,
                                   const std::function<void(const TrainingProgress&)>& progress,
                                   const std::vector<int>& groups) {
  if (frames.empty()) throw std::invalid_argument("train_stamo_encoder: no frames");
  o.validate();
  const auto t0 = std::chrono::steady_clock::now();
  at::set_num_threads(std::max(1, o.threads));
  const int s = o.model.image_size;

  TrainingResult res{StamoEncoder(o.model, o.seed), {}, {}, 0, 0, 0, 0, 0};
  StamoNet& net = res.encoder.impl().net;

  // Frames as one uint8 tensor [N,S,S,3] (validates and resizes).
  const int64_t n = static_cast<int64_t>(frames.size());
  auto data = torch::empty({n, s, s, 3}, torch::kUInt8);
  for (int64_t lo = 0; lo < n; lo += 256) {
    const int64_t hi = std::min(n, lo + 256);
    std::vector<cv::Mat> part(frames.begin() + lo, frames.begin() + hi);
    auto x = images_to_tensor(part, s).mul(255.0f).round().to(torch::kUInt8).permute({0, 2, 3, 1});
    data.narrow(0, lo, hi - lo).copy_(x);
  }
  if (!groups.empty() && groups.size() != frames.size())
    throw std::invalid_argument("train_stamo_encoder: " + std::to_string(groups.size()) + " group ids for " +
                                std::to_string(frames.size()) + " frames");
  const int ngroups = groups.empty() ? 1 : *std::max_element(groups.begin(), groups.end()) + 1;
  auto group_of = torch::zeros({n}, torch::kInt64);
  for (int64_t i = 0; i < n && !groups.empty(); ++i) {
    if (groups[size_t(i)] < 0) throw std::invalid_argument("train_stamo_encoder: negative group id");
    group_of[i] = groups[size_t(i)];
  }
  for (int gi = 0; gi < ngroups; ++gi) {
    // resized frames of this group (from the packed tensor), a spread sample for the median
    std::vector<cv::Mat> members;
    for (int64_t i = 0; i < n; ++i) {
      if (!groups.empty() && groups[size_t(i)] != gi) continue;
      cv::Mat m(s, s, CV_8UC3);
      std::memcpy(m.data, data[i].data_ptr<uint8_t>(), size_t(s) * s * 3);
      members.push_back(m);
    }
    if (members.empty()) throw std::invalid_argument("train_stamo_encoder: frame group " + std::to_string(gi) + " is empty");
    res.backgrounds.push_back(estimate_background(members, o.background_frames, o.seed + uint64_t(gi)));
  }
  res.background = res.backgrounds.front();
  auto bg = images_to_tensor(res.backgrounds, s);  // [G,3,S,S]
  if (o.model.decoder_canvas) {
    torch::NoGradGuard ng;
    net->decoder->canvas.copy_(bg.mean(0, true));  // start from the scene without its moving bodies
  }

  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(o.lr));
  int start = 0;
  float ema = 0;
  const int freeze_step = static_cast<int>(std::lround(o.freeze_backbone_at * o.steps));
  const std::string key = training_key(o);

  if (resume && !checkpoint.empty() && std::filesystem::exists(checkpoint)) {
    torch::serialize::InputArchive ar;
    try {
      ar.load_from(checkpoint.string());
    } catch (const std::exception& e) {
      throw std::runtime_error("train_stamo_encoder: cannot read checkpoint " + checkpoint.string());
    }
    c10::IValue k, st, em;
    ar.read("training_key", k);
    if (k.toStringRef() != key)
      throw std::invalid_argument("train_stamo_encoder: checkpoint " + checkpoint.string() +
                                  " was made with other options (" + k.toStringRef() + ") than now (" + key + ")");
    ar.read("step", st);
    ar.read("loss_ema", em);
    torch::serialize::InputArchive model_ar, opt_ar;
    ar.read("model", model_ar);
    ar.read("optimizer", opt_ar);
    net->load(model_ar);
    adam.load(opt_ar);
    start = static_cast<int>(st.toInt());
    ema = static_cast<float>(em.toDouble());
    res.first_loss_ema = ema;  // the loss where this run took over (the first run's is not stored)
    res.resumed_from = start;
  }

  auto save_checkpoint = [&](int step) {
    torch::serialize::OutputArchive ar, model_ar, opt_ar;
    net->save(model_ar);
    adam.save(opt_ar);
    ar.write("model", model_ar);
    ar.write("optimizer", opt_ar);
    ar.write("training_key", c10::IValue(key));
    ar.write("step", c10::IValue(static_cast<int64_t>(step)));
    ar.write("loss_ema", c10::IValue(static_cast<double>(ema)));
    AtomicWriteOptions replace;
    replace.force = true;  // the checkpoint of this run, replaced every checkpoint_every steps
    write_file_atomic_with(checkpoint, [&](const std::filesystem::path& tmp) { ar.save_to(tmp.string()); }, replace);
  };

  net->train();
  bool frozen = false;
  if (start >= freeze_step && o.freeze_backbone_at < 1.0) {
    set_backbone_frozen(net, true);
    frozen = true;
  }
  for (int step = start; step < o.steps; ++step) {
    if (!frozen && step >= freeze_step && o.freeze_backbone_at < 1.0) {
      set_backbone_frozen(net, true);
      frozen = true;
    }
    const double lr = one_cycle_lr(o, step);
    for (auto& g : adam.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);

    std::mt19937_64 rng(o.seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(step) + 1);
    std::uniform_int_distribution<int64_t> pick(0, n - 1);
    auto ix = torch::empty({o.batch}, torch::kInt64);
    for (int b = 0; b < o.batch; ++b) ix[b] = pick(rng);
    auto x = data.index_select(0, ix).permute({0, 3, 1, 2}).to(torch::kFloat32).div_(255.0f);
    auto w = 1.0f + (o.fg_weight - 1.0f) * (x - bg.index_select(0, group_of.index_select(0, ix))).abs().amax(1, true).gt(o.fg_threshold).to(torch::kFloat32);

    torch::Tensor feats;
    if (frozen) {
      torch::NoGradGuard ng;
      feats = net->backbone(x);
    } else {
      feats = net->backbone(x);
    }
    auto recon = net->decoder(net->compressor(feats));
    auto loss = (w * (recon - x).square()).mean();
    adam.zero_grad();
    loss.backward();
    adam.step();

    const float l = loss.item<float>();
    if (!std::isfinite(l))
      throw std::runtime_error("train_stamo_encoder: loss became " + std::to_string(l) + " at step " +
                               std::to_string(step + 1));
    ema = (step == 0 && start == 0) ? l : 0.98f * ema + 0.02f * l;
    if (step + 1 == std::min(o.steps, 50)) res.first_loss_ema = ema;
    if (progress) progress({step + 1, o.steps, l, ema, lr, frozen});
    if (!checkpoint.empty() && o.checkpoint_every > 0 && (step + 1) % o.checkpoint_every == 0 &&
        step + 1 < o.steps)
      save_checkpoint(step + 1);
  }
  if (!checkpoint.empty()) save_checkpoint(o.steps);
  set_backbone_frozen(net, false);
  net->eval();
  res.final_loss_ema = ema;
  res.steps_done = o.steps - start;
  res.seconds = seconds_since(t0);
  return res;
}

}  // namespace stamo
