// A standalone C++ client of the StaMo planning service (`stamo serve`):
// sends a start and a goal image, prints the plan.
//
//   dds_client --model NAME --start a.png --goal b.png [--domain N] [--timeout-ms T] [--security DIR]
//
// --security DIR: DDS Security with the identity in DIR (e.g. OUT/client of
// scripts/make-security.sh), against a `stamo serve --security OUT/planner`.
// Uses the client library (include/stamo/service/plan_client.h): it waits
// until both topics are matched, re-sends an unanswered request, correlates
// replies by header, and is safe to call from several threads.
#include <cstdio>
#include <cstring>
#include <string>

#include "stamo/service/plan_client.h"

int main(int argc, char** argv) {
  using namespace stamo::service;
  std::string model, start, goal, security;
  int domain = -1, timeout_ms = 10000;
  const char* usage =
      "usage: %s --model NAME --start a.png --goal b.png [--domain N] [--timeout-ms T] [--security DIR]\n";
  for (int i = 1; i < argc; ++i)
    if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
      std::printf(usage, argv[0]);
      return 0;
    }
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--model")) model = argv[i + 1];
    else if (!std::strcmp(argv[i], "--start")) start = argv[i + 1];
    else if (!std::strcmp(argv[i], "--goal")) goal = argv[i + 1];
    else if (!std::strcmp(argv[i], "--domain")) domain = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--timeout-ms")) timeout_ms = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--security")) security = argv[i + 1];
    else {
      std::fprintf(stderr, "unknown option '%s'\n", argv[i]);
      std::fprintf(stderr, usage, argv[0]);
      return 2;
    }
  }
  if (model.empty() || start.empty() || goal.empty() || timeout_ms <= 0) {
    std::fprintf(stderr, usage, argv[0]);
    return 2;
  }
  try {
    PlanRequestData req;
    req.model = model;
    req.start = ImageData::from_file(start);  // PNG/JPEG bytes, decoded by the service
    req.goal = ImageData::from_file(goal);
    req.options.max_waypoints = 8;

    ClientOptions opt;
    opt.domain = domain;
    opt.timeout = std::chrono::milliseconds(timeout_ms);
    opt.security.dir = security;  // empty: no DDS Security
    PlanClient client(opt);
    const PlanReplyData reply = client.plan(req);
    if (!reply) {
      std::fprintf(stderr, "no plan: %s: %s\n", to_string(reply.status), reply.message.c_str());
      return reply.status == ReplyStatus::kInvalidRequest ? 2 : 1;
    }
    const auto& a = reply.result.actions;
    std::printf("%ld actions x %ld (chunk %d), confidence %.3f, round trip %.2f ms, service %s\n",
                static_cast<long>(a.rows()), static_cast<long>(a.cols()), reply.result.chunk,
                reply.result.confidence, reply.round_trip_ms, reply.service_id.c_str());
    for (Eigen::Index i = 0; i < a.rows(); ++i) {
      for (Eigen::Index j = 0; j < a.cols(); ++j) std::printf("%s% .5f", j ? " " : "", a(i, j));
      std::printf("\n");
    }
    return 0;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "internal error: %s\n", e.what());
    return 1;
  }
}
