#pragma once

#include <memory>
#include <string>

struct mjModel_;
struct mjData_;

namespace stamo::sim {

/// Installs MuJoCo error/warning handlers once per process: errors throw
/// std::runtime_error (instead of MuJoCo's default exit()), warnings go to spdlog.
void install_mujoco_handlers();

/// Deleters so MuJoCo objects can live in std::unique_ptr.
struct ModelDeleter {
  void operator()(mjModel_* m) const;
};
struct DataDeleter {
  void operator()(mjData_* d) const;
};
using ModelPtr = std::unique_ptr<mjModel_, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData_, DataDeleter>;

/// The MJCF text of a built-in model ("reach", "push_cube", "wall", "point_maze"),
/// embedded in the binary at build time from src/sim/models/<name>.xml.
const std::string& embedded_model_xml(const std::string& name);

/// Directory of the MJCF files in the source tree (compiled in).
std::string model_source_dir();

/// Compiles MJCF text into a model; throws std::runtime_error with MuJoCo's message.
/// `label` names the model in error messages.
ModelPtr load_model_from_string(const std::string& xml, const std::string& label);

/// Loads a built-in model. By default from the embedded text, so a binary works from
/// any folder; if the environment variable STAMO_SIM_MODEL_DIR is set, from
/// $STAMO_SIM_MODEL_DIR/<name>.xml instead (for editing models without rebuilding).
ModelPtr load_builtin_model(const std::string& name);

}  // namespace stamo::sim
