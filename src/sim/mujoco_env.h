#pragma once

#include <memory>
#include <random>
#include <string>
#include <vector>

#include "mujoco_util.h"
#include "renderer.h"
#include "stamo/sim/environment.h"

namespace stamo::sim {

/// What a concrete MuJoCo task fixes: its name, model, state layout, action bounds.
/// The first `action dim` joints of the model are the actuated position DOFs; action i
/// is a delta of joint i's position, and the servo target qpos[i] + a[i] is clipped to
/// [target_low[i], target_high[i]] (the workspace).
struct TaskSpec {
  std::string name;
  std::vector<std::string> state_names;  ///< qpos names then qvel names
  std::vector<int> goal_indices;
  double success_threshold = 0.0;
  int max_episode_steps = 100;
  ActionSpec action;
  Eigen::VectorXd target_low;
  Eigen::VectorXd target_high;
  std::string table_geom = "table";  ///< the geom recoloured by visual variation
  Eigen::Vector2d distractor_center = Eigen::Vector2d::Zero();  ///< centre of the distractor's path (x, y)
  double distractor_radius = 0.15;                              ///< radius of that path [m]
  double distractor_z = 0.0;                                    ///< height of the table surface [m]
  double distractor_size = 0.03;                                ///< half-width of the square patch [m]
};

/// Common machinery of the built-in tasks: MuJoCo model and data, clipped delta-position
/// control through position servos, exact state save/restore, headless rendering,
/// seeded visual variation. State = [qpos, qvel]. Warm-starting of the constraint solver is
/// off in every model, so the state vector alone determines the future (set_state(s) then
/// step gives the same result as reaching s by stepping).
class MujocoEnv : public Environment {
 public:
  MujocoEnv(TaskSpec spec, const EnvOptions& options);
  ~MujocoEnv() override;

  std::string name() const override { return spec_.name; }
  ActionSpec action_spec() const override { return spec_.action; }
  std::vector<std::string> state_names() const override { return spec_.state_names; }
  std::vector<int> goal_indices() const override { return spec_.goal_indices; }
  double success_threshold() const override { return spec_.success_threshold; }
  int max_episode_steps() const override { return max_steps_; }

  void reset(uint64_t seed) override;
  StepResult step(const Eigen::VectorXd& action) override;
  Eigen::VectorXd state() const override;
  void set_state(const Eigen::VectorXd& state) override;
  cv::Mat render(const RenderOptions& options = {}) override;

  Eigen::VectorXd goal() const override { return goal_; }
  void set_goal(const Eigen::VectorXd& goal_state) override;
  using Environment::success;
  bool success(const Eigen::VectorXd& goal_state) const override;
  int steps() const override { return steps_; }

  /// Number of physics steps per control step.
  int substeps() const { return substeps_; }

 protected:
  /// Writes a sampled initial configuration into qpos (qvel is zero).
  virtual void sample_initial(std::mt19937_64& rng) = 0;
  /// Adds task-specific visual-only geoms (e.g. a drop shadow) to the scene.
  virtual void decorate(mjvScene_& /*scene*/) const {}
  /// Checks a state or goal vector: size and finiteness; throws std::invalid_argument.
  void check_state(const Eigen::VectorXd& s, const char* what) const;

  mjModel_* model() const { return model_.get(); }
  mjData_* data() const { return data_.get(); }
  const TaskSpec& spec() const { return spec_; }

 private:
  struct Variation;
  void sample_variation(uint64_t episode_seed);
  void apply_variation(mjvScene_& scene) const;

  TaskSpec spec_;
  EnvOptions options_;
  ModelPtr model_;
  DataPtr data_;
  std::unique_ptr<Renderer> renderer_;
  std::unique_ptr<Variation> variation_;
  Eigen::VectorXd goal_;
  int steps_ = 0;
  int substeps_ = 1;
  int max_steps_ = 100;
  int table_geom_ = -1;
};

/// Samples uniformly in [lo, hi].
double uniform(std::mt19937_64& rng, double lo, double hi);

}  // namespace stamo::sim
