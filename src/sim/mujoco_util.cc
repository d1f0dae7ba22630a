#include "mujoco_util.h"

#include <mujoco/mujoco.h>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "stamo_sim_models.h"  // generated: kEmbeddedModels

namespace stamo::sim {
namespace {

void throw_mujoco_error(const char* msg) { throw std::runtime_error(std::string("MuJoCo error: ") + msg); }

void log_mujoco_warning(const char* msg) { spdlog::warn("MuJoCo warning: {}", msg); }

}  // namespace

void install_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = &throw_mujoco_error;
    mju_user_warning = &log_mujoco_warning;
  });
}

void ModelDeleter::operator()(mjModel_* m) const { mj_deleteModel(m); }
void DataDeleter::operator()(mjData_* d) const { mj_deleteData(d); }

const std::string& embedded_model_xml(const std::string& name) {
  static const std::map<std::string, std::string> models = [] {
    std::map<std::string, std::string> out;
    for (const auto& [n, text] : kEmbeddedModels) out.emplace(n, text);
    return out;
  }();
  auto it = models.find(name);
  if (it == models.end()) throw std::invalid_argument("no built-in MuJoCo model named '" + name + "'");
  return it->second;
}

std::string model_source_dir() { return STAMO_SIM_MODEL_SOURCE_DIR; }

ModelPtr load_model_from_string(const std::string& xml, const std::string& label) {
  install_mujoco_handlers();
  auto vfs = std::make_unique<mjVFS>();  // large (~2 MB): heap
  mj_defaultVFS(vfs.get());
  const std::string file = "model.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), file.c_str(), static_cast<int>(xml.size())) != 0)
    throw std::runtime_error("cannot make a MuJoCo VFS file for model " + label);
  const int idx = mj_findFileVFS(vfs.get(), file.c_str());
  std::memcpy(vfs->filedata[idx], xml.data(), xml.size());
  char err[1000] = "";
  mjModel* m = mj_loadXML(file.c_str(), vfs.get(), err, sizeof(err));
  mj_deleteVFS(vfs.get());
  if (!m) throw std::runtime_error("cannot load MuJoCo model " + label + ": " + err);
  return ModelPtr(m);
}

ModelPtr load_builtin_model(const std::string& name) {
  if (const char* dir = std::getenv("STAMO_SIM_MODEL_DIR"); dir && *dir) {
    const std::string path = std::string(dir) + "/" + name + ".xml";
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot read MuJoCo model file " + path + " (STAMO_SIM_MODEL_DIR)");
    std::stringstream ss;
    ss << in.rdbuf();
    return load_model_from_string(ss.str(), path);
  }
  return load_model_from_string(embedded_model_xml(name), name + " (embedded)");
}

}  // namespace stamo::sim
