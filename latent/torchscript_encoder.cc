#include "stamo/latent/torchscript_encoder.h"

#include <torch/script.h>

#include <cstring>
#include <fstream>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "stamo/latent/hash.h"

namespace stamo {
namespace fs = std::filesystem;

namespace {

std::string shape_str(const std::vector<int64_t>& s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

std::string shape_str(c10::IntArrayRef s) { return shape_str(std::vector<int64_t>(s.begin(), s.end())); }

std::string first_line(const std::string& s) {
  const auto n = s.find('\n');
  return n == std::string::npos ? s : s.substr(0, n);
}

/// The last non-empty line (TorchScript interpreter errors end with the cause).
std::string last_line(const std::string& s) {
  size_t end = s.find_last_not_of(" \n");
  if (end == std::string::npos) return s;
  const size_t start = s.rfind('\n', end);
  return s.substr(start == std::string::npos ? 0 : start + 1, end + 1 - (start == std::string::npos ? 0 : start + 1));
}

}  // namespace

// ---------------------------------------------------------------- encoder

struct TorchScriptEncoder::Impl {
  fs::path file;
  TorchScriptSidecar sc;
  std::string hash;
  mutable std::mutex mu;
  mutable torch::jit::Module module;

  torch::Tensor run(const torch::Tensor& x, const std::string& method) const;
};

std::vector<float> TorchScriptEncoder::preprocess(const cv::Mat& rgb) const {
  const auto& sc = impl_->sc;
  if (rgb.empty()) throw std::invalid_argument("TorchScriptEncoder: empty image");
  if (rgb.type() != CV_8UC3)
    throw std::invalid_argument("TorchScriptEncoder: image type " + std::to_string(rgb.type()) +
                                " is not CV_8UC3 (RGB)");
  cv::Mat img = rgb;
  if (img.cols != sc.width || img.rows != sc.height) {
    const bool shrink = img.cols * img.rows > sc.width * sc.height;
    cv::resize(rgb, img, cv::Size(sc.width, sc.height), 0, 0,
               shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  }
  const bool bgr = sc.channel_order == ChannelOrder::kBgr;
  const size_t plane = static_cast<size_t>(sc.width) * sc.height;
  std::vector<float> out(3 * plane);
  for (int y = 0; y < sc.height; ++y) {
    const auto* row = img.ptr<cv::Vec3b>(y);
    for (int x = 0; x < sc.width; ++x) {
      for (int c = 0; c < 3; ++c) {
        const int src = bgr ? 2 - c : c;
        out[c * plane + static_cast<size_t>(y) * sc.width + x] =
            (static_cast<float>(row[x][src]) * sc.scale - sc.mean[c]) / sc.std[c];
      }
    }
  }
  return out;
}

torch::Tensor TorchScriptEncoder::Impl::run(const torch::Tensor& x, const std::string& method) const {
  std::lock_guard<std::mutex> lock(mu);
  torch::NoGradGuard no_grad;
  c10::IValue out = method == "forward" ? module.forward({x}) : module.get_method(method)({x});
  if (!out.isTensor())
    throw std::runtime_error("TorchScript module '" + file.string() + "': " + method +
                             " returned " + out.tagKind() + ", expected a tensor");
  return out.toTensor().to(torch::kFloat32).contiguous();
}

namespace {
MatrixRowF to_matrix(const torch::Tensor& t) {
  MatrixRowF m(t.size(1), t.size(2));
  std::memcpy(m.data(), t.data_ptr<float>(), sizeof(float) * static_cast<size_t>(m.size()));
  return m;
}
}  // namespace

TorchScriptEncoder::TorchScriptEncoder(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
TorchScriptEncoder::~TorchScriptEncoder() = default;

std::unique_ptr<TorchScriptEncoder> TorchScriptEncoder::load(const fs::path& file,
                                                             const fs::path& sidecar) {
  const fs::path sc_path = sidecar.empty() ? fs::path(file.string() + ".json") : sidecar;
  if (!fs::is_regular_file(file))
    throw std::runtime_error("TorchScript encoder '" + file.string() + "' does not exist");
  if (!fs::is_regular_file(sc_path))
    throw std::runtime_error("TorchScript encoder '" + file.string() + "': sidecar '" +
                             sc_path.string() + "' does not exist");
  return load(file, TorchScriptSidecar::read(sc_path));
}

std::unique_ptr<TorchScriptEncoder> TorchScriptEncoder::load(const fs::path& file,
                                                             const TorchScriptSidecar& sc) {
  if (!fs::is_regular_file(file))
    throw std::runtime_error("TorchScript encoder '" + file.string() + "' does not exist");
  auto impl = std::make_unique<Impl>();
  impl->file = file;
  impl->sc = sc;
  impl->hash = file_hash(file);
  try {
    impl->module = torch::jit::load(file.string(), torch::kCPU);
  } catch (const c10::Error& e) {
    throw std::runtime_error("'" + file.string() + "' is not a loadable TorchScript module (" +
                             first_line(e.what_without_backtrace()) + ")");
  } catch (const std::exception& e) {
    throw std::runtime_error("'" + file.string() + "' is not a loadable TorchScript module (" +
                             first_line(e.what()) + ")");
  }
  impl->module.eval();
  if (!impl->module.find_method("forward"))
    throw std::runtime_error("TorchScript module '" + file.string() + "' has no forward method");
  if (!sc.dense_method.empty() && !impl->module.find_method(sc.dense_method))
    throw std::runtime_error("TorchScript module '" + file.string() + "' has no method '" +
                             sc.dense_method + "' (the sidecar's dense_method)");

  // Dummy forward on a zero input of the sidecar's size: checks the shapes.
  const std::vector<int64_t> in_shape{1, 3, sc.height, sc.width};
  const torch::Tensor zero = torch::zeros(in_shape, torch::kFloat32);
  auto check = [&](const std::string& method, const std::vector<int64_t>& expected,
                   const char* what) {
    torch::Tensor out;
    try {
      out = impl->run(zero, method);
    } catch (const c10::Error& e) {
      throw std::runtime_error("TorchScript module '" + file.string() + "': " + method +
                               " fails on the sidecar's input " + shape_str(in_shape) + " (" +
                               first_line(e.what_without_backtrace()) + ")");
    } catch (const std::runtime_error& e) {  // torch::jit::JITException: interpreter traceback
      throw std::runtime_error("TorchScript module '" + file.string() + "': " + method +
                               " fails on the sidecar's input " + shape_str(in_shape) + " (" +
                               last_line(e.what()) + ")");
    }
    const bool rank_ok = out.dim() == 3 && out.size(0) == 1;
    bool ok = rank_ok;
    for (size_t i = 0; ok && i < 3; ++i)
      if (expected[i] > 0 && out.size(static_cast<int64_t>(i)) != expected[i]) ok = false;
    if (!ok)
      throw std::runtime_error("TorchScript module '" + file.string() + "': " + method +
                               " returns shape " + shape_str(out.sizes()) + " but the sidecar's " +
                               what + " is " + shape_str(expected));
    return out;
  };
  check("forward", {1, sc.tokens, sc.dim}, "output_shape");
  if (!sc.dense_method.empty()) {
    const auto d = check(sc.dense_method,
                         {1, sc.dense_tokens > 0 ? sc.dense_tokens : -1,
                          sc.dense_tokens > 0 ? sc.dense_dim : -1},
                         "dense_shape");
    impl->sc.dense_tokens = static_cast<int>(d.size(1));
    impl->sc.dense_dim = static_cast<int>(d.size(2));
  }
  return std::unique_ptr<TorchScriptEncoder>(new TorchScriptEncoder(std::move(impl)));
}

EncoderInfo TorchScriptEncoder::info() const {
  const auto& sc = impl_->sc;
  EncoderInfo i;
  i.kind = "torchscript";
  i.tokens = sc.tokens;
  i.dim = sc.dim;
  i.width = sc.width;
  i.height = sc.height;
  std::ostringstream p;
  p << to_string(sc.channel_order) << " * " << sc.scale << ", mean [" << sc.mean[0] << ", " << sc.mean[1]
    << ", " << sc.mean[2] << "], std [" << sc.std[0] << ", " << sc.std[1] << ", " << sc.std[2]
    << "], resized to " << sc.width << "x" << sc.height;
  i.preprocessing = p.str();
  i.dense_tokens = sc.dense_tokens;
  i.dense_dim = sc.dense_dim;
  i.hash = impl_->hash;
  return i;
}

const TorchScriptSidecar& TorchScriptEncoder::sidecar() const { return impl_->sc; }

namespace {
torch::Tensor to_tensor(std::vector<float> v, int h, int w) {
  return torch::from_blob(v.data(), {1, 3, h, w}, torch::kFloat32).clone();
}
}  // namespace

LatentState TorchScriptEncoder::encode(const cv::Mat& rgb) const {
  const auto& sc = impl_->sc;
  const torch::Tensor out = impl_->run(to_tensor(preprocess(rgb), sc.height, sc.width), "forward");
  if (out.dim() != 3 || out.size(0) != 1 || out.size(1) != sc.tokens || out.size(2) != sc.dim)
    throw std::runtime_error("TorchScript module '" + impl_->file.string() + "' returned " +
                             shape_str(out.sizes()) + ", expected " +
                             shape_str(std::vector<int64_t>{1, sc.tokens, sc.dim}));
  return LatentState(to_matrix(out));
}

std::vector<LatentState> TorchScriptEncoder::encode_batch(const std::vector<cv::Mat>& rgb) const {
  std::vector<LatentState> out;
  out.reserve(rgb.size());
  for (const auto& im : rgb) out.push_back(encode(im));
  return out;
}

MatrixRowF TorchScriptEncoder::dense_features(const cv::Mat& rgb) const {
  const auto& sc = impl_->sc;
  if (sc.dense_method.empty())
    throw std::runtime_error("TorchScript encoder '" + impl_->file.string() +
                             "' has no dense features (no dense_method in its sidecar)");
  const torch::Tensor out =
      impl_->run(to_tensor(preprocess(rgb), sc.height, sc.width), sc.dense_method);
  if (out.dim() != 3 || out.size(0) != 1 || out.size(1) != sc.dense_tokens ||
      out.size(2) != sc.dense_dim)
    throw std::runtime_error("TorchScript module '" + impl_->file.string() + "': " +
                             sc.dense_method + " returned " + shape_str(out.sizes()) +
                             ", expected " +
                             shape_str(std::vector<int64_t>{1, sc.dense_tokens, sc.dense_dim}));
  return to_matrix(out);
}

std::vector<MatrixRowF> TorchScriptEncoder::dense_features_batch(
    const std::vector<cv::Mat>& rgb) const {
  std::vector<MatrixRowF> out;
  out.reserve(rgb.size());
  for (const auto& im : rgb) out.push_back(dense_features(im));
  return out;
}

std::unique_ptr<Encoder> load_torchscript_encoder(const fs::path& file, const fs::path& sidecar) {
  return TorchScriptEncoder::load(file, sidecar);
}

}  // namespace stamo
