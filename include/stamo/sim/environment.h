#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

namespace stamo::sim {

/// Bounds and meaning of an environment's action vector. Actions outside
/// [low, high] are clipped element-wise by Environment::step.
struct ActionSpec {
  int dim = 0;
  Eigen::VectorXd low;
  Eigen::VectorXd high;
  std::vector<std::string> meaning;  ///< one entry per element, e.g. "dx [m]"
  double control_hz = 10.0;          ///< environment steps per second
};

/// Seeded visual variation (table colour, light direction, camera jitter, one
/// moving distractor). It never changes the physics: the same seed and
/// actions give identical states with it on or off.
struct VisualVariation {
  bool enabled = false;
  uint64_t seed = 0;
};

/// Options fixed when an environment is made.
struct EnvOptions {
  VisualVariation variation;
  int max_episode_steps = 0;  ///< 0: the environment's default
  /// Throws std::invalid_argument naming the value: max_episode_steps must be >= 0.
  void validate() const;
};

/// What a rendered frame looks like. Images are RGB (not BGR), CV_8UC3.
struct RenderOptions {
  int width = 64;
  int height = 64;
  std::string camera = "top";  ///< every environment has "top"
  /// Anti-aliasing: the scene is drawn at supersample x the size and area-averaged
  /// down (1 = off, at most 4). Cheaper than GL multisampling on llvmpipe.
  int supersample = 2;
  /// Throws std::invalid_argument naming the value: width and height in [1, 4096], supersample in
  /// [1, 4] (the camera is checked by the environment that renders).
  void validate() const;
};

/// Result of one Environment::step.
struct StepResult {
  bool success = false;    ///< the episode goal is reached after this step
  bool truncated = false;  ///< the step budget is used up
};

/// A built-in MuJoCo task. Deterministic for a seed. Not thread-safe: one
/// environment (and its GL context) per thread.
class Environment {
 public:
  virtual ~Environment() = default;

  /// Registered name ("reach", "push_cube", "wall", "point_maze").
  virtual std::string name() const = 0;
  virtual ActionSpec action_spec() const = 0;
  /// Names of the entries of state(), e.g. {"ee_x","ee_y","ee_z"}.
  virtual std::vector<std::string> state_names() const = 0;
  /// Indices into state() of the task-relevant positions the goal is judged on.
  virtual std::vector<int> goal_indices() const = 0;
  /// Success threshold on the distance over goal_indices() (metres or units).
  virtual double success_threshold() const = 0;
  /// Default number of steps of an episode.
  virtual int max_episode_steps() const = 0;

  /// Samples an initial state and an episode goal from `seed`.
  virtual void reset(uint64_t seed) = 0;
  /// Applies one (clipped) action and advances the physics by one control step.
  virtual StepResult step(const Eigen::VectorXd& action) = 0;
  /// The full simulator state that matters for the task (positions, velocities).
  virtual Eigen::VectorXd state() const = 0;
  /// Puts the simulator in `state` (as returned by state()); used to render goals.
  virtual void set_state(const Eigen::VectorXd& state) = 0;
  /// Renders the current scene headless (offscreen, CPU).
  virtual cv::Mat render(const RenderOptions& options = {}) = 0;

  /// The goal state of the current episode (a full state vector).
  virtual Eigen::VectorXd goal() const = 0;
  virtual void set_goal(const Eigen::VectorXd& goal_state) = 0;
  /// Samples a reachable goal state with the environment's own sampler.
  virtual Eigen::VectorXd sample_goal(std::mt19937_64& rng) const = 0;
  /// Whether the current state is within success_threshold() of `goal_state`.
  virtual bool success(const Eigen::VectorXd& goal_state) const = 0;
  bool success() const { return success(goal()); }
  /// Steps taken since the last reset.
  virtual int steps() const = 0;
};

/// A policy acting in an environment; it may read the environment's state and goal.
class Policy {
 public:
  virtual ~Policy() = default;
  virtual Eigen::VectorXd act(const Environment& env) = 0;
  virtual void reset() {}
};

/// Names of the built-in environments.
std::vector<std::string> environment_names();

/// Makes a built-in environment; throws std::invalid_argument naming the
/// unknown name and the known ones.
std::unique_ptr<Environment> make_environment(const std::string& name, const EnvOptions& options = {});

/// Makes a policy: "expert" (scripted, with Gaussian action noise of std
/// `noise` relative to the action range) or "random" (uniform in bounds).
std::unique_ptr<Policy> make_policy(const Environment& env, const std::string& kind, double noise,
                                    uint64_t seed);

}  // namespace stamo::sim
