// `stamo serve`: the DDS planning service (src/service).
#include <pthread.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <functional>

#include "commands.h"
#include "stamo/service/bundle_backend.h"
#include "stamo/service/plan_server.h"
#include "stamo/service/service_limits.h"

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
  // Limits: applied only when given on the command line (else the config file's or the default).
  double max_plan_ms = 0, max_latent_abs = 0;
  size_t max_request_bytes = 0, max_string_bytes = 0, max_sample_bytes = 0;
  int max_image_side = 0, max_waypoints = 0, max_clients = 0;
  long long max_path_checks = 0;
  std::string service_id;
  std::function<bool(const char*)> given;  ///< was this flag on the command line?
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
      else if (k == "max_request_bytes") o.limits.max_request_bytes = v.get<size_t>();
      else if (k == "max_image_side") o.limits.max_image_side = v.get<int>();
      else if (k == "max_waypoints") o.limits.max_waypoints = v.get<int>();
      else if (k == "max_string_bytes") o.limits.max_string_bytes = v.get<size_t>();
      else if (k == "max_latent_abs") o.limits.max_latent_abs = v.get<double>();
      else if (k == "max_plan_ms") o.limits.max_plan_ms = v.get<double>();
      else if (k == "max_path_checks") o.limits.max_path_checks = v.get<long long>();
      else if (k == "max_sample_bytes") o.max_sample_bytes = v.get<size_t>();
      else if (k == "max_clients") o.max_clients = v.get<int>();
      else if (k == "reply_queue_capacity") o.reply_queue_capacity = v.get<int>();
      else if (k == "dedup_capacity") o.dedup_capacity = v.get<int>();
      else if (k == "dedup_bytes") o.dedup_bytes = v.get<size_t>();
      else if (k == "service_id") o.service_id = v.get<std::string>();
      else if (k == "log_requests") o.log_requests = v.get<bool>();
      else if (k == "security") o.security.dir = v.get<std::string>();
      else throw UsageError("config file '" + path + "': unknown key '" + service::printable(k) + "'");
    } catch (const nlohmann::json::exception& e) {
      throw UsageError("config file '" + path + "': bad value for '" + k + "': " + e.what());
    }
  }
  try {
    o.limits.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError("config file '" + path + "': " + e.what());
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
  if (!a.service_id.empty()) opt.service_id = a.service_id;
  if (a.given("--max-plan-ms")) opt.limits.max_plan_ms = a.max_plan_ms;
  if (a.given("--max-latent-abs")) opt.limits.max_latent_abs = a.max_latent_abs;
  if (a.given("--max-request-bytes")) opt.limits.max_request_bytes = a.max_request_bytes;
  if (a.given("--max-string-bytes")) opt.limits.max_string_bytes = a.max_string_bytes;
  if (a.given("--max-image-side")) opt.limits.max_image_side = a.max_image_side;
  if (a.given("--max-waypoints")) opt.limits.max_waypoints = a.max_waypoints;
  if (a.given("--max-path-checks")) opt.limits.max_path_checks = a.max_path_checks;
  if (a.given("--max-sample-bytes")) opt.max_sample_bytes = a.max_sample_bytes;
  if (a.given("--max-clients")) opt.max_clients = a.max_clients;
  try {
    opt.limits.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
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
  CLI::App* c = app.add_subcommand(
      "serve",
      "Serve plans over DDS (rq/stamo/planRequest -> rr/stamo/planReply, each reply only in its client's "
      "partition stamo.reply.<guid>); every limit and guarantee: docs/service.md");
  c->add_option("--models", a->models_dir, "Directory of model bundles, one sub-directory per model name")
      ->check(CLI::ExistingDirectory);
  c->add_option("--test-backend", a->test_backends,
                "Also serve a deterministic synthetic model NAME[:DELAY_MS[:stubborn]] (for testing clients; "
                "stubborn: ignores deadlines)");
  c->add_option("--domain", a->domain, "DDS domain id (default: CYCLONEDDS_URI's)");
  c->add_option("--workers", a->workers, "Planning threads (default: number of cores)");
  c->add_option("--queue", a->queue, "Requests that may wait for a worker; more get BUSY (default 64)");
  const service::ServiceLimits dl;
  const service::ServerOptions dso;
  c->add_option("--config", a->config,
                "JSON file with server options: domain, workers, queue_capacity, the limits below by their "
                "snake_case names (max_plan_ms, max_request_bytes, ...), max_sample_bytes, max_clients, "
                "reply_queue_capacity, dedup_capacity, dedup_bytes, service_id, log_requests, security; flags override it");
  // Limits (docs/service.md): each checked before the work it protects; a request over one
  // is answered INVALID_REQUEST naming it.
  c->add_option("--max-plan-ms", a->max_plan_ms,
                "Maximum planning time per request in ms, from arrival: used when a request's deadline_ms is 0, "
                "caps larger ones (default " + std::to_string(static_cast<int>(dl.max_plan_ms)) + ")")
      ->check(CLI::PositiveNumber);
  c->add_option("--max-request-bytes", a->max_request_bytes,
                "Largest request payload: image bytes + 4 x latent values + strings (default " +
                    std::to_string(dl.max_request_bytes) + ")")
      ->check(CLI::Range(size_t{1024}, size_t{128} << 20));
  c->add_option("--max-sample-bytes", a->max_sample_bytes,
                "DDS-level cap on a sample's serialized size (Cyclone Internal/MaxSampleSize); larger samples are "
                "dropped unanswered (default 2 x max-request-bytes + 1 MiB)");
  c->add_option("--max-image-side", a->max_image_side,
                "Largest image width/height in pixels, read from the PNG/JPEG header before decoding; only PNG "
                "and JPEG are accepted (default " + std::to_string(dl.max_image_side) + ")")
      ->check(CLI::Range(1, 65535));
  c->add_option("--max-waypoints", a->max_waypoints,
                "Largest max_waypoints (plan segments) a request may ask for (default " +
                    std::to_string(dl.max_waypoints) + ")")
      ->check(CLI::Range(1, 4096));
  c->add_option("--max-string-bytes", a->max_string_bytes,
                "Longest model/head/planner/search name in bytes (default " + std::to_string(dl.max_string_bytes) + ")")
      ->check(CLI::Range(size_t{1}, size_t{65536}));
  c->add_option("--max-latent-abs", a->max_latent_abs,
                "Largest |value| of a latent entry, bounding the path length (default " +
                    std::to_string(static_cast<int>(dl.max_latent_abs)) + ")")
      ->check(CLI::PositiveNumber);
  c->add_option("--max-path-checks", a->max_path_checks,
                "Work cap of one request's latent path search in manifold point checks; a search past it is "
                "answered NO_PATH naming the cap (default " + std::to_string(dl.max_path_checks) + ")")
      ->check(CLI::Range(1LL, 1'000'000'000'000LL));
  c->add_option("--max-clients", a->max_clients,
                "Client reply writers kept (one per client partition, least recently used dropped; default " +
                    std::to_string(dso.max_clients) + ")")
      ->check(CLI::PositiveNumber);
  c->add_option("--security", a->security,
                "DDS Security identity directory (e.g. OUT_DIR/planner of scripts/make-security.sh; docs/security.md)");
  c->add_option("--service-id", a->service_id,
                "This replica's id: requests addressed to it are read in partition stamo.request.<id> (default: "
                "host name and pid; printable ASCII without *?[]\\, at most 200 bytes)");
  c->add_flag("--quiet", a->quiet, "No log line per request");
  a->given = [c](const char* flag) { return c->count(flag) > 0; };
  c->callback([a] { run_serve(*a); });
}

}  // namespace stamo::cli
