#pragma once

#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "stamo/latent/latent_state.h"
#include "stamo/models/plan.h"

namespace stamo::service {

/// What one planning request hands a backend: two RGB images (CV_8UC3, RGB
/// order, the model's input size) or, when both images are empty, two latents.
struct PlanInput {
  cv::Mat start_image, goal_image;
  LatentState start_latent, goal_latent;
  PlanOptions options;
  bool has_images() const { return !start_image.empty(); }
};

/// What a backend serves (published by `stamo serve` for `stamo status`).
struct ModelDescription {
  std::string name;         ///< the name clients ask for (bundle directory name)
  std::string hash;         ///< content hash of the model (hex)
  std::string environment;  ///< environment the bundle was trained on
  int width = 64, height = 64;  ///< input image size
  int tokens = 2, dim = 0;      ///< latent shape T x D
};

/// One servable model. plan() is const and thread-safe: the service calls it
/// from several workers at once. Expected failures are PlanResult statuses,
/// not exceptions (an exception becomes STATUS_INTERNAL_ERROR).
class PlanBackend {
 public:
  virtual ~PlanBackend() = default;
  virtual const ModelDescription& description() const = 0;
  virtual PlanResult plan(const PlanInput& input) const = 0;
};

/// Backends by model name.
class BackendRegistry {
 public:
  /// Throws std::invalid_argument if the name is empty or already taken.
  void add(std::shared_ptr<const PlanBackend> backend);
  /// nullptr if unknown.
  std::shared_ptr<const PlanBackend> find(const std::string& name) const;
  std::vector<std::string> names() const;
  std::vector<ModelDescription> descriptions() const;
  bool empty() const { return backends_.empty(); }
  size_t size() const { return backends_.size(); }

 private:
  std::map<std::string, std::shared_ptr<const PlanBackend>> backends_;
};

/// Options of the deterministic synthetic backend.
struct TestBackendOptions {
  std::string name = "test";
  int width = 64, height = 64;
  int tokens = 2, dim = 8;
  int action_dim = 2;
  int chunk = 4;
  double delay_ms = 0;  ///< sleep this long in every plan() (deadline / queue tests)
  /// Wake early at options.deadline_ms and answer kDeadlineExceeded (as a
  /// planner that honours deadlines does); false: sleep the whole delay.
  bool honour_deadline = true;
  /// Non-empty: plan() throws std::runtime_error with this message (tests of
  /// the service's handling of a failing backend).
  std::string throw_message = "";
  /// Throws std::invalid_argument naming the backend: a non-empty name, every size >= 1 (width and
  /// height at most 4096), delay_ms in [0, 3.6e6].
  void validate() const;
};

/// A deterministic backend for testing the service without a trained model:
/// "encodes" an image as block means of its pixels (tokens x dim), interpolates
/// min(max_waypoints, 8) segments and derives actions from the latent motion.
/// Same input, same output, bit for bit; honours options.deadline_ms (the
/// delay ends early at the deadline unless honour_deadline is false).
std::shared_ptr<const PlanBackend> make_test_backend(const TestBackendOptions& options = {});

/// Parses "NAME[:DELAY_MS[:stubborn]]" (the --test-backend flag) into
/// options; "stubborn" sets honour_deadline = false. Throws
/// std::invalid_argument naming the text.
TestBackendOptions parse_test_backend_spec(const std::string& spec);

}  // namespace stamo::service
