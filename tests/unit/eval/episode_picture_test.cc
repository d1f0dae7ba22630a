// The per-episode picture of `stamo compare --pictures`: the trace of the calls, a valid PNG with the
// path drawn, and the environment's own renders unchanged by the picture's larger ones.
#include "stamo/eval/episode_picture.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "stamo/eval/episode_goal.h"
#include "stamo/eval/runner.h"
#include "test_temp_dir.h"

namespace stamo {
namespace {

/// A stand-in planner: every plan is `rows` steps of the same action, with a made-up cost.
class ConstantPlanner final : public EpisodePlanner {
 public:
  ConstantPlanner(Eigen::Vector2d action, int rows) : action_(std::move(action)), rows_(rows) {}
  void begin_episode(const cv::Mat&, uint64_t, const RunOptions&) override { calls_ = 0; }
  PlanResult plan(const cv::Mat&) override {
    PlanResult r;
    r.status = PlanStatus::kOk;
    r.chunk = 4;
    r.actions = action_.transpose().replicate(rows_, 1);
    ++calls_;
    return r;
  }
  nlohmann::json settings() const override { return {{"planner", "constant"}}; }
  double last_cost() const override { return 0.1 / calls_; }

 private:
  Eigen::Vector2d action_;
  int rows_;
  int calls_ = 0;
};

TEST(EpisodePicture, TheTraceRecordsEveryCallAndThePictureIsAValidPngWithThePathDrawn) {
  auto env = sim::make_environment("wall");
  GoalOptions g;
  const EpisodeGoal goal = make_episode_goal_measured(*env, 3, g, 100);
  const Eigen::VectorXd start = env->state();
  const sim::RenderOptions ro;  // the planner's 64 x 64
  const cv::Mat goal_img = render_state(*env, goal.state, ro);
  ConstantPlanner inner(Eigen::Vector2d(0.02, 0.0), 20);
  TracingEpisodePlanner traced(inner, *env);
  RunOptions run;
  run.mode = RunMode::kMpc;
  run.max_steps = 12;
  const RunResult r = run_episode(traced, *env, goal_img, 3, run, ro);
  ASSERT_EQ(traced.calls().size(), 3u);  // 12 steps, 4 per call
  EXPECT_EQ(traced.calls()[1].step, 4);
  EXPECT_TRUE(traced.calls()[0].state.isApprox(start));
  EXPECT_EQ(traced.calls()[0].actions.rows(), 20);
  EXPECT_DOUBLE_EQ(traced.calls()[1].predicted_cost, 0.05);

  EpisodePictureInput in;
  in.title = "constant, wall, episode 0";
  in.start_state = start;
  in.goal_state = goal.state;
  in.calls = traced.calls();
  in.steps = r.steps;
  in.goal_steps = goal.expert_steps;
  int costed = 0;  // the image cost is asked once per call, of the image the plan really ends in
  in.image_cost = [&](const cv::Mat& img) {
    ++costed;
    EXPECT_EQ(img.cols, ro.width);
    return 0.2;
  };
  in.planner_view = ro;
  const Eigen::VectorXd final_state = env->state();
  const cv::Mat pic = render_episode_picture(*env, in);
  EXPECT_EQ(costed, 3);
  EXPECT_TRUE(env->state().isApprox(final_state)) << "the picture left the environment elsewhere";
  ASSERT_EQ(pic.type(), CV_8UC3);
  EXPECT_GE(pic.cols, kEpisodePictureView);
  EXPECT_GE(pic.rows, kEpisodePictureView);
  // The path (orange, RGB 255 140 0) is drawn over the view: the map from positions to pixels was found.
  const cv::Mat view = pic(cv::Rect(4, 4, kEpisodePictureView, kEpisodePictureView));
  cv::Mat orange;
  cv::inRange(view, cv::Scalar(235, 120, 0), cv::Scalar(255, 160, 30), orange);
  EXPECT_GT(cv::countNonZero(orange), 20);
  // Written as a PNG, it reads back as the same image.
  const auto dir = test_temp_dir("picture");
  cv::Mat bgr;
  cv::cvtColor(pic, bgr, cv::COLOR_RGB2BGR);
  ASSERT_TRUE(cv::imwrite((dir / "p.png").string(), bgr));
  const cv::Mat back = cv::imread((dir / "p.png").string(), cv::IMREAD_COLOR);
  ASSERT_EQ(back.size(), pic.size());
  EXPECT_EQ(cv::norm(back, bgr, cv::NORM_INF), 0.0);
  // The environment's own 64 x 64 renders (the planner's input) are unchanged by the picture's.
  const cv::Mat after = render_state(*env, goal.state, ro);
  EXPECT_EQ(cv::norm(after, goal_img, cv::NORM_INF), 0.0);
}

TEST(EpisodePicture, StatesOfTheWrongSizeAreRefused) {
  auto env = sim::make_environment("wall");
  env->reset(1);
  EpisodePictureInput in;
  in.start_state = Eigen::VectorXd::Zero(1);
  in.goal_state = env->state();
  EXPECT_THROW(render_episode_picture(*env, in), std::invalid_argument);
}

}  // namespace
}  // namespace stamo
