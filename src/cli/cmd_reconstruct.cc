// `stamo reconstruct` and `stamo interpolate`: pictures from the built-in
// encoder's decoder (ground truth over reconstruction; a decoded latent
// interpolation strip).
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_util.h"
#include "commands.h"
#include "stamo/data/dataset.h"
#include "stamo/latent/image_metrics.h"
#include "stamo/latent/stamo_encoder.h"

namespace stamo::cli {

namespace {

/// Loads the built-in encoder of a bundle folder (or an encoder.pt); bad files are bad input.
std::unique_ptr<StamoEncoder> load_builtin_encoder(const std::string& model) {
  if (!std::filesystem::exists(model)) throw UsageError("model '" + model + "' does not exist");
  try {
    return StamoEncoder::load(model);
  } catch (const std::runtime_error& e) {
    throw UsageError(std::string(e.what()) + " (reconstruct/interpolate need a stamo-builtin encoder with its decoder)");
  }
}

/// Scales `img` by `scale` (nearest) and pads a caption band of `band` pixels below.
cv::Mat cell(const cv::Mat& img, int scale, int band, const std::string& caption) {
  cv::Mat big;
  cv::resize(img, big, cv::Size(img.cols * scale, img.rows * scale), 0, 0, cv::INTER_NEAREST);
  cv::Mat out(big.rows + band, big.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  big.copyTo(out(cv::Rect(0, 0, big.cols, big.rows)));
  if (band > 0 && !caption.empty())
    cv::putText(out, caption, cv::Point(3, big.rows + band - 5), cv::FONT_HERSHEY_SIMPLEX, 0.38,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return out;
}

cv::Mat hconcat_all(const std::vector<cv::Mat>& v) {
  cv::Mat out;
  cv::hconcat(v, out);
  return out;
}

struct ReconArgs {
  std::string model, data, out, obs_key;
  bool force = false;
  int count = 8;
};

void run_reconstruct(const ReconArgs& a, const GlobalOptions& g) {
  require_file(a.data, "dataset");
  if (a.count < 1 || a.count > 64) throw UsageError("--count must be in [1, 64] (got " + std::to_string(a.count) + ")");
  auto enc = load_builtin_encoder(a.model);
  std::unique_ptr<data::Dataset> ds;
  try {
    ds = std::make_unique<data::Dataset>(a.data, a.obs_key);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
  const auto& valid = ds->valid_indices();
  if (valid.empty()) throw UsageError("dataset '" + a.data + "' has no held-out episodes");
  const int s = enc->options().image_size;
  std::vector<cv::Mat> gt;
  nlohmann::json frames = nlohmann::json::array();
  for (int i = 0; i < a.count; ++i) {
    // spread over the held-out episodes and over time within them
    const int e = valid[size_t(i) * valid.size() / size_t(a.count)];
    auto ep = ds->episode(e);
    const int t = (ep.length() - 1) * ((i * 3) % a.count) / std::max(1, a.count - 1);
    cv::Mat im = ep.images[size_t(t)];
    if (im.cols != s || im.rows != s) cv::resize(im, im, cv::Size(s, s), 0, 0, cv::INTER_AREA);
    gt.push_back(im);
    frames.push_back({{"episode", ds->demo_names()[size_t(e)]}, {"t", t}});
  }
  const auto rec = enc->decode_batch(enc->encode_batch(gt));
  std::vector<cv::Mat> top, bottom;
  double mp = 0, ms = 0;
  for (size_t i = 0; i < gt.size(); ++i) {
    const double p = psnr(gt[i], rec[i]), q = ssim(gt[i], rec[i]);
    mp += p / double(gt.size());
    ms += q / double(gt.size());
    frames[i]["psnr"] = p;
    frames[i]["ssim"] = q;
    char cap[64];
    std::snprintf(cap, sizeof cap, "%.1fdB %.3f", p, q);
    top.push_back(cell(gt[i], 2, 0, ""));
    bottom.push_back(cell(rec[i], 2, 16, cap));
  }
  cv::Mat sheet;
  cv::vconcat(hconcat_all(top), hconcat_all(bottom), sheet);
  write_rgb(a.out, sheet, a.force);
  nlohmann::json j = {{"out", a.out},   {"model", a.model}, {"data", a.data},
                      {"mean_psnr", mp}, {"mean_ssim", ms}, {"frames", frames}};
  if (g.json)
    std::printf("%s\n", j.dump(2).c_str());
  else
    std::printf("wrote %s: %d held-out frames (top: ground truth, bottom: reconstruction), mean PSNR %.2f dB, "
                "SSIM %.3f\n", a.out.c_str(), a.count, mp, ms);
}

struct InterpArgs {
  std::string model, start, goal, out;
  bool force = false;
  int steps = 8;
};

void run_interpolate(const InterpArgs& a, const GlobalOptions& g) {
  if (a.steps < 1 || a.steps > 64) throw UsageError("--steps must be in [1, 64] (got " + std::to_string(a.steps) + ")");
  auto enc = load_builtin_encoder(a.model);
  const cv::Mat s = read_rgb(a.start), e = read_rgb(a.goal);
  const LatentState zs = enc->encode(s), ze = enc->encode(e);
  const auto path = interpolate(zs, ze, a.steps);
  const auto dec = enc->decode_batch(path);
  const int size = enc->options().image_size;
  auto fit = [&](const cv::Mat& m) {
    cv::Mat r = m;
    if (m.cols != size || m.rows != size) cv::resize(m, r, cv::Size(size, size), 0, 0, cv::INTER_AREA);
    return r;
  };
  std::vector<cv::Mat> row{cell(fit(s), 2, 16, "start")};
  for (size_t i = 0; i < dec.size(); ++i) {
    char cap[32];
    std::snprintf(cap, sizeof cap, "z %zu/%d", i, a.steps);
    row.push_back(cell(dec[i], 2, 16, cap));
  }
  row.push_back(cell(fit(e), 2, 16, "goal"));
  write_rgb(a.out, hconcat_all(row), a.force);
  const double dist = zs.distance(ze);
  if (g.json) {
    nlohmann::json j = {{"out", a.out}, {"steps", a.steps}, {"latent_distance", dist},
                        {"start_recon_psnr", psnr(fit(s), dec.front())}, {"goal_recon_psnr", psnr(fit(e), dec.back())}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("wrote %s: start, %d decoded latents (z0 .. z%d), goal; |zg - z0| = %.4f\n", a.out.c_str(),
                a.steps + 1, a.steps, dist);
  }
}

}  // namespace

void add_reconstruct_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<ReconArgs>();
  CLI::App* cmd = app.add_subcommand(
      "reconstruct", "Held-out frames over their reconstructions from the 2-token latent, PSNR/SSIM under each");
  cmd->add_option("--model", a->model, "Bundle folder (or encoder.pt) with a stamo-builtin encoder")->required();
  cmd->add_option("--data", a->data, "HDF5 dataset (held-out episodes are used)")->required();
  cmd->add_option("--out", a->out, "Output picture (.png)")->required();
  cmd->add_option("--count", a->count, "Number of frames")->capture_default_str();
  cmd->add_option("--obs-key", a->obs_key, "Image key under obs/");
  add_force_flag(cmd, a->force);
  cmd->callback([a, &g] {
    check_outputs({a->out}, a->force);
    run_reconstruct(*a, g);
  });
}

void add_interpolate_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<InterpArgs>();
  CLI::App* cmd = app.add_subcommand(
      "interpolate", "Decoded strip of the straight latent line from a start image to a goal image");
  cmd->add_option("--model", a->model, "Bundle folder (or encoder.pt) with a stamo-builtin encoder")->required();
  cmd->add_option("--start", a->start, "Start image")->required();
  cmd->add_option("--goal", a->goal, "Goal image")->required();
  cmd->add_option("--steps", a->steps, "Segments K (K+1 decoded latents, both endpoints included)")
      ->capture_default_str();
  cmd->add_option("--out", a->out, "Output picture (.png)")->required();
  add_force_flag(cmd, a->force);
  cmd->callback([a, &g] {
    check_outputs({a->out}, a->force);
    run_interpolate(*a, g);
  });
}

}  // namespace stamo::cli
