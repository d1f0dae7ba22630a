#include "stamo/latent/stamo_encoder.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "stamo/common/atomic_file.h"
#include "stamo/common/hash.h"
#include "stamo/common/json_options.h"
#include "stamo/common/text.h"
#include "stamo_net.h"

namespace stamo {

namespace F = torch::nn::functional;

std::string_view to_string(StamoCompressor compressor) {
  return compressor == StamoCompressor::kLinear ? "linear" : "attention";
}

StamoCompressor parse_stamo_compressor(std::string_view name) {
  if (name == "attention") return StamoCompressor::kAttention;
  if (name == "linear") return StamoCompressor::kLinear;
  throw std::invalid_argument("unknown compressor '" + escape_for_message(name, 64) + "' (attention, linear)");
}

void to_json(nlohmann::json& j, StamoCompressor v) { j = std::string(to_string(v)); }
void from_json(const nlohmann::json& j, StamoCompressor& v) {
  v = parse_stamo_compressor(json_name(j, "compressor"));
}

// ---------------------------------------------------------------- modules

BackboneImpl::BackboneImpl(const StamoEncoderOptions& o) {
  const int f = o.feature_dim;
  c1 = register_module("c1", torch::nn::Conv2d(torch::nn::Conv2dOptions(3, 32, 4).stride(2).padding(1)));
  c2 = register_module("c2", torch::nn::Conv2d(torch::nn::Conv2dOptions(32, f, 4).stride(2).padding(1)));
  c3 = register_module("c3", torch::nn::Conv2d(torch::nn::Conv2dOptions(f, f, 4).stride(2).padding(1)));
  c4 = register_module("c4", torch::nn::Conv2d(torch::nn::Conv2dOptions(f, f, 3).stride(1).padding(1)));
}

torch::Tensor BackboneImpl::forward(torch::Tensor x) {
  x = F::gelu(c1(x));
  x = F::gelu(c2(x));
  x = F::gelu(c3(x));
  return c4(x);
}

namespace {

/// Fixed positional basis per patch: x, y in [-1,1] and sin/cos at 3 frequencies.
torch::Tensor positional_basis(int grid) {
  const int n = grid * grid, p = 14;
  auto b = torch::zeros({n, p});
  auto a = b.accessor<float, 2>();
  for (int r = 0; r < grid; ++r)
    for (int c = 0; c < grid; ++c) {
      const int i = r * grid + c;
      const float x = grid == 1 ? 0.f : -1.f + 2.f * c / (grid - 1);
      const float y = grid == 1 ? 0.f : -1.f + 2.f * r / (grid - 1);
      a[i][0] = x;
      a[i][1] = y;
      int k = 2;
      for (float f : {1.f, 2.f, 4.f}) {
        a[i][k++] = std::sin(static_cast<float>(M_PI) * f * x * 0.5f);
        a[i][k++] = std::cos(static_cast<float>(M_PI) * f * x * 0.5f);
        a[i][k++] = std::sin(static_cast<float>(M_PI) * f * y * 0.5f);
        a[i][k++] = std::cos(static_cast<float>(M_PI) * f * y * 0.5f);
      }
    }
  return b;
}

}  // namespace

CompressorImpl::CompressorImpl(const StamoEncoderOptions& o) : opt(o) {
  const int f = o.feature_dim, n = o.grid * o.grid;
  if (o.compressor == StamoCompressor::kAttention) {
    attention = true;
    if (f % o.heads != 0)
      throw std::invalid_argument("stamo encoder: feature_dim " + std::to_string(f) +
                                  " is not divisible by heads " + std::to_string(o.heads));
    queries = register_parameter("queries", torch::randn({o.tokens, f}) * 0.5);
    pos_basis = register_buffer("pos_basis", positional_basis(o.grid));
    pos_proj = register_module("pos_proj", torch::nn::Linear(14, f));
    norm = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({f})));
    wq = register_module("wq", torch::nn::Linear(f, f));
    wk = register_module("wk", torch::nn::Linear(f, f));
    wv = register_module("wv", torch::nn::Linear(f, f));
    wo = register_module("wo", torch::nn::Linear(f, f));
    m1 = register_module("m1", torch::nn::Linear(f, 2 * f));
    m2 = register_module("m2", torch::nn::Linear(2 * f, o.dim));
  } else if (o.compressor == StamoCompressor::kLinear) {
    attention = false;
    lin = register_module("lin", torch::nn::Linear(n * f, o.tokens * o.dim));
  } else {
    throw std::invalid_argument("stamo encoder: compressor must be attention or linear, got " +
                                std::to_string(static_cast<int>(o.compressor)));
  }
  latent_norm = register_module(
      "latent_norm", torch::nn::BatchNorm1d(torch::nn::BatchNorm1dOptions(o.tokens * o.dim).affine(false)));
}

torch::Tensor CompressorImpl::forward(torch::Tensor feats) {
  const int64_t b = feats.size(0);
  if (!attention) return latent_norm(lin(feats.flatten(1))).view({b, opt.tokens, opt.dim});
  const int64_t f = opt.feature_dim, h = opt.heads, dh = f / h, t = opt.tokens;
  auto tok = feats.flatten(2).transpose(1, 2);  // [B,N,F]
  const int64_t n = tok.size(1);
  auto kv = norm(tok) + pos_proj(pos_basis).unsqueeze(0);
  auto q = wq(queries).view({1, t, h, dh}).permute({0, 2, 1, 3});       // [1,H,T,dh]
  auto k = wk(kv).view({b, n, h, dh}).permute({0, 2, 1, 3});            // [B,H,N,dh]
  auto v = wv(kv).view({b, n, h, dh}).permute({0, 2, 1, 3});            // [B,H,N,dh]
  auto att = torch::softmax(torch::matmul(q, k.transpose(2, 3)) / std::sqrt(double(dh)), -1);
  auto o = torch::matmul(att, v).permute({0, 2, 1, 3}).reshape({b, t, f});
  o = wo(o) + queries.unsqueeze(0);
  return latent_norm(m2(F::gelu(m1(o))).reshape({b, t * opt.dim})).view({b, t, opt.dim});  // [B,T,D]
}

DecoderImpl::DecoderImpl(const StamoEncoderOptions& o) : opt(o) {
  const int c = o.decoder_channels, g = o.decoder_grid, l = o.tokens * o.dim;
  w1 = register_parameter("w1", torch::empty({c, l + 2, 3, 3}));
  torch::nn::init::kaiming_uniform_(w1, std::sqrt(5.0));
  const double bound = 1.0 / std::sqrt(double((l + 2) * 9));
  b1 = register_parameter("b1", torch::empty({c}).uniform_(-bound, bound));
  auto lin = torch::linspace(-1, 1, g);
  auto yy = lin.view({g, 1}).expand({g, g});
  auto xx = lin.view({1, g}).expand({g, g});
  coords = register_buffer("coords", torch::stack({xx, yy}).unsqueeze(0).contiguous());
  auto valid_t = torch::zeros({9, g, g});
  auto va = valid_t.accessor<float, 3>();
  for (int di = 0; di < 3; ++di)
    for (int dj = 0; dj < 3; ++dj)
      for (int i = 0; i < g; ++i)
        for (int j = 0; j < g; ++j) {
          const int si = i + di - 1, sj = j + dj - 1;
          va[di * 3 + dj][i][j] = (si >= 0 && si < g && sj >= 0 && sj < g) ? 1.f : 0.f;
        }
  valid = register_buffer("valid", valid_t);
  c2 = register_module("c2", torch::nn::Conv2d(torch::nn::Conv2dOptions(c, c, 3).padding(1)));
  c3 = register_module("c3", torch::nn::Conv2d(torch::nn::Conv2dOptions(c, c, 3).padding(1)));
  c4 = register_module("c4", torch::nn::Conv2d(torch::nn::Conv2dOptions(c, 3, 3).padding(1)));
  if (o.decoder_canvas) canvas = register_parameter("canvas", torch::zeros({1, 3, o.image_size, o.image_size}));
}

torch::Tensor DecoderImpl::forward(torch::Tensor z) {
  const int64_t b = z.size(0), c = opt.decoder_channels, g = opt.decoder_grid;
  const int64_t l = int64_t(opt.tokens) * opt.dim;
  auto zf = z.reshape({b, l});
  // conv3x3(tile(z)) with zero padding == sum_k valid_k * (W_k z): no tiling needed.
  auto wz = w1.narrow(1, 0, l).reshape({c, l, 9});                       // [C,L,9]
  auto u = torch::einsum("bl,clk->bck", {zf, wz});                        // [B,C,9]
  auto hz = torch::matmul(u, valid.view({9, g * g})).view({b, c, g, g});  // [B,C,G,G]
  auto hc = F::conv2d(coords, w1.narrow(1, l, 2), F::Conv2dFuncOptions().padding(1));
  auto h = F::gelu(hz + hc + b1.view({1, c, 1, 1}));
  h = F::gelu(c2(h));
  h = F::gelu(c3(h));
  auto out = c4(h);
  if (g != opt.image_size)
    out = F::interpolate(out, F::InterpolateFuncOptions()
                                  .size(std::vector<int64_t>{opt.image_size, opt.image_size})
                                  .mode(torch::kBilinear)
                                  .align_corners(false));
  if (opt.decoder_canvas) out = out + canvas;
  return out;
}

StamoNetImpl::StamoNetImpl(const StamoEncoderOptions& o) : opt(o) {
  backbone = register_module("backbone", Backbone(o));
  compressor = register_module("compressor", Compressor(o));
  decoder = register_module("decoder", Decoder(o));
}

// ---------------------------------------------------------------- helpers

std::string options_to_json(const StamoEncoderOptions& o) {
  nlohmann::json j = {{"tokens", o.tokens},         {"dim", o.dim},
                      {"image_size", o.image_size}, {"feature_dim", o.feature_dim},
                      {"grid", o.grid},             {"heads", o.heads},
                      {"compressor", o.compressor}, {"decoder_grid", o.decoder_grid},
                      {"decoder_channels", o.decoder_channels}};
  if (o.decoder_canvas) j["decoder_canvas"] = true;  // absent = false: files from before the option read unchanged
  return j.dump();
}

StamoEncoderOptions options_from_json(const std::string& text) {
  const auto j = nlohmann::json::parse(text);
  StamoEncoderOptions o;
  o.tokens = j.at("tokens");
  o.dim = j.at("dim");
  o.image_size = j.at("image_size");
  o.feature_dim = j.at("feature_dim");
  o.grid = j.at("grid");
  o.heads = j.at("heads");
  o.compressor = j.at("compressor").get<StamoCompressor>();
  o.decoder_grid = j.at("decoder_grid");
  o.decoder_channels = j.at("decoder_channels");
  o.decoder_canvas = j.value("decoder_canvas", false);
  return o;
}

void StamoEncoderOptions::validate() const {
  auto bad = [](const std::string& what, int v) {
    throw std::invalid_argument("stamo encoder: invalid " + what + " " + std::to_string(v));
  };
  if (tokens < 1 || tokens > 64) bad("tokens", tokens);
  if (dim < 1 || dim > 4096) bad("dim", dim);
  if (image_size < 8 || image_size % 8 != 0) bad("image_size (must be a multiple of 8)", image_size);
  if (grid != image_size / 8) bad("grid (must be image_size / 8)", grid);
  if (feature_dim < 1) bad("feature_dim", feature_dim);
  if (heads < 1) bad("heads", heads);
  if (decoder_grid < 1) bad("decoder_grid", decoder_grid);
  if (decoder_channels < 1) bad("decoder_channels", decoder_channels);
  if (compressor != StamoCompressor::kAttention && compressor != StamoCompressor::kLinear)
    bad("compressor (must be attention or linear)", static_cast<int>(compressor));
}

namespace {

std::filesystem::path encoder_file(const std::filesystem::path& dir_or_file) {
  if (std::filesystem::is_directory(dir_or_file)) return dir_or_file / kStamoEncoderFile;
  return dir_or_file;
}

std::string first_line(const std::string& s) {
  const auto p = s.find('\n');
  return p == std::string::npos ? s : s.substr(0, p);
}

}  // namespace

torch::Tensor images_to_tensor(const std::vector<cv::Mat>& rgb, int size) {
  auto out = torch::empty({static_cast<int64_t>(rgb.size()), size, size, 3}, torch::kUInt8);
  for (size_t i = 0; i < rgb.size(); ++i) {
    const cv::Mat& m = rgb[i];
    if (m.empty())
      throw std::invalid_argument("stamo encoder: empty image (batch index " + std::to_string(i) + ")");
    if (m.type() != CV_8UC3)
      throw std::invalid_argument("stamo encoder: image " + std::to_string(i) + " has OpenCV type " +
                                  std::to_string(m.type()) + ", expected CV_8UC3 (" +
                                  std::to_string(CV_8UC3) + ") RGB");
    cv::Mat s = m;
    if (m.cols != size || m.rows != size) cv::resize(m, s, cv::Size(size, size), 0, 0, cv::INTER_AREA);
    if (!s.isContinuous()) s = s.clone();
    std::memcpy(out[static_cast<int64_t>(i)].data_ptr<uint8_t>(), s.data, size_t(size) * size * 3);
  }
  return out.permute({0, 3, 1, 2}).to(torch::kFloat32).div_(255.0f).contiguous();
}

std::vector<cv::Mat> tensor_to_images(const torch::Tensor& x) {
  auto t = x.detach().clamp(0, 1).mul(255.0f).round().to(torch::kUInt8).permute({0, 2, 3, 1}).contiguous();
  std::vector<cv::Mat> out;
  const int64_t b = t.size(0), h = t.size(1), w = t.size(2);
  for (int64_t i = 0; i < b; ++i) {
    cv::Mat m(static_cast<int>(h), static_cast<int>(w), CV_8UC3);
    std::memcpy(m.data, t[i].data_ptr<uint8_t>(), size_t(h * w * 3));
    out.push_back(m);
  }
  return out;
}

// ---------------------------------------------------------------- StamoEncoder

StamoEncoder::StamoEncoder(const StamoEncoderOptions& options, uint64_t seed) : impl_(std::make_unique<Impl>()) {
  options.validate();
  impl_->opt = options;
  torch::manual_seed(seed);  // torch initialisers draw from its default generator
  impl_->net = StamoNet(options);
  impl_->net->eval();
}

StamoEncoder::~StamoEncoder() = default;
StamoEncoder::StamoEncoder(StamoEncoder&&) noexcept = default;
StamoEncoder& StamoEncoder::operator=(StamoEncoder&&) noexcept = default;

StamoEncoder::Impl& StamoEncoder::impl() { return *impl_; }
const StamoEncoder::Impl& StamoEncoder::impl() const { return *impl_; }
const StamoEncoderOptions& StamoEncoder::options() const { return impl_->opt; }

std::unique_ptr<StamoEncoder> StamoEncoder::load(const std::filesystem::path& dir_or_file) {
  const auto file = encoder_file(dir_or_file);
  if (!std::filesystem::is_regular_file(file))
    throw std::runtime_error("stamo encoder: no such file: " + file.string());
  torch::serialize::InputArchive ar;
  try {
    ar.load_from(file.string());
  } catch (const std::exception& e) {
    throw std::runtime_error("stamo encoder: " + file.string() +
                             " is not a readable encoder file (truncated or foreign): " + first_line(e.what()));
  }
  c10::IValue kind, opts;
  StamoEncoderOptions o;
  try {
    if (!ar.try_read("stamo_kind", kind) || !kind.isString() || kind.toStringRef() != "stamo-builtin" ||
        !ar.try_read("stamo_options", opts) || !opts.isString())
      throw std::runtime_error("missing stamo_kind/stamo_options");
    o = options_from_json(opts.toStringRef());
  } catch (const std::exception& e) {
    throw std::runtime_error("stamo encoder: " + file.string() + " is not a stamo-builtin encoder (" +
                             first_line(e.what()) + ")");
  }
  auto enc = std::make_unique<StamoEncoder>(o, 0);
  try {
    enc->impl_->net->load(ar);
  } catch (const std::exception& e) {
    throw std::runtime_error("stamo encoder: weights in " + file.string() + " do not fit options " +
                             options_to_json(o) + ": " + first_line(e.what()));
  }
  enc->impl_->net->eval();
  return enc;
}

void StamoEncoder::save(const std::filesystem::path& dir_or_file) const {
  std::filesystem::path file = dir_or_file;
  if (dir_or_file.extension() != ".pt") {
    std::filesystem::create_directories(dir_or_file);
    file = dir_or_file / kStamoEncoderFile;
  } else if (file.has_parent_path()) {
    std::filesystem::create_directories(file.parent_path());
  }
  torch::serialize::OutputArchive ar;
  impl_->net->save(ar);
  ar.write("stamo_kind", c10::IValue(std::string("stamo-builtin")));
  ar.write("stamo_options", c10::IValue(options_to_json(impl_->opt)));
  AtomicWriteOptions replace;
  replace.force = true;  // save() replaces: the commands decide (--force, BundleUpdate) before calling it
  write_file_atomic_with(file, [&](const std::filesystem::path& tmp) { ar.save_to(tmp.string()); }, replace);
}

EncoderInfo StamoEncoder::info() const {
  EncoderInfo i;
  i.kind = "stamo-builtin";
  i.tokens = impl_->opt.tokens;
  i.dim = impl_->opt.dim;
  i.width = i.height = impl_->opt.image_size;
  i.preprocessing = "rgb/255, resized INTER_AREA to " + std::to_string(impl_->opt.image_size) + "x" +
                    std::to_string(impl_->opt.image_size);
  i.dense_tokens = impl_->opt.grid * impl_->opt.grid;
  i.dense_dim = impl_->opt.feature_dim;
  // FNV-1a 64 over every parameter and buffer, in registration order: a fingerprint of the weights
  // that head files record (not tamper evidence: the bundle's SHA-256 file hashes are that). Its start
  // value is kFnv1a64ShortBasis, not FNV's offset basis: kept, because the shipped head files record
  // fingerprints computed from it.
  uint64_t h = kFnv1a64ShortBasis;
  auto mix = [&](const torch::Tensor& t) {
    auto c = t.detach().to(torch::kFloat32).contiguous();
    h = fnv1a64(c.data_ptr(), size_t(c.numel()) * sizeof(float), h);
  };
  for (const auto& p : impl_->net->parameters()) mix(p);
  for (const auto& b : impl_->net->buffers()) mix(b);
  i.hash = hash_hex(h);
  return i;
}

std::vector<LatentState> StamoEncoder::encode_batch(const std::vector<cv::Mat>& rgb) const {
  std::vector<LatentState> out;
  out.reserve(rgb.size());
  c10::InferenceMode guard;
  const size_t chunk = 64;
  for (size_t lo = 0; lo < rgb.size(); lo += chunk) {
    std::vector<cv::Mat> part(rgb.begin() + lo, rgb.begin() + std::min(rgb.size(), lo + chunk));
    auto x = images_to_tensor(part, impl_->opt.image_size);
    auto z = impl_->net->compressor(impl_->net->backbone(x)).contiguous();
    for (int64_t i = 0; i < z.size(0); ++i) {
      MatrixRowF m(impl_->opt.tokens, impl_->opt.dim);
      std::memcpy(m.data(), z[i].data_ptr<float>(), sizeof(float) * m.size());
      out.emplace_back(std::move(m));
    }
  }
  return out;
}

LatentState StamoEncoder::encode(const cv::Mat& rgb) const { return encode_batch({rgb}).front(); }

std::vector<MatrixRowF> StamoEncoder::dense_features_batch(const std::vector<cv::Mat>& rgb) const {
  std::vector<MatrixRowF> out;
  out.reserve(rgb.size());
  c10::InferenceMode guard;
  const size_t chunk = 64;
  const int n = impl_->opt.grid * impl_->opt.grid, d = impl_->opt.feature_dim;
  for (size_t lo = 0; lo < rgb.size(); lo += chunk) {
    std::vector<cv::Mat> part(rgb.begin() + lo, rgb.begin() + std::min(rgb.size(), lo + chunk));
    auto f = impl_->net->backbone(images_to_tensor(part, impl_->opt.image_size)).flatten(2).transpose(1, 2).contiguous();
    for (int64_t i = 0; i < f.size(0); ++i) {
      MatrixRowF m(n, d);
      std::memcpy(m.data(), f[i].data_ptr<float>(), sizeof(float) * m.size());
      out.push_back(std::move(m));
    }
  }
  return out;
}

MatrixRowF StamoEncoder::dense_features(const cv::Mat& rgb) const { return dense_features_batch({rgb}).front(); }

std::vector<cv::Mat> StamoEncoder::decode_batch(const std::vector<LatentState>& z) const {
  const int t = impl_->opt.tokens, d = impl_->opt.dim;
  if (z.empty()) return {};
  auto zt = torch::empty({static_cast<int64_t>(z.size()), t, d});
  for (size_t i = 0; i < z.size(); ++i) {
    if (z[i].tokens() != t || z[i].dim() != d)
      throw std::invalid_argument("stamo encoder: cannot decode a " + std::to_string(z[i].tokens()) + "x" +
                                  std::to_string(z[i].dim()) + " latent with a " + std::to_string(t) + "x" +
                                  std::to_string(d) + " decoder");
    std::memcpy(zt[static_cast<int64_t>(i)].data_ptr<float>(), z[i].matrix().data(), sizeof(float) * t * d);
  }
  c10::InferenceMode guard;
  return tensor_to_images(impl_->net->decoder(zt));
}

cv::Mat StamoEncoder::decode(const LatentState& z) const { return decode_batch({z}).front(); }

std::unique_ptr<Encoder> load_stamo_encoder(const std::filesystem::path& dir_or_file) {
  return StamoEncoder::load(dir_or_file);
}

void set_torch_threads(int threads) { at::set_num_threads(std::max(1, threads)); }

void configure_tensor_allocator() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 64 << 20);
#endif
}

void save_stamo_encoder(const StamoEncoder& encoder, const std::filesystem::path& dir_or_file) {
  encoder.save(dir_or_file);
}

}  // namespace stamo
