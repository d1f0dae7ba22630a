#pragma once

#include <filesystem>
#include <memory>

#include "stamo/service/plan_backend.h"

namespace stamo::service {

/// A PlanBackend over one model bundle directory (manifest.json, encoder,
/// heads, ...), planning with the Planner facade. Its model name is the
/// directory's name. Throws std::invalid_argument naming the directory if the
/// bundle cannot be loaded.
std::shared_ptr<const PlanBackend> load_bundle_backend(const std::filesystem::path& bundle_dir);

/// Every bundle in `dir`: each sub-directory holding a manifest.json (or
/// `dir` itself if it holds one). Throws std::invalid_argument naming the
/// directory if none loads or one fails to load.
BackendRegistry load_bundle_backends(const std::filesystem::path& dir);

}  // namespace stamo::service
