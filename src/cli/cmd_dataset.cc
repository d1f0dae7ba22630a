// `stamo dataset info FILE` and `stamo dataset sheet FILE --out sheet.png`.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_util.h"
#include "commands.h"
#include "stamo/data/contact_sheet.h"
#include "stamo/data/dataset.h"

namespace stamo::cli {

namespace {

/// Opens a dataset; every problem with the file is bad input (exit 2).
data::Dataset open_dataset(const std::string& file, const std::string& obs_key, const std::string& flip) {
  const data::ImageFlip f = flip == "none"       ? data::ImageFlip::kNone
                            : flip == "vertical" ? data::ImageFlip::kVertical
                                                 : data::ImageFlip::kAuto;
  try {
    return data::Dataset(file, obs_key, {}, f);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
}

std::vector<float> vec(const Eigen::VectorXf& v) { return {v.data(), v.data() + v.size()}; }

nlohmann::json info_json(const data::Dataset& ds, const data::DatasetSummary& s) {
  const data::DatasetMeta& m = ds.meta();
  nlohmann::json extra = nlohmann::json::object();
  if (!m.extra_json.empty()) extra = nlohmann::json::parse(m.extra_json, nullptr, false);
  return {
      {"file", ds.path().string()},
      {"env", m.env},
      {"episodes", s.episodes},
      {"total_steps", s.total_steps},
      {"length",
       {{"min", s.min_length},
        {"mean", s.episodes ? static_cast<double>(s.total_steps) / s.episodes : 0.0},
        {"max", s.max_length}}},
      {"obs_keys", s.obs_keys},
      {"obs_key", ds.obs_key()},
      {"camera", m.camera},
      {"images_flipped", ds.images_flipped()},
      {"image_orientation", ds.image_orientation()},
      {"image", {{"width", m.width}, {"height", m.height}, {"channels", 3}, {"dtype", "uint8"}}},
      {"actions",
       {{"dim", s.action_mean.size()},
        {"meaning", m.action_meaning},
        {"low", vec(m.action_low)},
        {"high", vec(m.action_high)},
        {"mean", vec(s.action_mean)},
        {"std", vec(s.action_std)},
        {"min", vec(s.action_min)},
        {"max", vec(s.action_max)}}},
      {"states", {{"dim", s.state_dim}, {"names", m.state_names}}},
      {"split", {{"train", s.train_episodes}, {"valid", s.valid_episodes}}},
      {"meta",
       {{"policy", m.policy},
        {"seed", m.seed},
        {"control_hz", m.control_hz},
        {"extra", extra.is_discarded() ? nlohmann::json(m.extra_json) : extra}}},
  };
}

std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

void print_info(const data::Dataset& ds, const data::DatasetSummary& s) {
  const data::DatasetMeta& m = ds.meta();
  std::printf("file       %s\n", ds.path().c_str());
  std::printf("env        %s\n", m.env.empty() ? "(unknown)" : m.env.c_str());
  std::printf("policy     %s   seed %llu   control %.3g Hz\n",
              m.policy.empty() ? "(unknown)" : m.policy.c_str(),
              static_cast<unsigned long long>(m.seed), m.control_hz);
  std::printf("episodes   %d (train %d / valid %d), %d steps, length min/mean/max %d / %.1f / %d\n",
              s.episodes, s.train_episodes, s.valid_episodes, s.total_steps, s.min_length,
              s.episodes ? static_cast<double>(s.total_steps) / s.episodes : 0.0, s.max_length);
  std::printf("obs keys   %s (images from %s)\n", join(s.obs_keys).c_str(), ds.obs_key().c_str());
  std::printf("images     %dx%dx3 uint8, camera %s, %s\n", m.width, m.height, m.camera.c_str(),
              ds.image_orientation().c_str());
  std::printf("states     %d-D %s\n", s.state_dim, join(m.state_names, " ").c_str());
  std::printf("actions    %d-D\n", static_cast<int>(s.action_mean.size()));
  std::printf("  %3s %-16s %9s %9s %9s %9s %9s %9s\n", "dim", "meaning", "low", "high", "mean", "std",
              "min", "max");
  for (Eigen::Index j = 0; j < s.action_mean.size(); ++j) {
    const auto u = static_cast<size_t>(j);
    const std::string meaning = u < m.action_meaning.size() ? m.action_meaning[u] : "";
    auto bound = [](const Eigen::VectorXf& b, Eigen::Index k) {
      char buf[32];
      if (k < b.size())
        std::snprintf(buf, sizeof buf, "%9.4g", static_cast<double>(b(k)));
      else
        std::snprintf(buf, sizeof buf, "%9s", "-");
      return std::string(buf);
    };
    std::printf("  %3ld %-16s %s %s %9.4g %9.4g %9.4g %9.4g\n", static_cast<long>(j),
                meaning.c_str(), bound(m.action_low, j).c_str(), bound(m.action_high, j).c_str(),
                static_cast<double>(s.action_mean(j)), static_cast<double>(s.action_std(j)),
                static_cast<double>(s.action_min(j)), static_cast<double>(s.action_max(j)));
  }
  if (!m.extra_json.empty()) std::printf("extra      %s\n", m.extra_json.c_str());
}

}  // namespace

void add_dataset_command(CLI::App& app, GlobalOptions& g) {
  CLI::App* cmd = app.add_subcommand("dataset", "Inspect HDF5 trajectory datasets (robomimic/LIBERO layout)");
  cmd->require_subcommand(1);

  struct InfoArgs {
    std::string file, obs_key, flip = "auto";
    bool check = false;
  };
  auto info = std::make_shared<InfoArgs>();
  CLI::App* icmd = cmd->add_subcommand(
      "info", "Episodes, lengths, keys, image shape, action statistics, split sizes, metadata");
  icmd->add_option("file", info->file, "HDF5 dataset")->required();
  icmd->add_option("--obs-key", info->obs_key,
                   "Image key under obs/ (or a camera name; default <camera>_image or the first "
                   "*_image / *_rgb key)");
  icmd->add_option("--flip", info->flip,
                   "Image orientation: auto (default: LIBERO files, stored upside down, are flipped upright), "
                   "none (as stored), vertical")
      ->check(CLI::IsMember({"auto", "none", "vertical"}));
  icmd->add_flag("--check", info->check,
                 "Also read every episode (images included) once: a damaged file is an error here, not later");
  icmd->callback([info, &g] {
    const data::Dataset ds = open_dataset(info->file, info->obs_key, info->flip);
    data::DatasetSummary s;
    try {
      if (info->check)
        for (int i = 0; i < ds.num_episodes(); ++i) (void)ds.episode(i);
      s = ds.summary();
    } catch (const std::runtime_error& e) {
      throw UsageError(e.what());
    }
    if (g.json)
      std::printf("%s\n", info_json(ds, s).dump(2).c_str());
    else
      print_info(ds, s);
  });

  struct SheetArgs {
    std::string file, obs_key, out, flip = "auto";
    data::ContactSheetOptions options;
    bool force = false;
  };
  auto sheet = std::make_shared<SheetArgs>();
  CLI::App* scmd = cmd->add_subcommand(
      "sheet", "Contact sheet PNG: rows = episodes (spread over the file), columns = evenly spaced frames");
  scmd->add_option("file", sheet->file, "HDF5 dataset")->required();
  scmd->add_option("--out,-o", sheet->out, "Output image (.png or .jpg)")->required();
  add_force_flag(scmd, sheet->force);
  scmd->add_option("--episodes", sheet->options.episodes, "Rows")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  scmd->add_option("--frames", sheet->options.frames, "Columns")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  scmd->add_option("--cell", sheet->options.cell, "Size of one frame on the sheet [px]")
      ->capture_default_str()
      ->check(CLI::Range(8, 1024));
  scmd->add_flag("!--no-labels", sheet->options.labels, "Omit episode and step labels");
  scmd->add_option("--obs-key", sheet->obs_key, "Image key under obs/ (or a camera name)");
  scmd->add_option("--flip", sheet->flip,
                   "Image orientation: auto (default: LIBERO files, stored upside down, are flipped upright), "
                   "none (as stored), vertical")
      ->check(CLI::IsMember({"auto", "none", "vertical"}));
  scmd->callback([sheet, &g] {
    check_outputs({sheet->out}, sheet->force);
    const data::Dataset ds = open_dataset(sheet->file, sheet->obs_key, sheet->flip);
    cv::Mat img;
    try {
      img = data::contact_sheet(ds, sheet->options);
    } catch (const std::runtime_error& e) {
      throw UsageError(e.what());
    }
    write_rgb(sheet->out, img, sheet->force);
    const int rows = std::min(sheet->options.episodes, ds.num_episodes());
    if (g.json) {
      const nlohmann::json j = {{"out", sheet->out},     {"width", img.cols},
                                {"height", img.rows},    {"episodes", rows},
                                {"frames", sheet->options.frames}, {"obs_key", ds.obs_key()}};
      std::printf("%s\n", j.dump(2).c_str());
    } else {
      std::printf("wrote %s (%dx%d, %d episodes x %d frames of %s)\n", sheet->out.c_str(), img.cols,
                  img.rows, rows, sheet->options.frames, ds.obs_key().c_str());
    }
  });
}

}  // namespace stamo::cli
