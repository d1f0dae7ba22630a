#include "mujoco_env.h"

#include <mujoco/mujoco.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace stamo::sim {

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

namespace {

std::string format_vector(const Eigen::VectorXd& v) {
  std::ostringstream os;
  os << "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) os << (i ? ", " : "") << v[i];
  os << "]";
  return os.str();
}

// HSV (h in [0, 1)) to RGB.
void hsv_to_rgb(double h, double s, double v, float* rgb) {
  const double i = std::floor(h * 6.0);
  const double f = h * 6.0 - i;
  const double p = v * (1 - s), q = v * (1 - f * s), t = v * (1 - (1 - f) * s);
  double r = v, g = t, b = p;
  switch (static_cast<int>(i) % 6) {
    case 0: r = v, g = t, b = p; break;
    case 1: r = q, g = v, b = p; break;
    case 2: r = p, g = v, b = t; break;
    case 3: r = p, g = q, b = v; break;
    case 4: r = t, g = p, b = v; break;
    default: r = v, g = p, b = q; break;
  }
  rgb[0] = static_cast<float>(r);
  rgb[1] = static_cast<float>(g);
  rgb[2] = static_cast<float>(b);
}

}  // namespace

/// Rendering-only parameters drawn from (variation seed, episode seed) at every reset.
struct MujocoEnv::Variation {
  float table_rgba[4] = {0, 0, 0, 1};
  double light_dir[3] = {0, 0, -1};
  double light_gain = 1.0;
  double camera_offset[3] = {0, 0, 0};
  double camera_roll = 0.0;  // radians, about the viewing direction
  double distractor_phase = 0.0;
  double distractor_speed = 0.0;  // radians per control step
  float distractor_rgba[4] = {0, 0, 0, 1};
};

MujocoEnv::MujocoEnv(TaskSpec spec, const EnvOptions& options)
    : spec_(std::move(spec)), options_(options), model_(load_builtin_model(spec_.name)), data_(nullptr) {
  options.validate();
  max_steps_ = options.max_episode_steps > 0 ? options.max_episode_steps : spec_.max_episode_steps;
  data_.reset(mj_makeData(model_.get()));
  const mjModel* m = model_.get();
  if (m->nu != spec_.action.dim || static_cast<int>(spec_.state_names.size()) != m->nq + m->nv)
    throw std::logic_error("model " + spec_.name + " does not match its task spec");
  substeps_ = std::max(1, static_cast<int>(std::lround(1.0 / (spec_.action.control_hz * m->opt.timestep))));
  table_geom_ = mj_name2id(m, mjOBJ_GEOM, spec_.table_geom.c_str());
  goal_ = Eigen::VectorXd::Zero(m->nq + m->nv);
  if (options_.variation.enabled) variation_ = std::make_unique<Variation>();
  mj_forward(model_.get(), data_.get());
}

MujocoEnv::~MujocoEnv() = default;

void MujocoEnv::check_state(const Eigen::VectorXd& s, const char* what) const {
  const int n = model_->nq + model_->nv;
  if (s.size() != n)
    throw std::invalid_argument(std::string(what) + " for environment '" + spec_.name + "' must have " +
                                std::to_string(n) + " entries, got " + std::to_string(s.size()));
  if (!s.allFinite())
    throw std::invalid_argument(std::string(what) + " for environment '" + spec_.name +
                                "' contains NaN or inf: " + format_vector(s));
}

void MujocoEnv::reset(uint64_t seed) {
  mjModel* m = model_.get();
  mjData* d = data_.get();
  mj_resetData(m, d);
  std::mt19937_64 rng(seed);
  sample_initial(rng);
  for (int i = 0; i < m->nu; ++i) d->ctrl[i] = d->qpos[m->jnt_qposadr[i]];
  mj_forward(m, d);
  goal_ = sample_goal(rng);
  steps_ = 0;
  sample_variation(seed);
}

StepResult MujocoEnv::step(const Eigen::VectorXd& action) {
  const ActionSpec& a = spec_.action;
  if (action.size() != a.dim)
    throw std::invalid_argument("action for environment '" + spec_.name + "' must have " + std::to_string(a.dim) +
                                " entries, got " + std::to_string(action.size()));
  if (!action.allFinite())
    throw std::invalid_argument("action for environment '" + spec_.name +
                                "' contains NaN or inf: " + format_vector(action));
  mjModel* m = model_.get();
  mjData* d = data_.get();
  for (int i = 0; i < a.dim; ++i) {
    const double delta = std::clamp(action[i], a.low[i], a.high[i]);
    d->ctrl[i] = std::clamp(d->qpos[m->jnt_qposadr[i]] + delta, spec_.target_low[i], spec_.target_high[i]);
  }
  const int bad_before = d->warning[mjWARN_BADQACC].number;
  for (int s = 0; s < substeps_; ++s) mj_step(m, d);
  if (d->warning[mjWARN_BADQACC].number != bad_before)
    throw std::runtime_error("physics of environment '" + spec_.name + "' became unstable at step " +
                             std::to_string(steps_));
  mj_forward(m, d);  // positions of bodies and cameras for render() match state()
  ++steps_;
  return StepResult{success(), steps_ >= max_steps_};
}

Eigen::VectorXd MujocoEnv::state() const {
  const mjModel* m = model_.get();
  const mjData* d = data_.get();
  Eigen::VectorXd s(m->nq + m->nv);
  for (int i = 0; i < m->nq; ++i) s[i] = d->qpos[i];
  for (int i = 0; i < m->nv; ++i) s[m->nq + i] = d->qvel[i];
  return s;
}

void MujocoEnv::set_state(const Eigen::VectorXd& state) {
  check_state(state, "state");
  mjModel* m = model_.get();
  mjData* d = data_.get();
  for (int i = 0; i < m->nq; ++i) d->qpos[i] = state[i];
  for (int i = 0; i < m->nv; ++i) d->qvel[i] = state[m->nq + i];
  mj_forward(m, d);
}

void MujocoEnv::set_goal(const Eigen::VectorXd& goal_state) {
  check_state(goal_state, "goal state");
  goal_ = goal_state;
}

bool MujocoEnv::success(const Eigen::VectorXd& goal_state) const {
  check_state(goal_state, "goal state");
  const Eigen::VectorXd s = state();
  double sq = 0.0;
  for (int i : spec_.goal_indices) sq += (s[i] - goal_state[i]) * (s[i] - goal_state[i]);
  return std::sqrt(sq) < spec_.success_threshold;
}

cv::Mat MujocoEnv::render(const RenderOptions& options) {
  const mjModel* m = model_.get();
  const int cam = mj_name2id(m, mjOBJ_CAMERA, options.camera.c_str());
  if (cam < 0) {
    std::string known;
    for (int i = 0; i < m->ncam; ++i) known += std::string(i ? ", " : "") + mj_id2name(m, mjOBJ_CAMERA, i);
    throw std::invalid_argument("environment '" + spec_.name + "' has no camera '" + options.camera +
                                "' (cameras: " + known + ")");
  }
  options.validate();
  if (!renderer_) renderer_ = std::make_unique<Renderer>(model_.get());
  const int ss = options.supersample;
  cv::Mat image = renderer_->render(data_.get(), cam, options.width * ss, options.height * ss, [this](mjvScene& scene) {
    decorate(scene);
    if (variation_) apply_variation(scene);
  });
  if (ss == 1) return image;
  cv::Mat small;
  cv::resize(image, small, cv::Size(options.width, options.height), 0, 0, cv::INTER_AREA);
  return small;
}

void MujocoEnv::sample_variation(uint64_t episode_seed) {
  if (!variation_) return;
  std::seed_seq seq{static_cast<uint32_t>(options_.variation.seed), static_cast<uint32_t>(options_.variation.seed >> 32),
                    static_cast<uint32_t>(episode_seed), static_cast<uint32_t>(episode_seed >> 32), 0x5eedu};
  std::mt19937_64 rng(seq);
  Variation& v = *variation_;
  hsv_to_rgb(uniform(rng, 0.0, 1.0), uniform(rng, 0.0, 0.35), uniform(rng, 0.62, 0.95), v.table_rgba);
  v.table_rgba[3] = 1.0f;
  const double lx = uniform(rng, -0.7, 0.7), ly = uniform(rng, -0.7, 0.7);
  const double norm = std::sqrt(lx * lx + ly * ly + 1.0);
  v.light_dir[0] = lx / norm;
  v.light_dir[1] = ly / norm;
  v.light_dir[2] = -1.0 / norm;
  v.light_gain = uniform(rng, 0.7, 1.3);
  for (double& o : v.camera_offset) o = uniform(rng, -0.015, 0.015);
  v.camera_roll = uniform(rng, -2.0, 2.0) * M_PI / 180.0;
  v.distractor_phase = uniform(rng, 0.0, 2 * M_PI);
  v.distractor_speed = (rng() % 2 ? 1.0 : -1.0) * uniform(rng, 0.08, 0.2);
  static constexpr float kPalette[3][3] = {{0.15f, 0.70f, 0.20f}, {0.92f, 0.80f, 0.10f}, {0.55f, 0.20f, 0.70f}};
  const auto& c = kPalette[rng() % 3];
  for (int i = 0; i < 3; ++i) v.distractor_rgba[i] = c[i];
  v.distractor_rgba[3] = 1.0f;
}

void MujocoEnv::apply_variation(mjvScene& scene) const {
  const Variation& v = *variation_;
  for (int i = 0; i < scene.ngeom; ++i) {
    mjvGeom& g = scene.geoms[i];
    if (g.objtype == mjOBJ_GEOM && g.objid == table_geom_ && table_geom_ >= 0)
      std::copy(v.table_rgba, v.table_rgba + 4, g.rgba);
  }
  for (int i = 0; i < scene.nlight; ++i) {
    mjvLight& l = scene.lights[i];
    if (l.headlight) continue;
    for (int k = 0; k < 3; ++k) {
      l.dir[k] = static_cast<float>(v.light_dir[k]);
      l.diffuse[k] = static_cast<float>(std::min(1.0, l.diffuse[k] * v.light_gain));
    }
  }
  const double c = std::cos(v.camera_roll), s = std::sin(v.camera_roll);
  for (auto& cam : scene.camera) {
    float up[3], side[3];  // side = forward x up
    side[0] = cam.forward[1] * cam.up[2] - cam.forward[2] * cam.up[1];
    side[1] = cam.forward[2] * cam.up[0] - cam.forward[0] * cam.up[2];
    side[2] = cam.forward[0] * cam.up[1] - cam.forward[1] * cam.up[0];
    for (int k = 0; k < 3; ++k) up[k] = static_cast<float>(c * cam.up[k] + s * side[k]);
    for (int k = 0; k < 3; ++k) {
      cam.up[k] = up[k];
      cam.pos[k] += static_cast<float>(v.camera_offset[k]);
    }
  }
  // One moving distractor: a thin square patch gliding on the table (visual only).
  if (scene.ngeom < scene.maxgeom) {
    const double angle = v.distractor_phase + v.distractor_speed * steps_;
    const mjtNum pos[3] = {spec_.distractor_center.x() + spec_.distractor_radius * std::cos(angle),
                           spec_.distractor_center.y() + spec_.distractor_radius * std::sin(angle),
                           spec_.distractor_z + 0.002};
    const mjtNum size[3] = {spec_.distractor_size, spec_.distractor_size, 0.002};
    const mjtNum ca = std::cos(angle), sa = std::sin(angle);
    const mjtNum mat[9] = {ca, -sa, 0, sa, ca, 0, 0, 0, 1};
    mjvGeom* g = scene.geoms + scene.ngeom++;
    mjv_initGeom(g, mjGEOM_BOX, size, pos, mat, v.distractor_rgba);
    g->category = mjCAT_DECOR;
  }
}

}  // namespace stamo::sim
