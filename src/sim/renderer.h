#pragma once

#include <functional>
#include <memory>
#include <opencv2/core.hpp>

struct mjModel_;
struct mjData_;
struct mjvScene_;

namespace stamo::sim {

/// Headless offscreen MuJoCo renderer on Mesa (OSMesa, CPU). Owns one GL context,
/// which belongs to the thread that made the renderer: use one renderer per thread,
/// and destroy it on that thread. Shadows, reflections and the skybox are off (speed;
/// plain colours only).
class Renderer {
 public:
  /// Makes a GL context and uploads `model`'s assets. The model's offscreen buffer
  /// size may be enlarged later (vis.global.offwidth/offheight, rendering only).
  explicit Renderer(mjModel_* model);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Called after the scene is built from mjData and before drawing; may add
  /// visual-only geoms or change colours, lights and the camera of the scene.
  using Decorator = std::function<void(mjvScene_&)>;

  /// Renders `data` from fixed camera `camera_id` at width x height; returns an RGB
  /// CV_8UC3 image, top row first.
  cv::Mat render(const mjData_* data, int camera_id, int width, int height, const Decorator& decorate = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stamo::sim
