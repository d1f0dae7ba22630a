// A client process for the service integration tests: sends N plan requests
// for the test backend (images vary with the sequence number), checks that
// each reply carries its own header and equals the in-process plan bit for
// bit, and prints one JSON line with the counts (foreign: replies carrying
// another client's guid, 0 when the routing works). Usage:
//   service_test_client --domain N --requests R [--model NAME] [--timeout-ms T]
#include <cstdio>
#include <string>

#include "stamo/service/plan_backend.h"
#include "stamo/service/plan_client.h"

namespace {
cv::Mat gradient(int shift) {
  cv::Mat m(64, 64, CV_8UC3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) m.at<cv::Vec3b>(y, x) = cv::Vec3b((x + shift) * 3, y * 4, (x * y + shift) % 251);
  return m;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace stamo::service;
  int domain = -1, requests = 1, timeout_ms = 20000;
  std::string model = "test";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--domain") domain = std::stoi(argv[i + 1]);
    else if (a == "--requests") requests = std::stoi(argv[i + 1]);
    else if (a == "--model") model = argv[i + 1];
    else if (a == "--timeout-ms") timeout_ms = std::stoi(argv[i + 1]);
  }
  ClientOptions co;
  co.domain = domain;
  co.timeout = std::chrono::milliseconds(timeout_ms);
  PlanClient client(co);
  auto local = make_test_backend({.name = model});
  int ok = 0, wrong_header = 0, mismatch = 0, failed = 0;
  for (int i = 0; i < requests; ++i) {
    PlanRequestData q;
    q.model = model;
    const cv::Mat s = gradient(i % 13), g = gradient(20 + i % 7);
    q.start = ImageData::png(s);
    q.goal = ImageData::png(g);
    const PlanReplyData r = client.plan(q);
    if (r.guid != client.guid() || r.seq != i + 1) ++wrong_header;
    if (r.status != ReplyStatus::kOk) {
      ++failed;
      std::fprintf(stderr, "request %d: %s %s\n", i + 1, to_string(r.status), r.message.c_str());
      continue;
    }
    PlanInput in;
    in.start_image = s;
    in.goal_image = g;
    const stamo::PlanResult want = local->plan(in);
    if (want.actions.rows() != r.result.actions.rows() || !(want.actions.array() == r.result.actions.array()).all()) {
      ++mismatch;
    } else {
      ++ok;
    }
  }
  std::printf("{\"ok\":%d,\"wrong_header\":%d,\"mismatch\":%d,\"failed\":%d,\"resends\":%llu,\"unmatched\":%llu,"
              "\"foreign\":%llu}\n",
              ok, wrong_header, mismatch, failed, static_cast<unsigned long long>(client.resends()),
              static_cast<unsigned long long>(client.unmatched_replies()),
              static_cast<unsigned long long>(client.foreign_replies()));
  return (ok == requests) ? 0 : 1;
}
