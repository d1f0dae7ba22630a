// `stamo encoder-report`: reconstruction quality and linear state / motion
// readouts of the built-in encoder on held-out episodes, side by side with
// the dense backbone features and 8x8 pooled pixels.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_util.h"
#include "commands.h"
#include "stamo/data/dataset.h"
#include "stamo/latent/encoder_report.h"

namespace stamo::cli {

namespace {

struct ReportArgs {
  std::string model, data, out, obs_key, states, background = "dataset";
  int max_train = 200, max_valid = 40;
  uint64_t seed = 0;
  bool force = false;
};

nlohmann::json readout_json(const Readout& r) {
  nlohmann::json per = nlohmann::json::object();
  for (size_t i = 0; i < r.names.size() && i < r.r2.size(); ++i) per[r.names[i]] = r.r2[i];
  return {{"mean_r2", r.mean_r2}, {"min_r2", r.min_r2},         {"r2", per},
          {"lambda", r.lambda},   {"feature_dim", r.feature_dim}, {"train_samples", r.train_samples},
          {"valid_samples", r.valid_samples}};
}

nlohmann::json report_json(const EncoderReport& r) {
  nlohmann::json rd = nlohmann::json::object();
  for (const auto& f : r.readouts) {
    nlohmann::json m = nlohmann::json::object();
    for (const auto& [k, v] : f.motion) m["k" + std::to_string(k)] = readout_json(v);
    rd[f.features] = {{"description", f.description}, {"state", readout_json(f.state)}, {"motion", m}};
  }
  return {{"dataset", r.dataset},
          {"env", r.env},
          {"encoder", {{"hash", r.encoder_hash}, {"tokens", r.tokens}, {"dim", r.dim}}},
          {"train_episodes", r.train_episodes},
          {"valid_episodes", r.valid_episodes},
          {"valid_frames", r.valid_frames},
          {"reconstruction", {{"psnr_db", r.psnr}, {"ssim", r.ssim}, {"fg_psnr_db", r.fg_psnr},
                              {"fg_fraction", r.fg_fraction}, {"background", std::string(to_string(r.background))}}},
          {"readouts", rd},
          {"seconds", r.seconds}};
}

void print_report(const EncoderReport& r) {
  std::printf("encoder %dx%d (hash %s) on %s (env %s)\n", r.tokens, r.dim, r.encoder_hash.c_str(), r.dataset.c_str(),
              r.env.c_str());
  std::printf("held-out: %d episodes, %d frames; ridge fitted on %d train episodes\n", r.valid_episodes,
              r.valid_frames, r.train_episodes);
  std::printf("reconstruction  PSNR %.2f dB   SSIM %.3f   foreground PSNR %.2f dB (%.1f%% of pixels, %s background)\n",
              r.psnr, r.ssim, r.fg_psnr, 100 * r.fg_fraction, r.background == ForegroundBackground::kEpisode ? "per-episode" : "dataset");
  std::vector<int> ks;
  if (!r.readouts.empty())
    for (const auto& [k, v] : r.readouts.front().motion) ks.push_back(k);
  std::printf("ridge R^2 on held-out episodes (mean / min over coordinates):\n");
  std::printf("  %-14s %6s  %-15s", "features", "dims", "state");
  for (int k : ks) std::printf(" motion k=%-6d", k);
  std::printf("\n");
  for (const auto& f : r.readouts) {
    std::printf("  %-14s %6d  %.4f / %.4f ", f.features.c_str(), f.state.feature_dim, f.state.mean_r2, f.state.min_r2);
    for (int k : ks) std::printf(" %.4f / %.4f", f.motion.at(k).mean_r2, f.motion.at(k).min_r2);
    std::printf("\n");
  }
  if (!r.readouts.empty()) {
    const auto& lat = r.readouts.front();
    std::printf("per coordinate (latent): ");
    for (size_t i = 0; i < lat.state.names.size(); ++i) {
      std::printf("%s state %.4f", lat.state.names[i].c_str(), lat.state.r2[i]);
      for (int k : ks) std::printf(" k%d %.4f", k, lat.motion.at(k).r2[i]);
      std::printf(i + 1 < lat.state.names.size() ? "; " : "\n");
    }
  }
  std::printf("(%.0f s)\n", r.seconds);
}

void run(const ReportArgs& a, const GlobalOptions& g) {
  require_file(a.data, "dataset");
  if (!std::filesystem::exists(a.model)) throw UsageError("model '" + a.model + "' does not exist");
  std::unique_ptr<StamoEncoder> enc;
  try {
    enc = StamoEncoder::load(a.model);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
  std::unique_ptr<data::Dataset> ds;
  try {
    ds = std::make_unique<data::Dataset>(a.data, a.obs_key);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
  EncoderReportOptions o;
  o.max_train_episodes = a.max_train;
  o.max_valid_episodes = a.max_valid;
  o.seed = a.seed;
  o.background = parse_foreground_background(a.background);
  if (!a.states.empty()) {
    std::stringstream ss(a.states);
    std::string s;
    while (std::getline(ss, s, ',')) o.state_names.push_back(s);
  }
  const EncoderReport r = encoder_report(*enc, *ds, o, [&](const std::string& s) {
    if (!g.json || g.verbosity > 0) std::fprintf(stderr, "encoder-report: %s\n", s.c_str());
  });
  const auto j = report_json(r);
  if (!a.out.empty()) write_text_atomic(a.out, j.dump(2) + "\n", a.force);
  if (g.json)
    std::printf("%s\n", j.dump(2).c_str());
  else
    print_report(r);
}

}  // namespace

void add_encoder_report_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<ReportArgs>();
  CLI::App* cmd = app.add_subcommand(
      "encoder-report",
      "PSNR/SSIM/foreground PSNR and ridge state/motion readouts of the encoder on held-out episodes");
  cmd->add_option("--model", a->model, "Bundle folder (or encoder.pt) with a stamo-builtin encoder")->required();
  cmd->add_option("--data", a->data, "HDF5 dataset with states (train episodes fit, held-out evaluate)")->required();
  cmd->add_option("--states", a->states, "Comma-separated state names to read out (default: positions *_x,*_y,*_z)");
  cmd->add_option("--max-train", a->max_train, "Train episodes used for the ridge fits")->capture_default_str();
  cmd->add_option("--max-valid", a->max_valid, "Held-out episodes evaluated")->capture_default_str();
  cmd->add_option("--seed", a->seed, "Seed of the background sample and the lambda split")->capture_default_str();
  cmd->add_option("--background", a->background,
                  "Empty scene for the foreground PSNR: dataset (one median of train frames) or episode (each "
                  "held-out episode's own median; use it with visual variation)")
      ->check(CLI::IsMember({"dataset", "episode"}))
      ->capture_default_str();
  cmd->add_option("--out", a->out, "Also write the JSON report to this file");
  add_force_flag(cmd, a->force);
  cmd->add_option("--obs-key", a->obs_key, "Image key under obs/");
  cmd->callback([a, &g] {
    check_outputs({a->out}, a->force);
    run(*a, g);
  });
}

}  // namespace stamo::cli
