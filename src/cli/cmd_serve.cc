// `stamo serve`: the DDS planning service (src/service).
#include <pthread.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "stamo/service/bundle_backend.h"
#include "stamo/service/plan_server.h"

namespace stamo::cli {
namespace {

struct ServeArgs {
  std::string models_dir;
  std::vector<std::string> test_backends;
  std::string config;
  std::string security;
  int domain = -1;
  int workers = -1;
  int queue = -1;
  bool quiet = false;
};

/// Reads ServerOptions keys from a JSON file; unknown keys are an error.
void apply_config(const std::string& path, service::ServerOptions& o) {
  std::ifstream f(path);
  if (!f) throw UsageError("cannot read config file '" + path + "'");
  nlohmann::json j;
  try {
    f >> j;
  } catch (const std::exception& e) {
    throw UsageError("config file '" + path + "' is not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw UsageError("config file '" + path + "' must hold a JSON object");
  for (auto& [k, v] : j.items()) {
    try {
      if (k == "domain") o.domain = v.get<int>();
      else if (k == "workers") o.workers = v.get<int>();
      else if (k == "queue_capacity") o.queue_capacity = v.get<int>();
      else if (k == "max_request_bytes") o.max_request_bytes = v.get<size_t>();
      else if (k == "max_image_side") o.max_image_side = v.get<int>();
      else if (k == "dedup_capacity") o.dedup_capacity = v.get<int>();
      else if (k == "service_id") o.service_id = v.get<std::string>();
      else if (k == "log_requests") o.log_requests = v.get<bool>();
      else if (k == "security") o.security.dir = v.get<std::string>();
      else throw UsageError("config file '" + path + "': unknown key '" + k + "'");
    } catch (const nlohmann::json::exception& e) {
      throw UsageError("config file '" + path + "': bad value for '" + k + "': " + e.what());
    }
  }
}

void run_serve(const ServeArgs& a) {
  // Block the signals before any thread exists (all inherit the mask); sigwait below.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  // Log to stderr (one line per request); stdout stays free for results.
  auto log = spdlog::stderr_color_mt("serve");
  log->set_level(spdlog::default_logger()->level());
  log->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  spdlog::set_default_logger(log);
  service::ServerOptions opt;
  if (!a.config.empty()) apply_config(a.config, opt);
  if (a.domain >= 0) opt.domain = a.domain;
  if (a.workers >= 0) opt.workers = a.workers;
  if (a.queue >= 0) opt.queue_capacity = a.queue;
  if (a.quiet) opt.log_requests = false;
  if (!a.security.empty()) opt.security.dir = a.security;
  if (opt.security.enabled()) {  // a bad identity directory is the user's error (exit 2), named
    try {
      service::resolve_security_files(opt.security);
    } catch (const std::runtime_error& e) {
      throw UsageError(e.what());
    }
  }

  service::BackendRegistry registry;
  if (!a.models_dir.empty()) registry = service::load_bundle_backends(a.models_dir);
  for (const auto& spec : a.test_backends) registry.add(service::make_test_backend(service::parse_test_backend_spec(spec)));
  if (registry.empty()) throw UsageError("nothing to serve: give --models DIR (with bundles) or --test-backend NAME");

  service::PlanServer server(std::move(registry), opt);
  int sig = 0;
  sigwait(&set, &sig);
  spdlog::info("{}: draining in-flight requests", sig == SIGINT ? "SIGINT" : "SIGTERM");
  server.stop();
}

}  // namespace

void add_serve_command(CLI::App& app, GlobalOptions&) {
  auto a = std::make_shared<ServeArgs>();
  CLI::App* c = app.add_subcommand("serve", "Serve plans over DDS (rq/stamo/planRequest -> rr/stamo/planReply)");
  c->add_option("--models", a->models_dir, "Directory of model bundles, one sub-directory per model name")
      ->check(CLI::ExistingDirectory);
  c->add_option("--test-backend", a->test_backends,
                "Also serve a deterministic synthetic model NAME[:DELAY_MS] (for testing clients)");
  c->add_option("--domain", a->domain, "DDS domain id (default: CYCLONEDDS_URI's)");
  c->add_option("--workers", a->workers, "Planning threads (default: number of cores)");
  c->add_option("--queue", a->queue, "Requests that may wait for a worker; more get BUSY (default 64)");
  c->add_option("--config", a->config, "JSON file with server options (domain, workers, queue_capacity, "
                                        "max_request_bytes, max_image_side, dedup_capacity, service_id, log_requests, security)");
  c->add_option("--security", a->security,
                "DDS Security identity directory (e.g. OUT_DIR/planner of scripts/make-security.sh; docs/security.md)");
  c->add_flag("--quiet", a->quiet, "No log line per request");
  c->callback([a] { run_serve(*a); });
}

}  // namespace stamo::cli
