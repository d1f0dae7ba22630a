// The deterministic synthetic backend (see plan_backend.h).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <thread>

#include "stamo/service/plan_backend.h"
#include "stamo/common/timing.h"

namespace stamo::service {
namespace {

using Clock = std::chrono::steady_clock;

}  // namespace

void TestBackendOptions::validate() const {
  if (name.empty()) throw std::invalid_argument("test backend: empty name");
  if (tokens < 1 || dim < 1 || action_dim < 1 || chunk < 1 || width < 1 || height < 1 || width > 4096 || height > 4096)
    throw std::invalid_argument("test backend '" + name + "': sizes must be positive (width and height at most 4096)");
  if (!(delay_ms >= 0 && delay_ms <= 3.6e6))
    throw std::invalid_argument("test backend '" + name + "': delay_ms must be in [0, 3.6e6], got " + std::to_string(delay_ms));
}

namespace {

class TestBackend final : public PlanBackend {
 public:
  explicit TestBackend(const TestBackendOptions& o) : o_(o) {
    o.validate();
    desc_.name = o.name;
    desc_.environment = "synthetic";
    desc_.width = o.width;
    desc_.height = o.height;
    desc_.tokens = o.tokens;
    desc_.dim = o.dim;
    char buf[64];
    std::snprintf(buf, sizeof buf, "test-%dx%d-%dx%d-a%d-k%d", o.width, o.height, o.tokens, o.dim,
                  o.action_dim, o.chunk);
    desc_.hash = buf;
  }

  const ModelDescription& description() const override { return desc_; }

  PlanResult plan(const PlanInput& in) const override {
    const auto t0 = Clock::now();
    PlanResult r;
    LatentState z0, zg;
    if (in.has_images()) {
      for (const cv::Mat* m : {&in.start_image, &in.goal_image}) {
        if (m->empty() || m->type() != CV_8UC3 || m->cols != o_.width || m->rows != o_.height) {
          r.status = PlanStatus::kInvalidInput;
          r.message = "test backend expects " + std::to_string(o_.width) + "x" +
                      std::to_string(o_.height) + " RGB8 images";
          return r;
        }
      }
      z0 = encode(in.start_image);
      zg = encode(in.goal_image);
    } else {
      z0 = in.start_latent;
      zg = in.goal_latent;
    }
    r.timings.encode_ms = ms_since(t0);
    if (z0.tokens() != o_.tokens || z0.dim() != o_.dim || zg.tokens() != o_.tokens ||
        zg.dim() != o_.dim || !z0.all_finite() || !zg.all_finite()) {
      r.status = PlanStatus::kInvalidInput;
      r.message = "test backend expects finite " + std::to_string(o_.tokens) + "x" +
                  std::to_string(o_.dim) + " latents";
      return r;
    }
    if (!o_.throw_message.empty()) throw std::runtime_error(o_.throw_message);
    if (o_.delay_ms > 0) {
      double sleep_ms = o_.delay_ms;
      const double left = in.options.deadline_ms - ms_since(t0);
      if (o_.honour_deadline && in.options.deadline_ms > 0 && left < sleep_ms) sleep_ms = std::max(0.0, left);
      std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(sleep_ms));
      if (sleep_ms < o_.delay_ms) {
        r.status = PlanStatus::kDeadlineExceeded;
        r.message = "test backend: deadline of " + std::to_string(in.options.deadline_ms) + " ms reached after " +
                    std::to_string(ms_since(t0)) + " ms of a " + std::to_string(o_.delay_ms) + " ms plan";
        r.timings.total_ms = ms_since(t0);
        return r;
      }
    }
    const auto t1 = Clock::now();
    const int segments = std::clamp(in.options.max_waypoints, std::max(1, in.options.min_waypoints), 8);
    r.waypoints = interpolate(z0, zg, segments);
    r.timings.path_ms = ms_since(t1);
    const auto t2 = Clock::now();
    r.chunk = o_.chunk;
    r.actions.resize(segments * o_.chunk, o_.action_dim);
    for (int s = 0; s < segments; ++s) {
      const Eigen::VectorXf dz = r.waypoints[s].motion_to(r.waypoints[s + 1]).flat();
      for (int j = 0; j < o_.chunk; ++j) {
        for (int a = 0; a < o_.action_dim; ++a) {
          const double v = static_cast<double>(dz[(a + j) % dz.size()]) * (1.0 + 0.25 * j) +
                           1e-3 * static_cast<double>(in.options.seed % 7);
          r.actions(s * o_.chunk + j, a) = std::clamp(v, -1.0, 1.0);
        }
      }
    }
    r.timings.head_ms = ms_since(t2);
    r.mode = PathMode::kStraight;
    r.confidence = 1.0 / (1.0 + static_cast<double>(z0.distance(zg)));
    r.timings.total_ms = ms_since(t0);
    if (in.options.deadline_ms > 0 && r.timings.total_ms > in.options.deadline_ms) {
      r.status = PlanStatus::kDeadlineExceeded;
      r.message = "planning took " + std::to_string(r.timings.total_ms) + " ms, deadline " +
                  std::to_string(in.options.deadline_ms) + " ms";
      return r;
    }
    r.status = PlanStatus::kOk;
    return r;
  }

 private:
  /// Block means: token t, entry d -> mean of channel d%3 over cell (t, d) of a
  /// tokens x dim grid laid over the image.
  LatentState encode(const cv::Mat& rgb) const {
    LatentState z(o_.tokens, o_.dim);
    for (int t = 0; t < o_.tokens; ++t) {
      const int y0 = t * rgb.rows / o_.tokens, y1 = (t + 1) * rgb.rows / o_.tokens;
      for (int d = 0; d < o_.dim; ++d) {
        const int x0 = d * rgb.cols / o_.dim, x1 = std::max(x0 + 1, (d + 1) * rgb.cols / o_.dim);
        double sum = 0;
        int n = 0;
        for (int y = y0; y < std::max(y1, y0 + 1); ++y) {
          const uint8_t* row = rgb.ptr<uint8_t>(y);
          for (int x = x0; x < x1; ++x, ++n) sum += row[3 * x + d % 3];
        }
        z.matrix()(t, d) = static_cast<float>(sum / (255.0 * std::max(n, 1)));
      }
    }
    return z;
  }

  TestBackendOptions o_;
  ModelDescription desc_;
};

}  // namespace

std::shared_ptr<const PlanBackend> make_test_backend(const TestBackendOptions& options) {
  return std::make_shared<TestBackend>(options);
}

TestBackendOptions parse_test_backend_spec(const std::string& spec) {
  TestBackendOptions o;
  const auto colon = spec.find(':');
  o.name = spec.substr(0, colon);
  if (o.name.empty()) throw std::invalid_argument("test backend spec '" + spec + "': empty name");
  if (colon != std::string::npos) {
    std::string rest = spec.substr(colon + 1);
    const auto colon2 = rest.find(':');
    if (colon2 != std::string::npos) {
      if (rest.substr(colon2 + 1) != "stubborn") {
        throw std::invalid_argument("test backend spec '" + spec + "': expected NAME[:DELAY_MS[:stubborn]]");
      }
      o.honour_deadline = false;
      rest = rest.substr(0, colon2);
    }
    try {
      size_t used = 0;
      o.delay_ms = std::stod(rest, &used);
      if (used != rest.size() || !(o.delay_ms >= 0) || o.delay_ms > 3.6e6) throw std::invalid_argument("");
    } catch (const std::exception&) {
      throw std::invalid_argument("test backend spec '" + spec + "': expected NAME[:DELAY_MS[:stubborn]]");
    }
  }
  return o;
}

}  // namespace stamo::service
