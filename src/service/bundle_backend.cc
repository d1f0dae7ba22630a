// The real PlanBackend: one model bundle planned with the Planner facade.
#include "stamo/service/bundle_backend.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <stdexcept>

#include "stamo/latent/bundle.h"
#include "stamo/latent/hash.h"
#include "stamo/planner/planner.h"

namespace stamo::service {
namespace {

namespace fs = std::filesystem;

class BundleBackend final : public PlanBackend {
 public:
  BundleBackend(std::unique_ptr<Planner> planner, const fs::path& dir) : planner_(std::move(planner)) {
    const Manifest* m = planner_->manifest();
    desc_.name = dir.filename().string();
    if (desc_.name.empty() || desc_.name == ".") desc_.name = fs::absolute(dir).lexically_normal().filename().string();
    // The model's identity: the manifest, which lists every file's content hash.
    desc_.hash = file_hash(dir / kManifestFileName);
    desc_.environment = m ? m->env : "";
    if (const Encoder* e = planner_->encoder()) {
      const EncoderInfo info = e->info();
      desc_.width = info.width;
      desc_.height = info.height;
    } else if (m) {
      desc_.width = m->image.width;
      desc_.height = m->image.height;
    }
    desc_.tokens = planner_->tokens();
    desc_.dim = planner_->dim();
  }

  const ModelDescription& description() const override { return desc_; }

  PlanResult plan(const PlanInput& in) const override {
    if (in.has_images()) return planner_->plan(in.start_image, in.goal_image, in.options);
    return planner_->plan_latent(in.start_latent, in.goal_latent, in.options);
  }

 private:
  std::unique_ptr<Planner> planner_;
  ModelDescription desc_;
};

}  // namespace

std::shared_ptr<const PlanBackend> load_bundle_backend(const fs::path& bundle_dir) {
  std::unique_ptr<Planner> p;
  try {
    p = Planner::load(bundle_dir);
  } catch (const std::exception& e) {
    throw std::invalid_argument("cannot load model bundle '" + bundle_dir.string() + "': " + e.what());
  }
  return std::make_shared<BundleBackend>(std::move(p), bundle_dir);
}

BackendRegistry load_bundle_backends(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw std::invalid_argument("model directory '" + dir.string() + "' does not exist");
  std::vector<fs::path> bundles;
  if (fs::exists(dir / kManifestFileName)) {
    bundles.push_back(dir);
  } else {
    for (const auto& e : fs::directory_iterator(dir)) {
      if (e.is_directory() && fs::exists(e.path() / kManifestFileName)) bundles.push_back(e.path());
    }
  }
  std::sort(bundles.begin(), bundles.end());
  if (bundles.empty()) {
    throw std::invalid_argument("model directory '" + dir.string() + "' holds no bundle (no */" +
                                kManifestFileName + ")");
  }
  BackendRegistry reg;
  for (const auto& b : bundles) {
    auto backend = load_bundle_backend(b);
    const auto& d = backend->description();
    spdlog::info("loaded model '{}' ({}, {}x{} images, latent {}x{}, hash {}) from {}", d.name, d.environment,
                 d.width, d.height, d.tokens, d.dim, d.hash, b.string());
    reg.add(std::move(backend));
  }
  return reg;
}

}  // namespace stamo::service
