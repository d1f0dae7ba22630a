#include "renderer.h"

#include <GL/osmesa.h>
#include <mujoco/mujoco.h>

#include <opencv2/core.hpp>
#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "mujoco_util.h"

namespace stamo::sim {

struct Renderer::Impl {
  mjModel* model = nullptr;
  OSMesaContext gl = nullptr;
  std::vector<unsigned char> gl_buffer;  // OSMesa's window buffer (RGBA)
  int buffer_w = 0;
  int buffer_h = 0;
  mjvScene scene{};
  mjrContext context{};
  mjvOption option{};
  mjvPerturb perturb{};
  mjvCamera camera{};
  std::vector<unsigned char> rgb;

  void make_current() {
    if (OSMesaGetCurrentContext() == gl) return;
    if (!OSMesaMakeCurrent(gl, gl_buffer.data(), GL_UNSIGNED_BYTE, buffer_w, buffer_h))
      throw std::runtime_error("OSMesaMakeCurrent failed");
  }

  // (Re)creates the MuJoCo GL resources for an offscreen buffer of at least w x h.
  void make_context(int w, int h) {
    buffer_w = std::max(w, model->vis.global.offwidth);
    buffer_h = std::max(h, model->vis.global.offheight);
    model->vis.global.offwidth = buffer_w;
    model->vis.global.offheight = buffer_h;
    gl_buffer.assign(static_cast<size_t>(buffer_w) * buffer_h * 4, 0);
    if (!OSMesaMakeCurrent(gl, gl_buffer.data(), GL_UNSIGNED_BYTE, buffer_w, buffer_h))
      throw std::runtime_error("OSMesaMakeCurrent failed");
    mjr_freeContext(&context);
    mjr_defaultContext(&context);
    mjr_makeContext(model, &context, mjFONTSCALE_50);
    mjr_setBuffer(mjFB_OFFSCREEN, &context);
    if (context.currentBuffer != mjFB_OFFSCREEN)
      throw std::runtime_error("MuJoCo offscreen framebuffer is not supported by this GL context");
  }
};

Renderer::Renderer(mjModel_* model) : impl_(std::make_unique<Impl>()) {
  install_mujoco_handlers();
  impl_->model = model;
  impl_->gl = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (!impl_->gl) throw std::runtime_error("OSMesaCreateContextExt failed (is libOSMesa / Mesa llvmpipe installed?)");
  mjv_defaultScene(&impl_->scene);
  mjr_defaultContext(&impl_->context);
  try {
    impl_->make_context(model->vis.global.offwidth, model->vis.global.offheight);
    mjv_makeScene(model, &impl_->scene, 500);
  } catch (...) {
    mjr_freeContext(&impl_->context);
    mjv_freeScene(&impl_->scene);
    OSMesaDestroyContext(impl_->gl);
    throw;
  }
  mjv_defaultOption(&impl_->option);
  mjv_defaultPerturb(&impl_->perturb);
  mjv_defaultCamera(&impl_->camera);
  impl_->camera.type = mjCAMERA_FIXED;
}

Renderer::~Renderer() {
  if (!impl_) return;
  if (OSMesaGetCurrentContext() != impl_->gl)
    OSMesaMakeCurrent(impl_->gl, impl_->gl_buffer.data(), GL_UNSIGNED_BYTE, impl_->buffer_w, impl_->buffer_h);
  mjr_freeContext(&impl_->context);
  mjv_freeScene(&impl_->scene);
  OSMesaDestroyContext(impl_->gl);
}

cv::Mat Renderer::render(const mjData_* data, int camera_id, int width, int height, const Decorator& decorate) {
  auto& r = *impl_;
  if (width < 1 || height < 1 || width > 4096 || height > 4096)
    throw std::invalid_argument("render size " + std::to_string(width) + "x" + std::to_string(height) +
                                " is out of range [1, 4096]");
  if (camera_id < 0 || camera_id >= r.model->ncam)
    throw std::invalid_argument("camera id " + std::to_string(camera_id) + " is out of range");
  if (width > r.buffer_w || height > r.buffer_h) r.make_context(width, height);
  r.make_current();
  r.camera.fixedcamid = camera_id;
  mjv_updateScene(r.model, const_cast<mjData*>(data), &r.option, &r.perturb, &r.camera, mjCAT_ALL, &r.scene);
  r.scene.flags[mjRND_SHADOW] = 0;
  r.scene.flags[mjRND_REFLECTION] = 0;
  r.scene.flags[mjRND_SKYBOX] = 0;
  if (decorate) decorate(r.scene);
  const mjrRect viewport{0, 0, width, height};
  mjr_render(viewport, &r.scene, &r.context);
  r.rgb.resize(static_cast<size_t>(width) * height * 3);
  mjr_readPixels(r.rgb.data(), nullptr, viewport, &r.context);
  cv::Mat image(height, width, CV_8UC3);
  const size_t row = static_cast<size_t>(width) * 3;
  for (int y = 0; y < height; ++y)  // GL rows are bottom-up
    std::memcpy(image.ptr(y), r.rgb.data() + static_cast<size_t>(height - 1 - y) * row, row);
  return image;
}

}  // namespace stamo::sim
