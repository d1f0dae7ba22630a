#pragma once
// A 2-D point world for planner tests: an encoder that reads the dot's
// position from the image, a head that knows the embedding, and an
// Environment whose walls block motion (the synthetic twin of `wall`).

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "planner_fixtures.h"
#include "stamo/latent/encoder.h"
#include "stamo/models/action_head.h"
#include "stamo/sim/environment.h"

namespace stamo::testing {

constexpr int kImage = 64;

/// Draws the dot of position (x, y) in [0, 1]^2 (3x3 white pixels on black).
inline cv::Mat draw_world(double x, double y) {
  cv::Mat img(kImage, kImage, CV_8UC3, cv::Scalar(0, 0, 0));
  const int cx = static_cast<int>(std::lround(x * (kImage - 1)));
  const int cy = static_cast<int>(std::lround(y * (kImage - 1)));
  cv::rectangle(img, cv::Point(cx - 1, cy - 1), cv::Point(cx + 1, cy + 1), cv::Scalar(255, 255, 255),
                cv::FILLED);
  return img;
}

/// Encodes the dot's centroid through the Embedding.
class DotEncoder : public Encoder {
 public:
  explicit DotEncoder(Embedding e) : e_(std::move(e)) {}
  EncoderInfo info() const override {
    EncoderInfo i;
    i.kind = "test-dot";
    i.tokens = 2;
    i.dim = 4;
    i.hash = "00000000000000d0";
    return i;
  }
  LatentState encode(const cv::Mat& rgb) const override {
    if (rgb.empty() || rgb.type() != CV_8UC3) throw std::invalid_argument("DotEncoder: bad image");
    double sx = 0, sy = 0, n = 0;
    for (int r = 0; r < rgb.rows; ++r)
      for (int c = 0; c < rgb.cols; ++c)
        if (rgb.at<cv::Vec3b>(r, c)[0] > 128) sx += c, sy += r, n += 1;
    if (n == 0) return e_(0.5, 0.5);
    return e_(sx / n / (kImage - 1), sy / n / (kImage - 1));
  }
  MatrixRowF dense_features(const cv::Mat&) const override { return MatrixRowF(); }

 private:
  Embedding e_;
};

/// Knows the embedding: a chunk of k equal steps that realise dz in the plane.
class PlaneHead : public ActionHead {
 public:
  PlaneHead(Embedding e, int chunk, std::string hash = "") : e_(std::move(e)) {
    spec_.tokens = 2;
    spec_.dim = 4;
    spec_.input_dim = 8;
    spec_.chunk = chunk;
    spec_.action_dim = 2;
    spec_.encoder_hash = std::move(hash);
    spec_.test_mse = 0.1;
  }
  std::string kind() const override { return "linear"; }
  const HeadSpec& spec() const override { return spec_; }
  Eigen::MatrixXd predict_rows(const Eigen::MatrixXd& in) const override {
    if (in.cols() != 8) throw std::invalid_argument("PlaneHead: width");
    Eigen::MatrixXd out(in.rows(), spec_.chunk * 2);
    const Eigen::Vector2d zero = e_.inverse(LatentState::from_flat(Eigen::VectorXf::Zero(8), 2, 4));
    for (long r = 0; r < in.rows(); ++r) {
      const Eigen::VectorXf dz = in.row(r).transpose().cast<float>();
      // inverse() includes the offset; remove it for a displacement.
      const Eigen::Vector2d d = e_.inverse(LatentState::from_flat(dz, 2, 4)) - zero;
      for (int s = 0; s < spec_.chunk; ++s) out.block(r, 2 * s, 1, 2) = (d / spec_.chunk).transpose();
    }
    return out;
  }
  void save(const std::filesystem::path&) const override {}

 private:
  Embedding e_;
  HeadSpec spec_;
};

/// The point moves by the (clipped) action unless that enters a wall.
class PointWorld : public sim::Environment {
 public:
  using sim::Environment::success;
  std::string name() const override { return "test_point"; }
  sim::ActionSpec action_spec() const override {
    sim::ActionSpec a;
    a.dim = 2;
    a.low = Eigen::Vector2d::Constant(-0.03);
    a.high = Eigen::Vector2d::Constant(0.03);
    return a;
  }
  std::vector<std::string> state_names() const override { return {"x", "y"}; }
  std::vector<int> goal_indices() const override { return {0, 1}; }
  double success_threshold() const override { return 0.03; }
  int max_episode_steps() const override { return 200; }
  void reset(uint64_t) override {
    s_ = Eigen::Vector2d(0.2, 0.3);
    steps_ = 0;
  }
  sim::StepResult step(const Eigen::VectorXd& a) override {
    const Eigen::Vector2d c = a.cwiseMax(-0.03).cwiseMin(0.03);
    const Eigen::Vector2d n = s_ + c;
    if (physically_free(n.x(), n.y())) s_ = n;
    ++steps_;
    return {success(), steps_ >= max_episode_steps()};
  }
  Eigen::VectorXd state() const override { return s_; }
  void set_state(const Eigen::VectorXd& s) override { s_ = s; }
  cv::Mat render(const sim::RenderOptions&) override { return draw_world(s_.x(), s_.y()); }
  Eigen::VectorXd goal() const override { return g_; }
  void set_goal(const Eigen::VectorXd& g) override { g_ = g; }
  Eigen::VectorXd sample_goal(std::mt19937_64&) const override { return Eigen::Vector2d(0.8, 0.3); }
  bool success(const Eigen::VectorXd& g) const override { return (s_ - g).norm() < success_threshold(); }
  int steps() const override { return steps_; }

 private:
  Eigen::Vector2d s_{0.2, 0.3}, g_{0.8, 0.3};
  int steps_ = 0;
};

}  // namespace stamo::testing
