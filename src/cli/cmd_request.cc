// `stamo request`: one plan from a running `stamo serve`, over DDS.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "stamo/service/plan_client.h"

namespace stamo::cli {
namespace {

struct RequestArgs {
  std::string model, start, goal, out;
  bool force = false;
  std::string security;
  int domain = -1;
  int timeout_ms = 10000;
  bool no_refine = false;
  bool no_waypoints = false;
  std::string planner, search;  ///< names, "" = the defaults (parsed in run_request)
  stamo::PlanOptions options;
};

nlohmann::json reply_json(const service::PlanReplyData& r) {
  nlohmann::json j;
  j["status"] = service::to_string(r.status);
  j["message"] = r.message;
  j["guid"] = r.guid;
  j["seq"] = r.seq;
  j["service_id"] = r.service_id;
  j["model_hash"] = r.model_hash;
  const auto& p = r.result;
  j["chunk"] = p.chunk;
  j["actions_shape"] = {p.actions.rows(), p.actions.cols()};
  nlohmann::json acts = nlohmann::json::array();
  for (Eigen::Index i = 0; i < p.actions.rows(); ++i) {
    std::vector<double> row(p.actions.cols());
    for (Eigen::Index k = 0; k < p.actions.cols(); ++k) row[k] = p.actions(i, k);
    acts.push_back(row);
  }
  j["actions"] = acts;
  nlohmann::json wps = nlohmann::json::array();
  for (const auto& w : p.waypoints) {
    const auto f = w.flat();
    wps.push_back(std::vector<float>(f.data(), f.data() + f.size()));
  }
  j["waypoints"] = wps;
  if (!p.waypoints.empty()) j["waypoint_shape"] = {p.waypoints.front().tokens(), p.waypoints.front().dim()};
  j["mode"] = to_string(p.mode);
  j["confidence"] = p.confidence;
  j["timings_ms"] = {{"queue", r.queue_ms},          {"decode", r.decode_ms},       {"encode", p.timings.encode_ms},
                     {"path", p.timings.path_ms},    {"head", p.timings.head_ms},   {"refine", p.timings.refine_ms},
                     {"plan", p.timings.total_ms},   {"service", r.service_ms},     {"round_trip", r.round_trip_ms}};
  return j;
}

void run_request(const RequestArgs& a, const GlobalOptions& g) {
  if (!a.out.empty()) check_outputs({a.out}, a.force);  // refused before asking the service
  service::PlanRequestData req;
  req.model = a.model;
  try {
    req.start = service::ImageData::from_file(a.start);
    req.goal = service::ImageData::from_file(a.goal);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  req.options = a.options;
  try {  // the names the service would refuse, refused as it would (the same one-line reason)
    if (!a.planner.empty()) req.options.path_planner = parse_path_planner(a.planner);
    if (!a.search.empty()) req.options.search = parse_plan_search(a.search);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("request rejected: ") + e.what());
  }
  req.options.refine = !a.no_refine;
  req.return_waypoints = !a.no_waypoints;
  service::ClientOptions co;
  co.domain = a.domain;
  co.timeout = std::chrono::milliseconds(a.timeout_ms);
  co.security.dir = a.security;
  if (co.security.enabled()) {  // a bad identity directory is the user's error (exit 2), named
    try {
      service::resolve_security_files(co.security);
    } catch (const std::runtime_error& e) {
      throw UsageError(e.what());
    }
  }
  service::PlanClient client(co);
  const service::PlanReplyData r = client.plan(req);
  const nlohmann::json j = reply_json(r);
  if (!a.out.empty()) write_text_atomic(a.out, j.dump(2) + "\n", a.force);
  if (g.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("status: %s%s%s\n", service::to_string(r.status), r.message.empty() ? "" : " - ", r.message.c_str());
    if (r) {
      std::printf("actions: %ld x %ld (chunk %d), %zu waypoints, mode %s, confidence %.3f\n",
                  static_cast<long>(r.result.actions.rows()), static_cast<long>(r.result.actions.cols()),
                  r.result.chunk, r.result.waypoints.size(), to_string(r.result.mode), r.result.confidence);
      std::printf("model hash: %s  service: %s\n", r.model_hash.c_str(), r.service_id.c_str());
    }
    std::printf("timings: queue %.2f ms, decode %.2f ms, plan %.2f ms, service %.2f ms, round trip %.2f ms\n",
                r.queue_ms, r.decode_ms, r.result.timings.total_ms, r.service_ms, r.round_trip_ms);
  }
  if (r.status == service::ReplyStatus::kInvalidRequest) throw UsageError("request rejected: " + r.message);
  if (!r) throw CommandFailed(std::string("no plan: ") + service::to_string(r.status) + ": " + r.message);
}

}  // namespace

void add_request_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<RequestArgs>();
  CLI::App* c = app.add_subcommand("request", "Ask a running `stamo serve` for a plan over DDS");
  c->add_option("--model", a->model, "Model name (see `stamo status`)")->required();
  c->add_option("--start", a->start, "Start image (PNG/JPEG)")->required()->check(CLI::ExistingFile);
  c->add_option("--goal", a->goal, "Goal image (PNG/JPEG)")->required()->check(CLI::ExistingFile);
  c->add_option("--domain", a->domain, "DDS domain id (default: CYCLONEDDS_URI's)");
  c->add_option("--security", a->security,
                "DDS Security identity directory (e.g. OUT_DIR/client of scripts/make-security.sh; docs/security.md)");
  c->add_option("--timeout-ms", a->timeout_ms, "Give up after this long (default 10000)")->check(CLI::PositiveNumber);
  c->add_option("--deadline-ms", a->options.deadline_ms,
                "Planning deadline at the service, from arrival (0: the service's maximum planning time, which "
                "also caps larger values)")
      ->check(CLI::NonNegativeNumber);
  c->add_option("--max-waypoints", a->options.max_waypoints,
                "Upper bound on segments K (at most the service's max_waypoints, 256 by default)")
      ->check(CLI::PositiveNumber);
  c->add_option("--planner", a->planner,
                "Latent path planner: roadmap (default; also \"\"), rrtconnect, prm, bitstar, none");
  c->add_option("--head", a->options.head, "Action head: linear, mlp, or empty for the bundle's default");
  c->add_option("--search", a->search,
                "After the head: none, cem (through the bundle's latent dynamics), or empty for the bundle's default");
  c->add_option("--seed", a->options.seed, "Seed for sampling planners");
  c->add_flag("--no-refine", a->no_refine, "Skip the NLopt refinement");
  c->add_flag("--no-waypoints", a->no_waypoints, "Do not return the latent waypoints");
  c->add_option("--out", a->out, "Also write the JSON reply to this file (refused if it exists, unless --force)");
  add_force_flag(c, a->force);
  c->callback([a, &g] { run_request(*a, g); });
}

}  // namespace stamo::cli
