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
  CLI::App* c = app.add_subcommand("status", "List live planning services in a DDS domain and their models");
  c->add_option("--domain", *domain, "DDS domain id (default: CYCLONEDDS_URI's)");
  c->add_option("--wait-ms", *wait_ms, "Discovery time (default 1500)")->check(CLI::NonNegativeNumber);
  c->callback([domain, wait_ms, &g] {
    const auto services = service::discover_services(*domain, std::chrono::milliseconds(*wait_ms));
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
