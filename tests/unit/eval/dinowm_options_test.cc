// DINO-WM's options in `stamo compare`: the bundle's defaults under the flags, the source of each
// recorded; the open-loop horizon that covers the goal; the goal's expert steps.
#include "stamo/eval/dinowm_options.h"

#include <gtest/gtest.h>

#include "stamo/eval/episode_goal.h"
#include "stamo/eval/report.h"
#include "stamo/latent/bundle.h"
#include "stamo/sim/environment.h"

namespace stamo {
namespace {

using nlohmann::json;

DinoWmBundleDefaults wall_like() {
  return parse_dinowm_section(json::parse(R"({"search": {"iterations": 10, "samples": 300, "objective": "last"}})"),
                              "manifest.json");
}

TEST(DinoWmOptions, AFlagOverridesTheBundleWhichOverridesTheDefaultAndEachSourceIsNamed) {
  const DinoWmResolvedOptions r = resolve_dinowm_options(wall_like(), json{{"samples", 100}, {"topk", 10}});
  EXPECT_EQ(r.options.iterations, 10);   // the bundle's
  EXPECT_EQ(r.options.samples, 100);     // the flag's over the bundle's 300
  EXPECT_EQ(r.options.topk, 10);         // the flag's
  EXPECT_EQ(r.options.horizon, DynamicsSearchOptions{}.horizon);
  EXPECT_EQ(r.source["iterations"], "bundle");
  EXPECT_EQ(r.source["samples"], "flag");
  EXPECT_EQ(r.source["topk"], "flag");
  EXPECT_EQ(r.source["objective"], "bundle");
  EXPECT_EQ(r.source["horizon"], "default");
  EXPECT_EQ(r.source.size(), 12u);  // every option of search_settings
  // No bundle section: the defaults (30 iterations) and nothing named "bundle".
  const DinoWmResolvedOptions d = resolve_dinowm_options({}, json::object());
  EXPECT_EQ(d.options.iterations, 30);
  for (const auto& [k, v] : d.source.items()) EXPECT_EQ(v, "default") << k;
  // A flag out of range for the bundle's other values is refused, naming it.
  try {
    resolve_dinowm_options(wall_like(), json{{"topk", 400}});
    ADD_FAILURE() << "topk 400 > samples 300 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("topk"), std::string::npos) << e.what();
  }
}

TEST(DinoWmOptions, ABundleSectionWithAnUnknownKeyOrABadValueIsRefusedNamingIt) {
  auto error = [](const std::string& text) {
    try {
      parse_dinowm_section(json::parse(text), "models/x/manifest.json");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error(R"({"search": {"iterashuns": 10}})").find("iterashuns"), std::string::npos);
  EXPECT_NE(error(R"({"search": {"iterations": 0}})").find("iterations"), std::string::npos);
  EXPECT_NE(error(R"({"search": {"iterations": "ten"}})").find("iterations"), std::string::npos);
  EXPECT_NE(error(R"({"search": {"horizon": 1000000}})").find("horizon"), std::string::npos);
  EXPECT_NE(error(R"({"serch": {}})").find("serch"), std::string::npos);
  EXPECT_NE(error(R"([1])").find("models/x/manifest.json"), std::string::npos);
  EXPECT_EQ(error(R"({"search": {"iterations": 10}})"), "");
  // The manifest's section is read from its extra keys; the others are kept when it is written.
  Manifest m;
  m.extra = with_dinowm_search(R"({"planner": {"path_time_limit_s": 5}})", json{{"iterations", 10}}, "r.json");
  EXPECT_EQ(json::parse(m.extra)["planner"]["path_time_limit_s"], 5);
  const DinoWmBundleDefaults d = dinowm_bundle_defaults(m, "m.json");
  EXPECT_EQ(d.search.iterations, 10);
  EXPECT_EQ(d.keys, std::vector<std::string>{"iterations"});
  EXPECT_FALSE(json::parse(with_dinowm_search(m.extra, json::object(), "r.json")).contains("dinowm"));
  EXPECT_THROW(with_dinowm_search("{}", json{{"iterations", -1}}, "r.json"), std::invalid_argument);
}

TEST(DinoWmOptions, TheAutoHorizonCoversTheGoalWithinTheBudgetAndTheLimit) {
  EXPECT_EQ(auto_horizon(50, 4, 100), 13);  // 52 steps cover a goal 50 expert steps away
  EXPECT_EQ(auto_horizon(48, 4, 100), 12);
  EXPECT_EQ(auto_horizon(0, 4, 100), 1);    // at least one chunk
  EXPECT_EQ(auto_horizon(400, 4, 100), 25);  // never longer than the budget can execute
  EXPECT_EQ(auto_horizon(1 << 30, 1, 1 << 30), kMaxAutoHorizon);  // hostile values are capped
  EXPECT_THROW(auto_horizon(50, 0, 100), std::invalid_argument);
  EXPECT_THROW(auto_horizon(-1, 4, 100), std::invalid_argument);
  EXPECT_THROW(auto_horizon(50, 4, 0), std::invalid_argument);
  EXPECT_NE(auto_horizon_rule(4, 100).find("25"), std::string::npos);
}

TEST(DinoWmOptions, AMeasuredGoalIsTheSameGoalAndCountsTheExpertSteps) {
  auto env = sim::make_environment("wall");
  for (const std::string kind : {"dset", "random"}) {
    GoalOptions g;
    g.kind = parse_goal_kind(kind);
    const Eigen::VectorXd plain = make_episode_goal(*env, 7, g);
    const Eigen::VectorXd start = env->state();
    const EpisodeGoal measured = make_episode_goal_measured(*env, 7, g, 100);
    EXPECT_TRUE(measured.state.isApprox(plain)) << kind;
    EXPECT_TRUE(env->state().isApprox(start)) << kind << ": not back at the start";
    EXPECT_EQ(env->steps(), 0) << kind;
    EXPECT_TRUE(env->goal().isApprox(plain)) << kind;
    EXPECT_GT(measured.expert_steps, 0) << kind;
    EXPECT_LE(measured.expert_steps, kind == "dset" ? env->max_episode_steps() / 2 : 100) << kind;
  }
  GoalOptions g;
  g.segment_steps = 12;
  EXPECT_EQ(make_episode_goal_measured(*env, 7, g, 100).expert_steps, 12);
  EXPECT_THROW(make_episode_goal_measured(*env, 7, g, 0), std::invalid_argument);
}

TEST(DinoWmOptions, TheHorizonAndGoalStepsOfARecordReadBackAndOldRecordsHaveNone) {
  Report r;
  r.header = {{"env", "wall"}, {"seed", 1}};
  MethodReport m;
  m.name = "dinowm-open";
  EpisodeRecord e;
  e.horizon = 13;
  e.goal_steps = 50;
  m.episodes = {e, EpisodeRecord{}};
  r.methods = {m};
  const json j = report_to_json(r);
  EXPECT_EQ(j["per_episode"]["dinowm-open"][0]["horizon"], 13);
  EXPECT_FALSE(j["per_episode"]["dinowm-open"][1].contains("horizon"));  // not recorded: as before
  const Report back = report_from_json(j, "j");
  EXPECT_EQ(back.methods[0].episodes[0].horizon, 13);
  EXPECT_EQ(back.methods[0].episodes[0].goal_steps, 50);
  EXPECT_EQ(back.methods[0].episodes[1].horizon, 0);
}

TEST(DinoWmResolvedOptions, ValidateChecksTheSearchOptionsAndTheSourceRecord) {
  DinoWmResolvedOptions r;
  EXPECT_NO_THROW(r.validate());
  r.source = json::array();
  EXPECT_THROW(r.validate(), std::invalid_argument);
  r = {};
  r.options.samples = 1;
  EXPECT_THROW(r.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace stamo
