#include "stamo/latent/encoder.h"

#include <algorithm>
#include <cstddef>
#include <vector>
#include <exception>
#include <thread>

namespace stamo {
namespace {

/// Runs f(i) for i in [0, n) on up to hardware_concurrency threads, each over a
/// contiguous chunk; the first exception (lowest chunk) is rethrown.
template <class F>
void parallel_chunks(size_t n, F&& f) {
  if (n == 0) return;
  const size_t hw = std::max(1u, std::thread::hardware_concurrency());
  const size_t workers = std::min(n, hw);
  if (workers == 1) {
    for (size_t i = 0; i < n; ++i) f(i);
    return;
  }
  std::vector<std::exception_ptr> errors(workers);
  std::vector<std::thread> threads;
  threads.reserve(workers);
  const size_t chunk = (n + workers - 1) / workers;
  for (size_t w = 0; w < workers; ++w) {
    const size_t lo = w * chunk, hi = std::min(n, lo + chunk);
    threads.emplace_back([&, w, lo, hi] {
      try {
        for (size_t i = lo; i < hi; ++i) f(i);
      } catch (...) {
        errors[w] = std::current_exception();
      }
    });
  }
  for (auto& t : threads) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace

std::vector<LatentState> Encoder::encode_batch(const std::vector<cv::Mat>& rgb) const {
  std::vector<LatentState> out(rgb.size());
  parallel_chunks(rgb.size(), [&](size_t i) { out[i] = encode(rgb[i]); });
  return out;
}

std::vector<MatrixRowF> Encoder::dense_features_batch(const std::vector<cv::Mat>& rgb) const {
  std::vector<MatrixRowF> out(rgb.size());
  parallel_chunks(rgb.size(), [&](size_t i) { out[i] = dense_features(rgb[i]); });
  return out;
}

}  // namespace stamo
