#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "stamo/service/plan_backend.h"
#include "stamo/service/service_limits.h"

namespace stamo::service {

/// One live planning service, as it announces itself on stamo/serviceStatus.
struct ServiceInfo {
  std::string service_id;
  std::string hostname;
  int pid = 0;
  int workers = 0;
  int queue_capacity = 0;
  int64_t started_unix_ms = 0;
  std::vector<ModelDescription> models;
  ServiceLimits limits;  ///< what the service accepts (docs/service.md)
};

/// Lists the services alive in `domain` (-1: the CYCLONEDDS_URI default):
/// joins the domain, waits `wait` for discovery and the transient-local
/// status samples, and returns the services whose status instance is alive
/// (a stopped service disposes it; a killed one drops out after its lease).
std::vector<ServiceInfo> discover_services(int domain, std::chrono::milliseconds wait);

}  // namespace stamo::service
