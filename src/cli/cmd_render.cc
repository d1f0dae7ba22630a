// `stamo render`: render a start image (and an episode goal image) of a built-in
// environment, e.g. the shipped examples/data/<env>_{start,goal}.png pairs.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "stamo/eval/runner.h"
#include "stamo/sim/environment.h"

namespace stamo::cli {

namespace {

struct RenderArgs {
  std::string env, out, goal_out, camera = "top";
  std::string goals{to_string(GoalOptions{}.kind)};
  uint64_t seed = 1;
  int size = 64;
  int segment_steps = 0;
  bool force = false;
};

}  // namespace

void add_render_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<RenderArgs>();
  CLI::App* c = app.add_subcommand("render", "Render a start (and goal) image of a built-in environment");
  c->add_option("--env", a->env, "Environment")->required();
  c->add_option("--seed", a->seed, "Episode seed (env.reset; stamo eval uses seed * 1000003 + i for episode i)");
  c->add_option("--out", a->out, "Start image (PNG)")->required();
  c->add_option("--goal-out", a->goal_out, "Also write the episode's goal image (PNG)");
  add_force_flag(c, a->force);
  c->add_option("--goals", a->goals, "Goal kind: dset or random (as stamo eval)")
      ->check(CLI::IsMember({"dset", "random"}));
  c->add_option("--segment-steps", a->segment_steps, "dset goals: expert steps (0: max steps / 2)");
  c->add_option("--size", a->size, "Image side in pixels")->check(CLI::PositiveNumber);
  c->add_option("--camera", a->camera, "Camera");
  c->add_flag("--json", g.json, "Print states as JSON");
  c->callback([a, &g] {
    check_outputs({a->out, a->goal_out}, a->force);
    std::unique_ptr<sim::Environment> env;
    try {
      env = sim::make_environment(a->env);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    sim::RenderOptions r;
    r.width = r.height = a->size;
    r.camera = a->camera;
    GoalOptions go;
    go.kind = parse_goal_kind(a->goals);  // the flag's check allows only names that parse
    go.segment_steps = a->segment_steps;
    const Eigen::VectorXd goal = make_episode_goal(*env, a->seed, go);
    write_rgb(a->out, env->render(r), a->force);
    if (!a->goal_out.empty()) write_rgb(a->goal_out, render_state(*env, goal, r), a->force);
    auto vec = [](const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); };
    if (g.json) {
      std::printf("%s\n", nlohmann::json({{"start", vec(env->state())}, {"goal", vec(goal)}}).dump().c_str());
    } else {
      std::printf("wrote %s%s%s\n", a->out.c_str(), a->goal_out.empty() ? "" : " and ", a->goal_out.c_str());
    }
  });
}

}  // namespace stamo::cli
