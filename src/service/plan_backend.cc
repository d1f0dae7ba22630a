#include "stamo/service/plan_backend.h"

#include <stdexcept>

namespace stamo::service {

void BackendRegistry::add(std::shared_ptr<const PlanBackend> backend) {
  if (!backend) throw std::invalid_argument("BackendRegistry::add: null backend");
  const std::string& name = backend->description().name;
  if (name.empty()) throw std::invalid_argument("BackendRegistry::add: backend with an empty model name");
  if (backends_.count(name)) {
    throw std::invalid_argument("BackendRegistry::add: model name '" + name + "' is already registered");
  }
  backends_.emplace(name, std::move(backend));
}

std::shared_ptr<const PlanBackend> BackendRegistry::find(const std::string& name) const {
  auto it = backends_.find(name);
  return it == backends_.end() ? nullptr : it->second;
}

std::vector<std::string> BackendRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& [name, b] : backends_) out.push_back(name);
  return out;
}

std::vector<ModelDescription> BackendRegistry::descriptions() const {
  std::vector<ModelDescription> out;
  for (const auto& [name, b] : backends_) out.push_back(b->description());
  return out;
}

}  // namespace stamo::service
