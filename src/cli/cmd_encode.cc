// `stamo encode IMAGE --model DIR`: prints the compact latent (T x D) of one image.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/stamo_encoder.h"
#include "stamo/latent/torchscript_encoder.h"
#include "stamo/common/timing.h"

namespace stamo::cli {
namespace {
namespace fs = std::filesystem;

struct EncodeArgs {
  std::string image, model, out;
  bool dense = false;
  bool force = false;
};

/// A bundle directory (manifest.json), a folder with a built-in encoder.pt
/// but no manifest, or a model file (X.pt with X.pt.json: TorchScript; else
/// built-in). Unreadable or mismatched models are bad input.
std::unique_ptr<Encoder> open_encoder(const std::string& model) {
  const fs::path p(model);
  if (!fs::exists(p)) throw UsageError("model '" + model + "' does not exist");
  try {
    if (fs::is_directory(p)) {
      if (fs::exists(p / kManifestFileName)) return load_encoder(p);
      if (fs::exists(p / kStamoEncoderFile)) return load_stamo_encoder(p);
      throw UsageError("model '" + model + "' has neither " + kManifestFileName + " nor " +
                       kStamoEncoderFile);
    }
    if (fs::exists(p.string() + ".json")) return load_torchscript_encoder(p);
    return load_stamo_encoder(p);
  } catch (const UsageError&) {
    throw;
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
}

nlohmann::json matrix_json(const MatrixRowF& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < m.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(std::move(row));
  }
  return rows;
}

void run_encode(const EncodeArgs& a, const GlobalOptions& g) {
  const cv::Mat img = read_rgb(a.image);
  const auto enc = open_encoder(a.model);
  const EncoderInfo info = enc->info();
  if (a.dense && info.dense_tokens == 0)
    throw UsageError("model '" + a.model + "' has no dense features (--dense)");
  const auto t0 = std::chrono::steady_clock::now();
  const LatentState z = enc->encode(img);
  const double ms = ms_since(t0);
  if (!z.all_finite()) throw std::runtime_error("encoder returned non-finite values for '" + a.image + "'");
  nlohmann::json j = {
      {"image", a.image},
      {"image_size", {img.cols, img.rows}},
      {"model", a.model},
      {"encoder",
       {{"kind", info.kind},
        {"hash", info.hash},
        {"width", info.width},
        {"height", info.height},
        {"preprocessing", info.preprocessing}}},
      {"tokens", z.tokens()},
      {"dim", z.dim()},
      {"norm", z.norm()},
      {"encode_ms", ms},
      {"latent", matrix_json(z.matrix())}};
  if (a.dense) {
    const MatrixRowF f = enc->dense_features(img);
    j["dense"] = {{"tokens", f.rows()}, {"dim", f.cols()}, {"features", matrix_json(f)}};
  }
  if (!a.out.empty()) write_text_atomic(a.out, j.dump(2) + "\n", a.force);
  if (g.json) {
    std::printf("%s\n", j.dump().c_str());
    return;
  }
  std::printf("%s: latent %d x %d (encoder %s %s, %.2f ms%s)\n", a.image.c_str(), z.tokens(),
              z.dim(), info.kind.c_str(), info.hash.c_str(), ms,
              img.cols != info.width || img.rows != info.height ? ", resized" : "");
  for (int t = 0; t < z.tokens(); ++t) {
    std::printf("token %d:", t);
    for (int d = 0; d < z.dim(); ++d) std::printf(" %.6g", z.matrix()(t, d));
    std::printf("\n");
  }
  if (a.dense) std::printf("dense features: %d x %d (in --json / --out)\n",
                           static_cast<int>(info.dense_tokens), static_cast<int>(info.dense_dim));
  if (!a.out.empty()) std::printf("wrote %s\n", a.out.c_str());
}

}  // namespace

void add_encode_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<EncodeArgs>();
  auto* c = app.add_subcommand(
      "encode",
      "Print the compact latent (T x D) of one image. Images of another size than the "
      "encoder's input are resized.");
  c->add_option("IMAGE", a->image, "Image file (PNG/JPEG)")->required();
  c->add_option("--model", a->model,
                "Model bundle directory (manifest.json), a folder with a built-in encoder.pt, "
                "or a model file (X.pt with sidecar X.pt.json is TorchScript)")
      ->required();
  c->add_flag("--dense", a->dense, "Also output the dense patch features (N x d)");
  c->add_option("--out", a->out, "Also write the JSON result to this file (atomically)");
  add_force_flag(c, a->force);
  c->callback([a, &g] {
    check_outputs({a->out}, a->force);
    run_encode(*a, g);
  });
}

}  // namespace stamo::cli
