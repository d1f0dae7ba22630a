// `stamo status`: the planning services alive in a DDS domain, and their models.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "stamo/service/service_status.h"

namespace stamo::cli {

void add_status_command(CLI::App& app, GlobalOptions& g) {
  auto domain = std::make_shared<int>(-1);
  auto wait_ms = std::make_shared<int>(1500);
  auto security = std::make_shared<std::string>();
  CLI::App* c = app.add_subcommand("status", "List live planning services in a DDS domain and their models");
  c->add_option("--domain", *domain, "DDS domain id (default: CYCLONEDDS_URI's)");
  c->add_option("--security", *security,
                "DDS Security identity directory (e.g. OUT_DIR/monitor of scripts/make-security.sh; docs/security.md)");
  c->add_option("--wait-ms", *wait_ms,
                "Discovery time (default 1500; 3000 with --security, whose handshake takes 1-1.5 s)")
      ->check(CLI::NonNegativeNumber);
  c->callback([domain, wait_ms, security, c, &g] {
    service::SecurityOptions sec;
    sec.dir = *security;
    if (sec.enabled()) {  // a bad identity directory is the user's error (exit 2), named
      try {
        service::resolve_security_files(sec);
      } catch (const std::runtime_error& e) {
        throw UsageError(e.what());
      }
    }
    if (sec.enabled() && c->count("--wait-ms") == 0) *wait_ms = 3000;
    const auto services = service::discover_services(*domain, std::chrono::milliseconds(*wait_ms), sec);
    if (g.json) {
      nlohmann::json j = nlohmann::json::array();
      for (const auto& s : services) {
        nlohmann::json m = nlohmann::json::array();
        for (const auto& d : s.models) {
          m.push_back({{"name", d.name}, {"hash", d.hash}, {"environment", d.environment},
                       {"image", {d.width, d.height}}, {"latent", {d.tokens, d.dim}}});
        }
        const auto& l = s.limits;
        j.push_back({{"service_id", s.service_id}, {"hostname", s.hostname}, {"pid", s.pid},
                     {"workers", s.workers}, {"queue_capacity", s.queue_capacity},
                     {"started_unix_ms", s.started_unix_ms}, {"models", m},
                     {"request_partition", s.request_partition},
                     {"load",
                      {{"queue_depth", s.queue_depth}, {"in_flight", s.in_flight}, {"received", s.received},
                       {"planned", s.planned}}},
                     {"limits",
                      {{"max_request_bytes", l.max_request_bytes}, {"max_image_side", l.max_image_side},
                       {"max_waypoints", l.max_waypoints}, {"max_string_bytes", l.max_string_bytes},
                       {"max_latent_abs", l.max_latent_abs}, {"max_plan_ms", l.max_plan_ms}}}});
      }
      std::cout << j.dump(2) << "\n";
      return;
    }
    std::printf("%zu service(s) on domain %s\n", services.size(),
                *domain < 0 ? "(default)" : std::to_string(*domain).c_str());
    for (const auto& s : services) {
      std::printf("%s  host %s pid %d  workers %d queue %d\n", s.service_id.c_str(), s.hostname.c_str(), s.pid,
                  s.workers, s.queue_capacity);
      std::printf("  load: %d queued, %d in flight, %llu received, %llu planned; requests in partition %s\n",
                  s.queue_depth, s.in_flight, static_cast<unsigned long long>(s.received),
                  static_cast<unsigned long long>(s.planned), s.request_partition.c_str());
      const auto& l = s.limits;
      std::printf("  limits: request %zu B, image side %d, waypoints %d, strings %zu B, |latent| %g, plan %g ms\n",
                  l.max_request_bytes, l.max_image_side, l.max_waypoints, l.max_string_bytes, l.max_latent_abs,
                  l.max_plan_ms);
      for (const auto& d : s.models) {
        std::printf("  model %-20s env %-12s image %dx%d latent %dx%d hash %s\n", d.name.c_str(),
                    d.environment.c_str(), d.width, d.height, d.tokens, d.dim, d.hash.c_str());
      }
    }
  });
}

}  // namespace stamo::cli
