// `stamo train-encoder`: unsupervised training of the built-in StaMo encoder
// from the static frames of an HDF5 dataset.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "cli_util.h"
#include "commands.h"
#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/latent/encoder_training.h"

namespace stamo::cli {

namespace {

struct TrainArgs {
  std::vector<std::string> data;
  std::string out, obs_key, background = "dataset";
  std::string compressor{to_string(StamoEncoderOptions{}.compressor)};
  int tokens = 2, dim = 32, steps = 7000, batch = 32, threads = 2, checkpoint_every = 500;
  int max_episodes = 0, decoder_grid = 32;
  uint64_t seed = 0;
  double lr = 1e-3, freeze_at = 0.6;
  float fg_weight = 10.f;
  bool resume = false, decoder_canvas = false, force = false;
};

/// The command that reproduces this run (every effective option spelled out).
std::string command_line(const TrainArgs& a) {
  std::ostringstream s;
  s << "stamo train-encoder --data";
  for (const auto& d : a.data) s << " " << d;
  s << " --tokens " << a.tokens << " --dim " << a.dim << " --steps "
    << a.steps << " --seed " << a.seed << " --out " << a.out << " --batch " << a.batch << " --lr " << a.lr
    << " --threads " << a.threads << " --compressor " << a.compressor << " --fg-weight " << a.fg_weight
    << " --freeze-at " << a.freeze_at << " --checkpoint-every " << a.checkpoint_every << " --decoder-grid " << a.decoder_grid;
  if (a.max_episodes > 0) s << " --max-episodes " << a.max_episodes;
  if (!a.obs_key.empty()) s << " --obs-key " << a.obs_key;
  if (a.background != "dataset") s << " --background " << a.background;
  if (a.decoder_canvas) s << " --decoder-canvas";
  return s.str();
}

void run(const TrainArgs& a, const GlobalOptions& g) {
  for (const auto& d : a.data) require_file(d, "dataset");
  if (a.tokens < 1) throw UsageError("--tokens must be >= 1 (got " + std::to_string(a.tokens) + ")");
  if (a.dim < 1) throw UsageError("--dim must be >= 1 (got " + std::to_string(a.dim) + ")");
  if (a.steps < 1) throw UsageError("--steps must be >= 1 (got " + std::to_string(a.steps) + ")");
  if (a.batch < 1) throw UsageError("--batch must be >= 1 (got " + std::to_string(a.batch) + ")");
  if (!(a.lr > 0)) throw UsageError("--lr must be > 0");
  if (a.decoder_grid < 4 || a.decoder_grid > 128)
    throw UsageError("--decoder-grid must be in [4, 128] (got " + std::to_string(a.decoder_grid) + ")");
  StamoCompressor compressor{};
  try {
    compressor = parse_stamo_compressor(a.compressor);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--compressor: ") + e.what());
  }
  const std::filesystem::path out(a.out);
  // A folder with a manifest is a bundle: its encoder is replaced in one all-or-nothing change
  // (docs/bundle-format.md), the parts trained for the old encoder are dropped from it.
  const bool bundle = std::filesystem::exists(out / kManifestFileName);
  if (bundle && !a.force)
    throw UsageError("'" + a.out + "' is a model bundle (" + kManifestFileName +
                     "): use --force to replace its encoder (the parts trained for the old one are dropped)");
  check_outputs({out / kStamoEncoderFile, out / "background.png", out / "train_encoder.json"}, a.force);
  if (!a.resume) check_outputs({out / "checkpoint.pt"}, a.force);
  std::vector<std::unique_ptr<data::Dataset>> sets;
  for (const auto& d : a.data) {
    try {
      sets.push_back(std::make_unique<data::Dataset>(d, a.obs_key));
    } catch (const std::runtime_error& e) {
      throw UsageError(e.what());
    }
    if (sets.back()->train_indices().empty()) throw UsageError("dataset '" + d + "' has no train episodes");
  }

  EncoderTrainingOptions o;
  o.model.tokens = a.tokens;
  o.model.dim = a.dim;
  o.model.compressor = compressor;
  o.model.decoder_grid = a.decoder_grid;
  o.model.decoder_canvas = a.decoder_canvas;
  o.steps = a.steps;
  o.batch = a.batch;
  o.lr = a.lr;
  o.seed = a.seed;
  o.threads = a.threads;
  o.fg_weight = a.fg_weight;
  o.freeze_backbone_at = a.freeze_at;
  o.checkpoint_every = a.checkpoint_every;

  // static frames only: every image of the train episodes (shuffled by the sampler)
  std::vector<cv::Mat> frames;
  std::vector<int> groups;  // one background per dataset (or per episode)
  int group = 0;
  size_t train_episodes = 0;
  std::string envs;
  for (size_t k = 0; k < sets.size(); ++k) {
    std::vector<int> eps = sets[k]->train_indices();
    if (a.max_episodes > 0 && static_cast<int>(eps.size()) > a.max_episodes) eps.resize(size_t(a.max_episodes));
    train_episodes += eps.size();
    envs += (k ? "," : "") + sets[k]->meta().env;
    ProgressBar bar("loading " + a.data[k], static_cast<long>(eps.size()));
    for (size_t i = 0; i < eps.size(); ++i) {
      auto ep = sets[k]->episode(eps[i]);
      for (auto& im : ep.images) {
        frames.push_back(std::move(im));
        groups.push_back(a.background == "episode" ? group : static_cast<int>(k));
      }
      ++group;
      bar.update(static_cast<long>(i + 1));
    }
    bar.finish(std::to_string(frames.size()) + " frames so far");
  }
  std::filesystem::create_directories(out);
  const std::string cmd = command_line(a);
  write_text_atomic(out / "train_encoder_command.txt", cmd + "\n", true);  // describes this run, resumed or not
  const auto ckpt = out / "checkpoint.pt";

  ProgressBar bar("train-encoder", a.steps);
  std::vector<std::pair<int, float>> curve;
  auto res = train_stamo_encoder(frames, o, ckpt, a.resume, [&](const TrainingProgress& p) {
    if (p.step % 10 == 0 || p.step == p.steps) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "loss %.5f (ema %.5f) lr %.2e%s", p.loss, p.loss_ema, p.lr,
                    p.backbone_frozen ? " backbone frozen" : "");
      bar.update(p.step, buf);
    }
    if (p.step % 100 == 0 || p.step == p.steps) curve.emplace_back(p.step, p.loss_ema);
  }, groups);
  char fin[64];
  std::snprintf(fin, sizeof fin, "loss ema %.5f", res.final_loss_ema);
  bar.finish(fin);

  const EncoderInfo info = res.encoder.info();
  std::string encoder_file = kStamoEncoderFile;
  std::vector<std::string> dropped;
  if (bundle) {
    BundleUpdate up(out);
    encoder_file = up.stage(kStamoEncoderFile, [&](const std::filesystem::path& p) { res.encoder.save(p); }).name;
    up.commit([&](Manifest& m) {
      set_encoder(out, m, info, encoder_file);
      dropped.clear();
      for (auto it = m.parts.begin(); it != m.parts.end();) {
        if (!it->second.encoder_hash.empty() && it->second.encoder_hash != m.encoder.id) {
          dropped.push_back(it->first);
          it = m.parts.erase(it);
        } else {
          ++it;
        }
      }
    });
  } else {
    AtomicWriteOptions wo;
    wo.force = a.force;
    write_file_atomic_with(out / kStamoEncoderFile, [&](const std::filesystem::path& p) { res.encoder.save(p); }, wo);
  }
  write_rgb(out / "background.png", res.background, a.force);
  if (a.background == "dataset")
    for (size_t k = 1; k < res.backgrounds.size(); ++k)
      write_rgb(out / ("background_" + std::to_string(k) + ".png"), res.backgrounds[k], true);
  std::filesystem::remove(ckpt);
  nlohmann::json j = {
      {"command", cmd},
      {"dataset", a.data},
      {"env", envs},
      {"frames", frames.size()},
      {"train_episodes", train_episodes},
      {"encoder", {{"kind", info.kind}, {"tokens", info.tokens}, {"dim", info.dim}, {"hash", info.hash},
                   {"compressor", a.compressor}, {"file", encoder_file}}},
      {"dropped_parts", dropped},
      {"steps", a.steps},
      {"resumed_from", res.resumed_from},
      {"seconds_this_run", res.seconds},
      {"threads", a.threads},
      {"first_loss_ema", res.first_loss_ema},
      {"final_loss_ema", res.final_loss_ema},
      {"loss_curve", curve},
  };
  write_text_atomic(out / "train_encoder.json", j.dump(2) + "\n", a.force);
  if (g.json) {
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("trained %dx%d encoder on %zu frames (%d steps, %.0f s this run): loss ema %.5f -> %.5f\n",
                info.tokens, info.dim, frames.size(), a.steps, res.seconds, res.first_loss_ema, res.final_loss_ema);
    std::printf("wrote %s (hash %s), background.png, train_encoder.json\n", (out / encoder_file).c_str(),
                info.hash.c_str());
    if (bundle) {
      std::string names;
      for (const auto& d : dropped) names += (names.empty() ? "" : ", ") + d;
      std::printf("bundle %s: manifest updated to the new encoder%s%s\n", a.out.c_str(),
                  dropped.empty() ? "" : "; dropped the parts trained for the old one: ", names.c_str());
    }
  }
}

}  // namespace

void add_train_encoder_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<TrainArgs>();
  CLI::App* cmd = app.add_subcommand(
      "train-encoder", "Train the built-in StaMo encoder (unsupervised, static frames) into a bundle folder");
  cmd->add_option("--data", a->data,
                  "HDF5 dataset(s) (their train episodes are used; several: one encoder for all scenes)")
      ->required()
      ->expected(1, 16);
  cmd->add_option("--out", a->out, "Output bundle folder (gets encoder.pt)")->required();
  cmd->add_option("--tokens", a->tokens, "T: number of latent tokens")->capture_default_str();
  cmd->add_option("--dim", a->dim, "D: floats per token")->capture_default_str();
  cmd->add_option("--steps", a->steps, "Optimiser steps")->capture_default_str();
  cmd->add_option("--seed", a->seed, "Seed of the initial weights and batch sampling")->capture_default_str();
  cmd->add_option("--batch", a->batch, "Batch size")->capture_default_str();
  cmd->add_option("--lr", a->lr, "Peak learning rate of the one-cycle schedule (Adam)")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Torch threads")->capture_default_str();
  cmd->add_option("--compressor", a->compressor, "attention | linear")->capture_default_str();
  cmd->add_option("--fg-weight", a->fg_weight, "Loss weight of pixels that differ from the background")
      ->capture_default_str();
  cmd->add_option("--background", a->background,
                  "Static background of the foreground weighting: the per-pixel median of each dataset's "
                  "frames (dataset), or of each episode's (episode: for visual variation, where table colour, "
                  "light and distractors change from episode to episode)")
      ->check(CLI::IsMember({"dataset", "episode"}))
      ->capture_default_str();
  cmd->add_option("--freeze-at", a->freeze_at, "Freeze the backbone from this fraction of the steps on (1 = never)")
      ->capture_default_str();
  cmd->add_option("--checkpoint-every", a->checkpoint_every, "Steps between checkpoints (DIR/checkpoint.pt)")
      ->capture_default_str();
  cmd->add_option("--decoder-grid", a->decoder_grid, "Side of the grid the latent is tiled over in the training decoder")
      ->capture_default_str();
  cmd->add_flag("--decoder-canvas", a->decoder_canvas,
                "The training decoder adds a learned full-resolution image (initialised to the median "
                "background) to its grid output: static detail need not pass through the coarse grid");
  cmd->add_option("--max-episodes", a->max_episodes, "Use at most this many train episodes (0 = all)");
  cmd->add_option("--obs-key", a->obs_key, "Image key under obs/ (default: the dataset's camera)");
  cmd->add_flag("--resume", a->resume, "Continue from DIR/checkpoint.pt if it exists (same options)");
  cmd->add_flag("--force", a->force,
                "Replace existing outputs; on a bundle, replace its encoder (parts trained for the old one are "
                "dropped from the manifest)");
  cmd->callback([a, &g] { run(*a, g); });
}

}  // namespace stamo::cli
