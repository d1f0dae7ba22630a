#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "stamo/latent/encoder.h"
#include "stamo/latent/latent_state.h"

namespace stamo {

/// How the built-in encoder compresses its patch features to the latent. Its name is the spelling
/// of `stamo train-encoder --compressor` and of the options stored in encoder.pt.
enum class StamoCompressor {
  kAttention,  ///< "attention": `tokens` learned queries cross-attending the patches (positional values)
  kLinear,     ///< "linear": one linear map of all patch features
};
/// "attention", "linear".
std::string_view to_string(StamoCompressor compressor);
/// Inverse of to_string; throws std::invalid_argument "unknown compressor 'x' (attention, linear)"
/// (x escaped, cut).
StamoCompressor parse_stamo_compressor(std::string_view name);
/// JSON spelling: the name; reading parses it (std::invalid_argument as parse_stamo_compressor, or
/// for a non-string).
void to_json(nlohmann::json& j, StamoCompressor v);
void from_json(const nlohmann::json& j, StamoCompressor& v);

/// Shape of the built-in StaMo encoder (kind "stamo-builtin"): a conv backbone
/// giving a grid x grid map of `feature_dim` patch features, a compressor to
/// `tokens` x `dim`, and a spatial broadcast decoder used for training and
/// for pictures (reconstruct, interpolate, plan --viz).
struct StamoEncoderOptions {
  int tokens = 2;               ///< T
  int dim = 32;                 ///< D
  int image_size = 64;          ///< input is image_size x image_size RGB
  int feature_dim = 64;         ///< d of the dense patch features
  int grid = 8;                 ///< patch grid side: N = grid * grid patch tokens
  int heads = 4;                ///< attention heads of the compressor
  StamoCompressor compressor = StamoCompressor::kAttention;  ///< patch features -> latent
  int decoder_grid = 32;        ///< the latent is tiled over decoder_grid x decoder_grid
  int decoder_channels = 32;    ///< channels of the decoder's 3x3 convolutions
  /// The decoder adds a learned full-resolution image (initialised to the
  /// training frames' median background) to its upsampled grid output, so the
  /// static scene (walls, table edges) need not pass through the coarse grid.
  bool decoder_canvas = false;
  /// Throws std::invalid_argument naming the value: tokens in [1, 64], dim in [1, 4096], image_size a
  /// multiple of 8 (>= 8) with grid = image_size / 8, feature_dim, heads, decoder_grid and
  /// decoder_channels >= 1, compressor attention or linear.
  void validate() const;
};

/// The built-in encoder. Images of another size than image_size x image_size
/// are resized (INTER_AREA); empty or non-CV_8UC3 images throw
/// std::invalid_argument. All const methods are thread-safe (no autograd,
/// no shared mutable state).
class StamoEncoder : public Encoder {
 public:
  /// A freshly initialised (untrained) encoder; weights drawn from `seed`.
  explicit StamoEncoder(const StamoEncoderOptions& options = {}, uint64_t seed = 0);
  ~StamoEncoder() override;
  StamoEncoder(StamoEncoder&&) noexcept;
  StamoEncoder& operator=(StamoEncoder&&) noexcept;

  /// Loads `dir_or_file` (a bundle folder holding encoder.pt, or the file
  /// itself). Throws std::runtime_error naming the file if it is missing,
  /// truncated or not a stamo-builtin encoder.
  static std::unique_ptr<StamoEncoder> load(const std::filesystem::path& dir_or_file);
  /// Writes the encoder with its decoder to `dir_or_file` (a folder gets
  /// encoder.pt; a path ending in .pt is used as is), atomically.
  void save(const std::filesystem::path& dir_or_file) const;

  EncoderInfo info() const override;
  const StamoEncoderOptions& options() const;
  LatentState encode(const cv::Mat& rgb) const override;
  std::vector<LatentState> encode_batch(const std::vector<cv::Mat>& rgb) const override;
  /// N x d patch features (N = grid^2, row r = patch (r / grid, r % grid)).
  MatrixRowF dense_features(const cv::Mat& rgb) const override;
  std::vector<MatrixRowF> dense_features_batch(const std::vector<cv::Mat>& rgb) const override;

  /// Decodes a latent (T x D of this encoder) to an image_size RGB CV_8UC3
  /// image. Throws std::invalid_argument on a shape mismatch.
  cv::Mat decode(const LatentState& z) const;
  std::vector<cv::Mat> decode_batch(const std::vector<LatentState>& z) const;

  /// Implementation (libtorch modules); used by encoder training only.
  struct Impl;
  Impl& impl();
  const Impl& impl() const;

 private:
  std::unique_ptr<Impl> impl_;
};

/// The bundle loader's entry for kind "stamo-builtin": StamoEncoder::load.
/// To decode, dynamic_cast the result to StamoEncoder.
std::unique_ptr<Encoder> load_stamo_encoder(const std::filesystem::path& dir_or_file);

/// Writes `encoder` to `dir_or_file` (see StamoEncoder::save).
void save_stamo_encoder(const StamoEncoder& encoder, const std::filesystem::path& dir_or_file);

/// Sets libtorch's intra-op thread count for the whole process
/// (at::set_num_threads). 1 gives the lowest per-image latency beside other
/// work; training sets its own (EncoderTrainingOptions::threads).
void set_torch_threads(int threads);

/// Keeps the large, short-lived tensors of batched inference in the heap
/// instead of fresh mmap pages (glibc mallopt: mmap threshold 256 MB, no trim),
/// so that a tensor freed and reallocated op after op is not unmapped and
/// page-faulted in again each time (tests/bench/dinowm_bench measures it).
/// Process-wide; freed memory stays with the process. Call once from main();
/// idempotent.
void configure_tensor_allocator();

/// File name of the built-in encoder inside a bundle folder ("encoder.pt").
inline constexpr const char* kStamoEncoderFile = "encoder.pt";

}  // namespace stamo
