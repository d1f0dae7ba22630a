// TorchScriptSidecar: the JSON sidecar of a TorchScript encoder (torchscript_encoder.h). Kept
// apart from the encoder so that it builds without libtorch (fuzz/fuzz_sidecar.cc).
#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "stamo/common/json_integer.h"
#include "stamo/common/text.h"
#include "stamo/latent/torchscript_encoder.h"

namespace stamo {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

[[noreturn]] void fail(const std::string& origin, const std::string& what) {
  throw std::runtime_error(origin + ": " + what);
}

template <class T>
T get(const json& j, const char* k, const std::string& origin);

/// An array of ints (a shape): every element an integer within int's range.
template <>
std::vector<int> get<std::vector<int>>(const json& j, const char* k, const std::string& origin) {
  auto it = j.find(k);
  if (it == j.end()) fail(origin, "missing key '" + std::string(k) + "'");
  if (!it->is_array()) fail(origin, "key '" + std::string(k) + "' must be an array of integers (" + it->dump() + ")");
  std::vector<int> out;
  for (const json& e : *it) {
    const auto x = json_integer<int>(e);
    if (!x) fail(origin, "key '" + std::string(k) + "' must hold integers within int's range (" + e.dump() + ")");
    out.push_back(*x);
  }
  return out;
}

template <class T>
T get(const json& j, const char* k, const std::string& origin) {
  auto it = j.find(k);
  if (it == j.end()) fail(origin, "missing key '" + std::string(k) + "'");
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    if (const auto x = json_integer<T>(*it)) return *x;
    fail(origin, "key '" + std::string(k) + "' must be an integer within [" +
                     std::to_string(std::numeric_limits<T>::min()) + ", " +
                     std::to_string(std::numeric_limits<T>::max()) + "] (" + it->dump() + ")");
  }
  try {
    return it->get<T>();
  } catch (const json::exception&) {
    fail(origin, "key '" + std::string(k) + "' has the wrong type (" + it->dump() + ")");
  }
}

/// `x` (the value of key `k`) as a float: finite and within float's range (a double beyond it
/// would become inf, or, converted, undefined behaviour).
float to_float(double x, const char* k, const std::string& origin) {
  if (!std::isfinite(x) || std::fabs(x) > static_cast<double>(std::numeric_limits<float>::max()))
    fail(origin, "key '" + std::string(k) + "' holds " + std::to_string(x) + ", not a finite float");
  return static_cast<float>(x);
}

std::array<float, 3> get3(const json& j, const char* k, std::array<float, 3> fallback,
                          const std::string& origin) {
  if (!j.contains(k)) return fallback;
  const auto v = get<std::vector<double>>(j, k, origin);
  if (v.size() != 3)
    fail(origin, "key '" + std::string(k) + "' must have 3 values, got " + std::to_string(v.size()));
  return {to_float(v[0], k, origin), to_float(v[1], k, origin), to_float(v[2], k, origin)};
}

}  // namespace

std::string_view to_string(ChannelOrder order) { return order == ChannelOrder::kBgr ? "bgr" : "rgb"; }

ChannelOrder parse_channel_order(std::string_view name) {
  if (name == "rgb") return ChannelOrder::kRgb;
  if (name == "bgr") return ChannelOrder::kBgr;
  throw std::invalid_argument("unknown channel order '" + escape_for_message(name, 64) + "' (rgb, bgr)");
}

std::string TorchScriptSidecar::to_json() const {
  json j = {{"width", width},
            {"height", height},
            {"channel_order", std::string(stamo::to_string(channel_order))},
            {"scale", scale},
            {"mean", mean},
            {"std", std},
            {"output_shape", {1, tokens, dim}}};
  if (!dense_method.empty()) {
    j["dense_method"] = dense_method;
    if (dense_tokens > 0) j["dense_shape"] = {1, dense_tokens, dense_dim};
  }
  return j.dump(2) + "\n";
}

TorchScriptSidecar TorchScriptSidecar::from_json(const std::string& text, const std::string& origin) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number too large for a double
    fail(origin, std::string("sidecar is not valid JSON (") + e.what() + ")");
  }
  if (!j.is_object()) fail(origin, "sidecar is not a JSON object");
  TorchScriptSidecar s;
  s.width = get<int>(j, "width", origin);
  s.height = get<int>(j, "height", origin);
  if (s.width <= 0 || s.height <= 0)
    fail(origin, "input size " + std::to_string(s.width) + "x" + std::to_string(s.height) +
                     " is not positive");
  if (j.contains("channel_order")) {
    try {
      s.channel_order = parse_channel_order(get<std::string>(j, "channel_order", origin));
    } catch (const std::invalid_argument& e) {
      fail(origin, std::string("channel_order: ") + e.what());
    }
  }
  if (j.contains("scale")) s.scale = to_float(get<double>(j, "scale", origin), "scale", origin);
  s.mean = get3(j, "mean", s.mean, origin);
  s.std = get3(j, "std", s.std, origin);
  for (float v : s.std)
    if (!(v != 0.f)) fail(origin, "std contains " + std::to_string(v));
  const auto out = get<std::vector<int>>(j, "output_shape", origin);
  if (out.size() != 3 || out[0] != 1 || out[1] <= 0 || out[2] <= 0)
    fail(origin, "output_shape " + json(out).dump() + " is not [1, T, D] with T, D > 0");
  s.tokens = out[1];
  s.dim = out[2];
  if (j.contains("dense_method") && !j.at("dense_method").is_null())
    s.dense_method = get<std::string>(j, "dense_method", origin);
  if (j.contains("dense_shape") && !j.at("dense_shape").is_null()) {
    const auto d = get<std::vector<int>>(j, "dense_shape", origin);
    if (d.size() != 3 || d[0] != 1 || d[1] <= 0 || d[2] <= 0)
      fail(origin, "dense_shape " + json(d).dump() + " is not [1, N, d] with N, d > 0");
    if (s.dense_method.empty()) fail(origin, "dense_shape given without dense_method");
    s.dense_tokens = d[1];
    s.dense_dim = d[2];
  }
  return s;
}

TorchScriptSidecar TorchScriptSidecar::read(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read TorchScript sidecar '" + path.string() + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return from_json(ss.str(), path.string());
}

}  // namespace stamo
