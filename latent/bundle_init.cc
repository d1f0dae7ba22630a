#include "stamo/latent/bundle_init.h"

#include <charconv>
#include <cstdlib>
#include <memory>
#include <stdexcept>

#include "stamo/common/atomic_file.h"
#include "stamo/common/text.h"
#include "stamo/data/dataset.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/latent/stamo_encoder.h"
#include "stamo/latent/torchscript_encoder.h"

namespace stamo {
namespace {
namespace fs = std::filesystem;

/// The double whose shortest decimal form is the float's (0.008f -> 0.008, not 0.00800000037997961).
double as_decimal(float v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf - 1, v);
  *r.ptr = '\0';
  return std::strtod(buf, nullptr) + 0.0;  // + 0.0: -0 becomes 0
}

}  // namespace

std::string_view to_string(BundleEncoderKind kind) {
  switch (kind) {
    case BundleEncoderKind::kAuto: return "auto";
    case BundleEncoderKind::kTorchScript: return "torchscript";
    case BundleEncoderKind::kStamoBuiltin: return "stamo-builtin";
  }
  return "unknown";
}

BundleEncoderKind parse_bundle_encoder_kind(std::string_view name) {
  for (const BundleEncoderKind k : {BundleEncoderKind::kAuto, BundleEncoderKind::kTorchScript, BundleEncoderKind::kStamoBuiltin})
    if (to_string(k) == name) return k;
  throw std::invalid_argument("unknown encoder kind '" + escape_for_message(name, 64) +
                              "' (auto, torchscript, stamo-builtin)");
}

void BundleInitOptions::validate() const {
  if (kind != BundleEncoderKind::kAuto && kind != BundleEncoderKind::kTorchScript && kind != BundleEncoderKind::kStamoBuiltin)
    throw std::invalid_argument("--kind must be auto, torchscript or stamo-builtin, got " +
                                std::to_string(static_cast<int>(kind)));
  if (chunk < 1 || chunk > 64) throw std::invalid_argument("--chunk must be in [1, 64], got " + std::to_string(chunk));
}

BundleTarget bundle_target_of_dataset(const fs::path& data) {
  data::DatasetSummary sum;
  data::DatasetMeta meta;
  try {
    const data::Dataset ds(data);
    sum = ds.summary();
    meta = ds.meta();
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(e.what());
  }
  BundleTarget t;
  const int dim = static_cast<int>(sum.action_mean.size());
  const bool bounds = meta.action_low.size() == dim && meta.action_high.size() == dim;
  t.env = meta.env;
  t.camera = meta.camera;
  t.action.dim = dim;
  for (int i = 0; i < dim; ++i) {
    t.action.low.push_back(as_decimal(bounds ? meta.action_low(i) : sum.action_min(i)));
    t.action.high.push_back(as_decimal(bounds ? meta.action_high(i) : sum.action_max(i)));
    t.action.meaning += (i ? ", " : "") + (static_cast<size_t>(dim) == meta.action_meaning.size()
                                               ? meta.action_meaning[static_cast<size_t>(i)]
                                               : "a" + std::to_string(i));
  }
  return t;
}

TrainingInputs open_training_inputs(const fs::path& dir, const fs::path& data, const std::string& obs_key) {
  TrainingInputs in;
  try {  // an unreadable bundle or dataset is bad input
    in.manifest = read_manifest(dir);
    in.encoder = load_encoder(dir, in.manifest);
    in.dataset = std::make_unique<data::Dataset>(data, obs_key);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(e.what());
  }
  const std::string& env = in.dataset->meta().env;
  if (!in.manifest.env.empty() && !env.empty() && in.manifest.env != env)
    throw std::invalid_argument("dataset " + data.string() + " is for env '" + env + "', the bundle " + dir.string() +
                                " for '" + in.manifest.env + "'");
  return in;
}

BundleInitResult init_bundle(const fs::path& dir, const BundleTarget& target, const BundleInitOptions& o) {
  o.validate();
  for (const std::string* name : {&o.encoder, &o.sidecar}) {
    if (!name->empty() && fs::path(*name).filename() != fs::path(*name))
      throw std::invalid_argument("--encoder/--sidecar take a file name inside the bundle directory '" + dir.string() +
                                  "', got '" + *name + "' (copy the file into the directory first)");
  }
  if (!fs::exists(dir / o.encoder)) throw std::invalid_argument("encoder '" + (dir / o.encoder).string() + "' does not exist");
  const std::string sidecar = o.sidecar.empty() ? o.encoder + ".json" : o.sidecar;
  const bool torchscript =
      o.kind == BundleEncoderKind::kTorchScript || (o.kind == BundleEncoderKind::kAuto && fs::exists(dir / sidecar));
  if (torchscript && !fs::exists(dir / sidecar))
    throw std::invalid_argument("TorchScript sidecar '" + (dir / sidecar).string() + "' does not exist");
  if (fs::exists(dir / kManifestFileName) && !o.force)
    throw std::invalid_argument("'" + (dir / kManifestFileName).string() +
                                "' exists already (use --force to overwrite it)");
  std::unique_ptr<Encoder> enc;
  try {
    if (torchscript)
      enc = load_torchscript_encoder(dir / o.encoder, dir / sidecar);
    else
      enc = load_stamo_encoder(dir / o.encoder);
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("cannot load encoder: ") + e.what() +
                                (torchscript ? "" : " (a TorchScript export needs its sidecar: --sidecar, or <encoder>.json)"));
  }
  BundleInitResult r;
  Manifest& m = r.manifest;
  set_encoder(dir, m, enc->info(), o.encoder, torchscript ? sidecar : "");
  m.env = target.env;
  m.image.camera = target.camera;
  m.action = target.action;
  m.chunk = o.chunk;
  if (fs::exists(dir / kManifestFileName)) {
    // force on a bundle: one all-or-nothing change; the files of the dropped parts are deleted after it.
    BundleUpdate up(dir);
    r.removed = up.commit([&](Manifest& cur) { cur = m; }).removed;
  } else {
    write_file_atomic(dir / kManifestFileName, m.to_json());  // refuses a manifest that appeared meanwhile
  }
  return r;
}

}  // namespace stamo
