#include "stamo/service/service_status.h"

#include <algorithm>
#include <thread>

#include "plan.h"
#include "stamo/service/dds.h"
#include "stamo/service/messages.h"

namespace stamo::service {

std::vector<ServiceInfo> discover_services(int domain, std::chrono::milliseconds wait) {
  dds::Entity participant = dds::make_participant(domain);
  dds::Entity topic = dds::make_topic(participant, &stamo_msg_ServiceStatus_desc, kStatusTopic);
  dds::Qos q;
  q.reliable().keep_last(1).transient_local();
  dds::Entity reader = dds::make_reader(participant, topic, q);
  std::this_thread::sleep_for(wait);

  constexpr int kMax = 256;
  void* samples[kMax] = {nullptr};
  dds_sample_info_t infos[kMax];
  const int n = dds::check(
      dds_read_mask(reader.get(), samples, infos, kMax, kMax, DDS_ANY_SAMPLE_STATE | DDS_ANY_VIEW_STATE | DDS_ALIVE_INSTANCE_STATE),
      "dds_read_mask(service status)");
  std::vector<ServiceInfo> out;
  for (int i = 0; i < n; ++i) {
    if (!infos[i].valid_data) continue;
    const auto& s = *static_cast<const stamo_msg_ServiceStatus*>(samples[i]);
    ServiceInfo si;
    si.service_id = s.service_id ? s.service_id : "";
    si.hostname = s.hostname ? s.hostname : "";
    si.pid = s.pid;
    si.workers = static_cast<int>(s.workers);
    si.queue_capacity = static_cast<int>(s.queue_capacity);
    si.started_unix_ms = s.started_unix_ms;
    si.limits.max_request_bytes = static_cast<size_t>(s.max_request_bytes);
    si.limits.max_image_side = static_cast<int>(s.max_image_side);
    si.limits.max_waypoints = s.max_waypoints;
    si.limits.max_string_bytes = s.max_string_bytes;
    si.limits.max_latent_abs = s.max_latent_abs;
    si.limits.max_plan_ms = s.max_plan_ms;
    for (uint32_t k = 0; k < s.models._length; ++k) {
      const auto& m = s.models._buffer[k];
      ModelDescription d;
      d.name = m.name ? m.name : "";
      d.hash = m.hash ? m.hash : "";
      d.environment = m.environment ? m.environment : "";
      d.width = static_cast<int>(m.width);
      d.height = static_cast<int>(m.height);
      d.tokens = static_cast<int>(m.tokens);
      d.dim = static_cast<int>(m.dim);
      si.models.push_back(std::move(d));
    }
    out.push_back(std::move(si));
  }
  if (n > 0) dds_return_loan(reader.get(), samples, n);
  std::sort(out.begin(), out.end(), [](const ServiceInfo& a, const ServiceInfo& b) { return a.service_id < b.service_id; });
  return out;
}

}  // namespace stamo::service
