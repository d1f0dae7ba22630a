// Behaviour of the built-in environments that datasets and planners rely on.
#include "stamo/sim/environment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace stamo::sim {
namespace {

class EachEnv : public ::testing::TestWithParam<std::string> {};

INSTANTIATE_TEST_SUITE_P(Builtin, EachEnv, ::testing::Values("reach", "push_cube", "wall", "point_maze"),
                         [](const auto& info) { return info.param; });

bool same_image(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

TEST(Registry, ListsTheFourBuiltinEnvironments) {
  EXPECT_EQ(environment_names(), (std::vector<std::string>{"reach", "push_cube", "wall", "point_maze"}));
}

TEST_P(EachEnv, SpecIsConsistent) {
  auto env = make_environment(GetParam());
  EXPECT_EQ(env->name(), GetParam());
  const ActionSpec spec = env->action_spec();
  EXPECT_EQ(spec.low.size(), spec.dim);
  EXPECT_EQ(spec.high.size(), spec.dim);
  EXPECT_EQ(static_cast<int>(spec.meaning.size()), spec.dim);
  EXPECT_TRUE((spec.low.array() < spec.high.array()).all());
  env->reset(0);
  EXPECT_EQ(static_cast<int>(env->state_names().size()), env->state().size());
  EXPECT_EQ(env->goal().size(), env->state().size());
  for (int i : env->goal_indices()) EXPECT_LT(i, env->state().size());
  EXPECT_GT(env->success_threshold(), 0.0);
  EXPECT_GT(env->max_episode_steps(), 0);
}

TEST_P(EachEnv, SameSeedGivesIdenticalStatesAndImages) {
  auto a = make_environment(GetParam());
  auto b = make_environment(GetParam());
  a->reset(42);
  b->reset(42);
  auto pa = make_policy(*a, "random", 0.0, 7);
  auto pb = make_policy(*b, "random", 0.0, 7);
  EXPECT_EQ(a->goal(), b->goal());
  for (int t = 0; t < 20; ++t) {
    a->step(pa->act(*a));
    b->step(pb->act(*b));
    ASSERT_EQ(a->state(), b->state()) << "step " << t;
    if (t % 5 == 0) {
      ASSERT_TRUE(same_image(a->render(), b->render())) << "step " << t;
    }
  }
  a->reset(43);
  EXPECT_NE(a->state(), b->state()) << "another seed gives another start";
}

TEST_P(EachEnv, SetStateRestoresExactlyAndTheFutureRepeats) {
  auto env = make_environment(GetParam());
  env->reset(3);
  auto policy = make_policy(*env, "random", 0.0, 11);
  for (int t = 0; t < 8; ++t) env->step(policy->act(*env));
  const Eigen::VectorXd saved = env->state();
  std::vector<Eigen::VectorXd> actions, states;
  for (int t = 0; t < 8; ++t) {
    actions.push_back(policy->act(*env));
    env->step(actions.back());
    states.push_back(env->state());
  }
  env->set_state(saved);
  EXPECT_EQ(env->state(), saved);
  for (int t = 0; t < 8; ++t) {
    env->step(actions[t]);
    ASSERT_EQ(env->state(), states[t]) << "step " << t;
  }
}

TEST_P(EachEnv, ActionsOutsideBoundsAreClippedElementwise) {
  auto a = make_environment(GetParam());
  auto b = make_environment(GetParam());
  a->reset(5);
  b->reset(5);
  const ActionSpec spec = a->action_spec();
  Eigen::VectorXd inside = spec.high;
  inside[0] = spec.low[0];
  Eigen::VectorXd outside = inside * 10.0;  // same direction, 10x beyond the bounds
  a->step(inside);
  b->step(outside);
  EXPECT_EQ(a->state(), b->state());
}

TEST(Reach, EffectorFollowsTheCommandedDeltaWithinOneStep) {
  auto env = make_environment("reach");
  env->reset(1);
  const ActionSpec spec = env->action_spec();
  Eigen::VectorXd s = env->state();
  s.head<3>() = Eigen::Vector3d(0.0, 0.0, 0.15);  // far from the workspace bounds
  env->set_state(s);
  const Eigen::Vector3d before = env->state().head<3>();
  env->step(Eigen::Vector3d(1.0, -1.0, 0.5));  // clipped to (+step, -step, +step)
  const Eigen::Vector3d moved = env->state().head<3>() - before;
  EXPECT_NEAR(moved[0], spec.high[0], 2e-4);
  EXPECT_NEAR(moved[1], spec.low[1], 2e-4);
  EXPECT_NEAR(moved[2], spec.high[2], 2e-4);
}

TEST_P(EachEnv, ExpertSucceedsInAtLeast95Of100SeededEpisodes) {
  auto env = make_environment(GetParam());
  int successes = 0;
  for (int episode = 0; episode < 100; ++episode) {
    env->reset(1000 + episode);
    auto expert = make_policy(*env, "expert", 0.0, episode);
    StepResult r;
    do r = env->step(expert->act(*env));
    while (!r.success && !r.truncated);
    successes += r.success;
  }
  EXPECT_GE(successes, 95);
}

TEST_P(EachEnv, NoisyExpertStillMostlySucceeds) {
  auto env = make_environment(GetParam());
  int successes = 0;
  for (int episode = 0; episode < 50; ++episode) {
    env->reset(5000 + episode);
    auto expert = make_policy(*env, "expert", 0.3, episode);
    StepResult r;
    do r = env->step(expert->act(*env));
    while (!r.success && !r.truncated);
    successes += r.success;
  }
  EXPECT_GE(successes, 40) << "noise 0.3";
}

TEST_P(EachEnv, GoalStateRendersAndCountsAsSuccess) {
  auto env = make_environment(GetParam());
  env->reset(9);
  EXPECT_FALSE(env->success());
  env->set_state(env->goal());
  EXPECT_TRUE(env->success());
  const cv::Mat image = env->render();
  EXPECT_EQ(image.type(), CV_8UC3);
  EXPECT_EQ(image.rows, 64);
  EXPECT_EQ(image.cols, 64);
}

TEST_P(EachEnv, RenderHonoursTheRequestedSize) {
  auto env = make_environment(GetParam());
  env->reset(2);
  const cv::Mat small = env->render({32, 48, "top"});
  EXPECT_EQ(small.cols, 32);
  EXPECT_EQ(small.rows, 48);
  const cv::Mat large = env->render({300, 300, "top"});  // beyond the model's offscreen buffer
  EXPECT_EQ(large.cols, 300);
  EXPECT_EQ(large.rows, 300);
  EXPECT_GT(cv::norm(large, cv::NORM_L1), 0.0);
}

// Pixels that differ between two images, as a mask.
cv::Mat changed(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff, gray;
  cv::absdiff(a, b, diff);
  cv::Mat mask(a.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      const auto d = diff.at<cv::Vec3b>(y, x);
      mask.at<uint8_t>(y, x) = (d[0] + d[1] + d[2]) > 0 ? 255 : 0;
    }
  return mask;
}

// Pixels of a colour class: 'r' red cube, 'b' blue effector/agent.
cv::Mat colour_mask(const cv::Mat& rgb, char c) {
  cv::Mat mask(rgb.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x) {
      const auto p = rgb.at<cv::Vec3b>(y, x);
      const bool hit = c == 'r' ? (p[0] > 120 && p[1] < 120 && p[2] < 120) : (p[2] > 120 && p[0] < 120);
      mask.at<uint8_t>(y, x) = hit ? 255 : 0;
    }
  return mask;
}

// Changed pixels all lie within `margin` pixels of the moved object's old or new pixels.
void expect_change_only_near(const cv::Mat& before, const cv::Mat& after, char colour, int margin) {
  const cv::Mat change = changed(before, after);
  ASSERT_GT(cv::countNonZero(change), 10) << "the image did not change where the object moved";
  cv::Mat object = colour_mask(before, colour) | colour_mask(after, colour);
  ASSERT_GT(cv::countNonZero(object), 10);
  cv::Mat near;
  cv::dilate(object, near, cv::Mat::ones(2 * margin + 1, 2 * margin + 1, CV_8U));
  cv::Mat outside = change & ~near;
  EXPECT_EQ(cv::countNonZero(outside), 0) << "pixels changed away from the moved object";
}

TEST(Render, MovingTheCubeChangesThePictureOnlyAroundTheCube) {
  auto env = make_environment("push_cube");
  env->reset(4);
  Eigen::VectorXd s = env->state();
  s.segment<2>(0) = Eigen::Vector2d(-0.2, -0.2);  // effector out of the way
  s.segment<2>(2) = Eigen::Vector2d(0.05, 0.0);
  env->set_state(s);
  const cv::Mat before = env->render();
  s[2] += 0.1;
  env->set_state(s);
  const cv::Mat after = env->render();
  expect_change_only_near(before, after, 'r', 2);
  // The effector's pixels are unchanged.
  const cv::Mat blue = colour_mask(before, 'b');
  ASSERT_GT(cv::countNonZero(blue), 10);
  EXPECT_EQ(cv::countNonZero(changed(before, after) & blue), 0);
}

TEST(Render, MovingTheWallAgentChangesThePictureOnlyAroundTheAgent) {
  auto env = make_environment("wall");
  env->reset(4);
  Eigen::VectorXd s = env->state();
  s.head<2>() = Eigen::Vector2d(0.25, -0.2);
  env->set_state(s);
  const cv::Mat before = env->render();
  s.head<2>() = Eigen::Vector2d(0.25, 0.1);
  env->set_state(s);
  expect_change_only_near(before, env->render(), 'b', 2);
}

TEST(Render, ReachEffectorHeightIsVisible) {
  auto env = make_environment("reach");
  env->reset(1);
  Eigen::VectorXd s = env->state();
  s.head<3>() = Eigen::Vector3d(0.0, 0.0, 0.06);
  env->set_state(s);
  const cv::Mat low = env->render();
  s[2] = 0.26;
  env->set_state(s);
  const cv::Mat high = env->render();
  EXPECT_GT(cv::countNonZero(changed(low, high)), 20) << "a 20 cm height change must show at 64x64";
}

TEST_P(EachEnv, VisualVariationChangesThePictureButNotThePhysics) {
  EnvOptions varied;
  varied.variation.enabled = true;
  varied.variation.seed = 123;
  auto plain = make_environment(GetParam());
  auto fancy = make_environment(GetParam(), varied);
  auto fancy2 = make_environment(GetParam(), varied);
  plain->reset(8);
  fancy->reset(8);
  fancy2->reset(8);
  auto policy = make_policy(*plain, "expert", 0.3, 5);
  for (int t = 0; t < 15; ++t) {
    const Eigen::VectorXd a = policy->act(*plain);
    plain->step(a);
    fancy->step(a);
    fancy2->step(a);
    ASSERT_EQ(plain->state(), fancy->state()) << "step " << t;
  }
  const cv::Mat p = plain->render(), f = fancy->render();
  EXPECT_GT(cv::norm(p, f, cv::NORM_L1) / (64.0 * 64 * 3), 2.0) << "mean absolute difference per channel";
  EXPECT_TRUE(same_image(f, fancy2->render())) << "variation is deterministic for its seed";
  // The distractor moves with the step count: same physical state, later step, other picture.
  const Eigen::VectorXd s = fancy->state();
  const cv::Mat f1 = fancy->render();
  for (int t = 0; t < 5; ++t) fancy->step(Eigen::VectorXd::Zero(fancy->action_spec().dim));
  fancy->set_state(s);
  EXPECT_FALSE(same_image(f1, fancy->render()));
  // Another variation seed gives another picture of the same start.
  EnvOptions other = varied;
  other.variation.seed = 124;
  auto fancy3 = make_environment(GetParam(), other);
  fancy3->reset(8);
  fancy2->reset(8);
  EXPECT_EQ(fancy3->state(), fancy2->state());
  EXPECT_FALSE(same_image(fancy3->render(), fancy2->render()));
}

TEST(Walls, TheWallAgentCannotPassThroughTheDivider) {
  auto env = make_environment("wall");
  env->reset(0);
  Eigen::VectorXd s = env->state();
  s.head<2>() = Eigen::Vector2d(0.2, -0.25);  // right of the divider, below the door
  s.tail<2>().setZero();
  env->set_state(s);
  for (int t = 0; t < 30; ++t) env->step(Eigen::Vector2d(-1.0, 0.0));
  EXPECT_GT(env->state()[0], 0.07) << "divider half-width 0.025 + agent radius 0.055";
  EXPECT_NEAR(env->state()[1], -0.25, 0.01);
}

TEST(Walls, TheMazeAgentCannotPassThroughTheMiddleWall) {
  auto env = make_environment("point_maze");
  env->reset(0);
  Eigen::VectorXd s = env->state();
  s.head<2>() = Eigen::Vector2d(-0.2, 0.2);  // top-left open cell; the wall is below it
  s.tail<2>().setZero();
  env->set_state(s);
  for (int t = 0; t < 30; ++t) env->step(Eigen::Vector2d(0.0, -1.0));
  EXPECT_GT(env->state()[1], 0.14) << "wall top at y = 0.1 + agent radius 0.05";
}

TEST(BadInput, UnknownEnvironmentNameIsRejectedWithTheKnownNames) {
  try {
    make_environment("pushT");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pushT"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("push_cube"), std::string::npos);
  }
}

TEST_P(EachEnv, BadActionsAndStatesAreRejected) {
  auto env = make_environment(GetParam());
  env->reset(0);
  const int dim = env->action_spec().dim;
  EXPECT_THROW(env->step(Eigen::VectorXd::Zero(dim + 1)), std::invalid_argument);
  Eigen::VectorXd nan = Eigen::VectorXd::Zero(dim);
  nan[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(env->step(nan), std::invalid_argument);
  Eigen::VectorXd inf = Eigen::VectorXd::Zero(dim);
  inf[dim - 1] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(env->step(inf), std::invalid_argument);
  EXPECT_EQ(env->steps(), 0) << "a rejected action does not advance the episode";
  EXPECT_THROW(env->set_state(Eigen::VectorXd::Zero(2 * env->state().size())), std::invalid_argument);
  EXPECT_THROW(env->set_goal(Eigen::VectorXd::Zero(1)), std::invalid_argument);
  EXPECT_THROW(env->render({64, 64, "no_such_camera"}), std::invalid_argument);
  EXPECT_THROW(env->render({0, 64, "top"}), std::invalid_argument);
  EXPECT_THROW(make_policy(*env, "oracle", 0.0, 0), std::invalid_argument);
  EXPECT_THROW(make_policy(*env, "expert", -1.0, 0), std::invalid_argument);
}

TEST(BadInput, ActionErrorNamesTheDimension) {
  auto env = make_environment("reach");
  env->reset(0);
  try {
    env->step(Eigen::VectorXd::Zero(2));
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("must have 3 entries, got 2"), std::string::npos) << e.what();
  }
}

TEST(Episode, TruncatesAtTheStepBudget) {
  EnvOptions options;
  options.max_episode_steps = 5;
  auto env = make_environment("wall", options);
  EXPECT_EQ(env->max_episode_steps(), 5);
  env->reset(0);
  StepResult r;
  for (int t = 0; t < 5; ++t) {
    EXPECT_FALSE(r.truncated);
    r = env->step(Eigen::Vector2d::Zero());
  }
  EXPECT_TRUE(r.truncated);
  EXPECT_EQ(env->steps(), 5);
}

TEST(Policies, RandomActionsStayInBoundsAndNoisyExpertsAreClipped) {
  auto env = make_environment("push_cube");
  env->reset(0);
  const ActionSpec spec = env->action_spec();
  auto random = make_policy(*env, "random", 0.0, 1);
  auto noisy = make_policy(*env, "expert", 5.0, 1);
  Eigen::VectorXd lo = spec.high, hi = spec.low;
  for (int t = 0; t < 200; ++t) {
    for (const auto& a : {random->act(*env), noisy->act(*env)}) {
      ASSERT_TRUE((a.array() >= spec.low.array()).all() && (a.array() <= spec.high.array()).all());
      lo = lo.cwiseMin(a);
      hi = hi.cwiseMax(a);
    }
  }
  EXPECT_LT((lo - spec.low).maxCoeff(), 0.1 * spec.high[0]) << "random actions cover the range";
  EXPECT_LT((spec.high - hi).maxCoeff(), 0.1 * spec.high[0]);
}

TEST(EnvironmentOptions, ValidateRefusesNegativeStepBudgetsAndRenderSizesOutOfRange) {
  EXPECT_NO_THROW(EnvOptions{}.validate());
  EnvOptions env;
  env.max_episode_steps = -1;
  EXPECT_THROW(env.validate(), std::invalid_argument);
  EXPECT_THROW(make_environment("reach", env), std::invalid_argument);
  EXPECT_NO_THROW(RenderOptions{}.validate());
  std::vector<RenderOptions> bads(4);
  bads[0].width = 0;
  bads[1].height = 5000;
  bads[2].supersample = 0;
  bads[3].supersample = 5;
  for (const RenderOptions& bad : bads) {
    try {
      bad.validate();
      ADD_FAILURE() << "accepted " << bad.width << "x" << bad.height << " supersample " << bad.supersample;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("render"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace stamo::sim
