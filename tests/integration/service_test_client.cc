// A client process for the service integration tests: sends N plan requests
// for the test backend (images vary with the sequence number), checks that
// each reply carries its own header and equals the in-process plan bit for
// bit, and prints one JSON line with the counts (foreign: replies carrying
// another client's guid, 0 when the routing works). Usage:
//   service_test_client --domain N --requests R [--model NAME] [--timeout-ms T]
//                       [--security DIR] [--guid G] [--digest] [--models A,B,...]
// --models: request i asks for model i mod n of the list (instead of --model);
// the line then has "by": {"<service_id>:<model>": replies, ...} (who answered what)
// and "failovers" (requests moved to another replica).
// --digest adds "digest": a hash of every reply's actions, waypoints and
// confidence bytes (to compare plans across runs). A client that cannot be
// created (e.g. refused by DDS Security) prints one error line, exit code 3.
#include <cstdio>
#include <map>
#include <sstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "stamo/service/plan_backend.h"
#include "stamo/service/plan_client.h"

namespace {
cv::Mat gradient(int shift) {
  cv::Mat m(64, 64, CV_8UC3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) m.at<cv::Vec3b>(y, x) = cv::Vec3b((x + shift) * 3, y * 4, (x * y + shift) % 251);
  return m;
}

/// FNV-1a over raw bytes.
void fnv(uint64_t& h, const void* p, size_t n) {
  const auto* b = static_cast<const unsigned char*>(p);
  for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace stamo::service;
  int domain = -1, requests = 1, timeout_ms = 20000;
  std::string model = "test";
  std::vector<std::string> models;
  ClientOptions co;
  bool digest = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--digest") {
      digest = true;
      continue;
    }
    if (i + 1 >= argc) break;
    const char* v = argv[++i];
    if (a == "--domain") domain = std::stoi(v);
    else if (a == "--requests") requests = std::stoi(v);
    else if (a == "--model") model = v;
    else if (a == "--models") {
      std::stringstream ss(v);
      for (std::string m; std::getline(ss, m, ',');) models.push_back(m);
    }
    else if (a == "--timeout-ms") timeout_ms = std::stoi(v);
    else if (a == "--security") co.security.dir = v;
    else if (a == "--guid") co.guid = std::stoull(v, nullptr, 0);
  }
  co.domain = domain;
  co.timeout = std::chrono::milliseconds(timeout_ms);
  std::unique_ptr<PlanClient> owned;
  try {
    owned = std::make_unique<PlanClient>(co);
  } catch (const std::exception& e) {
    std::printf("{\"error\":\"%s\"}\n", e.what());
    std::fprintf(stderr, "service_test_client: error: %s\n", e.what());
    return 3;
  }
  PlanClient& client = *owned;
  uint64_t hash = 1469598103934665603ull;
  if (models.empty()) models.push_back(model);
  std::map<std::string, std::shared_ptr<const PlanBackend>> local;
  for (const auto& m : models) local[m] = make_test_backend({.name = m});
  std::map<std::string, int> by;
  int ok = 0, wrong_header = 0, mismatch = 0, failed = 0;
  for (int i = 0; i < requests; ++i) {
    PlanRequestData q;
    q.model = models[static_cast<size_t>(i) % models.size()];
    const cv::Mat s = gradient(i % 13), g = gradient(20 + i % 7);
    q.start = ImageData::png(s);
    q.goal = ImageData::png(g);
    const PlanReplyData r = client.plan(q);
    ++by[r.service_id + ":" + q.model];
    if (r.guid != client.guid() || r.seq != i + 1) ++wrong_header;
    if (digest && r.status == ReplyStatus::kOk) {
      fnv(hash, r.result.actions.data(), sizeof(double) * static_cast<size_t>(r.result.actions.size()));
      for (const auto& w : r.result.waypoints) {
        const Eigen::VectorXf f = w.flat();
        fnv(hash, f.data(), sizeof(float) * static_cast<size_t>(f.size()));
      }
      fnv(hash, &r.result.confidence, sizeof r.result.confidence);
    }
    if (r.status != ReplyStatus::kOk) {
      ++failed;
      std::fprintf(stderr, "request %d: %s %s\n", i + 1, to_string(r.status), r.message.c_str());
      continue;
    }
    PlanInput in;
    in.start_image = s;
    in.goal_image = g;
    const stamo::PlanResult want = local[q.model]->plan(in);
    if (want.actions.rows() != r.result.actions.rows() || !(want.actions.array() == r.result.actions.array()).all()) {
      ++mismatch;
    } else {
      ++ok;
    }
  }
  std::printf("{\"ok\":%d,\"wrong_header\":%d,\"mismatch\":%d,\"failed\":%d,\"resends\":%llu,\"unmatched\":%llu,"
              "\"failovers\":%llu,\"by\":{",
              ok, wrong_header, mismatch, failed, static_cast<unsigned long long>(client.resends()),
              static_cast<unsigned long long>(client.unmatched_replies()),
              static_cast<unsigned long long>(client.failovers()));
  bool first = true;
  for (const auto& [k, n] : by) {
    std::printf("%s\"%s\":%d", first ? "" : ",", k.c_str(), n);
    first = false;
  }
  std::printf("}");
  if (digest) std::printf(",\"digest\":\"%016llx\"", static_cast<unsigned long long>(hash));
  // "foreign" last: tests look for "foreign":0}
  std::printf(",\"foreign\":%llu}\n", static_cast<unsigned long long>(client.foreign_replies()));
  return (ok == requests) ? 0 : 1;
}
