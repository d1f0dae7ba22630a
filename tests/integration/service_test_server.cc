// A small planning server for the service integration tests: the same
// PlanServer and bundle backend as `stamo serve`, without linking every part
// of the `stamo` program (so the tests start fast). Usage:
//   service_test_server --domain N [--workers W] [--queue Q] [--stats FILE]
//                       [--max-plan-ms MS] [--max-waypoints K] [--max-string-bytes B]
//                       [--max-request-bytes B] [--max-image-side S] [--max-latent-abs V]
//                       [--max-sample-bytes B] [--max-path-checks N] [--security DIR] [--service-id ID]
//                       [--no-default-partition]
//                       [--models DIR] [--test-backend NAME[:DELAY_MS[:stubborn]]] ...
// (--models only in service_bundle_server, built with STAMO_WITH_BUNDLES.)
// SIGINT/SIGTERM: drain, write the stats file, exit 0.
#include <pthread.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#ifdef STAMO_WITH_BUNDLES
#include "stamo/service/bundle_backend.h"
#endif
#include "stamo/service/plan_server.h"

int main(int argc, char** argv) {
  using namespace stamo::service;
  // Block the signals first (every thread inherits the mask); sigwait below.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  ServerOptions o;
  BackendRegistry reg;
  std::string stats_file;
  spdlog::set_default_logger(spdlog::stderr_color_mt("stderr"));  // stdout is for results
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto next = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument("missing value after " + a);
        return argv[++i];
      };
      if (a == "--domain") o.domain = std::stoi(next());
      else if (a == "--workers") o.workers = std::stoi(next());
      else if (a == "--queue") o.queue_capacity = std::stoi(next());
      else if (a == "--stats") stats_file = next();
      else if (a == "--quiet") o.log_requests = false;
      else if (a == "--service-id") o.service_id = next();
      else if (a == "--no-default-partition") o.read_default_partition = false;
      else if (a == "--max-plan-ms") o.limits.max_plan_ms = std::stod(next());
      else if (a == "--max-waypoints") o.limits.max_waypoints = std::stoi(next());
      else if (a == "--max-string-bytes") o.limits.max_string_bytes = std::stoul(next());
      else if (a == "--max-request-bytes") o.limits.max_request_bytes = std::stoul(next());
      else if (a == "--max-image-side") o.limits.max_image_side = std::stoi(next());
      else if (a == "--max-latent-abs") o.limits.max_latent_abs = std::stod(next());
      else if (a == "--max-sample-bytes") o.max_sample_bytes = std::stoul(next());
      else if (a == "--max-path-checks") o.limits.max_path_checks = std::stoll(next());
      else if (a == "--security") o.security.dir = next();
      else if (a == "--test-backend") reg.add(make_test_backend(parse_test_backend_spec(next())));
#ifdef STAMO_WITH_BUNDLES
      else if (a == "--models") {
        const BackendRegistry bundles = load_bundle_backends(next());
        for (const auto& name : bundles.names()) reg.add(bundles.find(name));
      }
#endif
      else throw std::invalid_argument("unknown argument " + a);
    }
    PlanServer server(std::move(reg), o);
    int sig = 0;
    sigwait(&set, &sig);
    server.stop();
    if (!stats_file.empty()) {
      const ServerStats s = server.stats();
      std::ofstream f(stats_file);
      f << "{\"received\":" << s.received << ",\"duplicates\":" << s.duplicates << ",\"ok\":" << s.ok
        << ",\"busy\":" << s.busy << ",\"invalid\":" << s.invalid << ",\"deadline\":" << s.deadline
        << ",\"internal\":" << s.internal << ",\"conflicts\":" << s.conflicts << ",\"overruns\":" << s.overruns
        << ",\"unsent\":" << s.unsent << ",\"planned\":" << s.planned << ",\"not_served\":" << s.not_served
        << "}\n";
    }
    return 0;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "service_test_server: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "service_test_server: internal error: %s\n", e.what());
    return 1;
  }
}
