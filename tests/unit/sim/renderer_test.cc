// Headless rendering, MuJoCo error handling and model loading.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cstdlib>
#include <opencv2/core.hpp>
#include <thread>

#include "stamo/sim/environment.h"

namespace stamo::sim {
namespace {

bool same_image(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

TEST(MujocoErrors, ThrowInsteadOfExitingTheProcess) {
  auto env = make_environment("reach");  // installs the handlers
  EXPECT_THROW(mju_error("deliberate test error"), std::runtime_error);
  try {
    mju_error("deliberate test error");
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("deliberate test error"), std::string::npos);
  }
}

TEST(Renderer, TwoEnvironmentsInOneThreadRenderIndependently) {
  auto a = make_environment("push_cube");
  auto b = make_environment("wall");
  a->reset(1);
  b->reset(1);
  const cv::Mat a1 = a->render(), b1 = b->render();
  const cv::Mat a2 = a->render(), b2 = b->render();
  EXPECT_TRUE(same_image(a1, a2));
  EXPECT_TRUE(same_image(b1, b2));
  EXPECT_FALSE(same_image(a1, b1));
}

TEST(Renderer, AnEnvironmentPerThreadGivesTheSameImagesAsOneThread) {
  auto here = make_environment("point_maze");
  here->reset(6);
  const cv::Mat expected = here->render();
  cv::Mat a, b;
  std::thread ta([&] {
    auto env = make_environment("point_maze");
    env->reset(6);
    a = env->render();
  });
  std::thread tb([&] {
    auto env = make_environment("point_maze");
    env->reset(6);
    b = env->render();
  });
  ta.join();
  tb.join();
  EXPECT_TRUE(same_image(expected, a));
  EXPECT_TRUE(same_image(expected, b));
}

TEST(Renderer, ImagesAreRgbWithTheBlueAgentInTheBlueChannel) {
  auto env = make_environment("wall");
  env->reset(0);
  Eigen::VectorXd s = env->state();
  s.head<2>() = Eigen::Vector2d(0.0, 0.25);  // in the door, image centre column, upper half
  env->set_state(s);
  const cv::Mat img = env->render();
  // The agent's centre: x = 0 -> column ~32; y = 0.25 -> above the centre row.
  int blue = 0;
  for (int y = 0; y < 32; ++y)
    for (int x = 24; x < 40; ++x) {
      const auto p = img.at<cv::Vec3b>(y, x);
      blue += p[2] > 150 && p[0] < 100;  // RGB order: p[2] is blue
    }
  EXPECT_GT(blue, 15);
}

class ModelDir : public ::testing::Test {
 protected:
  void TearDown() override { unsetenv("STAMO_SIM_MODEL_DIR"); }
};

TEST_F(ModelDir, FilesInTheSourceTreeBehaveLikeTheEmbeddedModels) {
  auto embedded = make_environment("push_cube");
  setenv("STAMO_SIM_MODEL_DIR", STAMO_SOURCE_DIR "/src/sim/models", 1);
  auto from_file = make_environment("push_cube");
  unsetenv("STAMO_SIM_MODEL_DIR");
  embedded->reset(2);
  from_file->reset(2);
  auto policy = make_policy(*embedded, "expert", 0.0, 0);
  for (int t = 0; t < 10; ++t) {
    const Eigen::VectorXd a = policy->act(*embedded);
    embedded->step(a);
    from_file->step(a);
  }
  EXPECT_EQ(embedded->state(), from_file->state());
  EXPECT_TRUE(same_image(embedded->render(), from_file->render()));
}

TEST_F(ModelDir, AMissingModelFileIsReportedWithItsPath) {
  setenv("STAMO_SIM_MODEL_DIR", "/nonexistent/stamo", 1);
  try {
    make_environment("wall");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/stamo/wall.xml"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace stamo::sim
