// Private to latent/: the libtorch modules of the built-in StaMo encoder.
// Include only from torch translation units (stamo_encoder.cc, encoder_training.cc).
#pragma once

#include <torch/torch.h>

#include <opencv2/core.hpp>
#include <vector>

#include "stamo/latent/stamo_encoder.h"

namespace stamo {

/// Conv backbone: image [B,3,S,S] in [0,1] -> patch features [B,F,S/8,S/8].
struct BackboneImpl : torch::nn::Module {
  explicit BackboneImpl(const StamoEncoderOptions& o);
  torch::Tensor forward(torch::Tensor x);
  torch::nn::Conv2d c1{nullptr}, c2{nullptr}, c3{nullptr}, c4{nullptr};
};
TORCH_MODULE(Backbone);

/// Compressor: patch features [B,F,G,G] -> latent [B,T,D].
struct CompressorImpl : torch::nn::Module {
  explicit CompressorImpl(const StamoEncoderOptions& o);
  torch::Tensor forward(torch::Tensor feats);
  StamoEncoderOptions opt;
  bool attention = true;
  // attention
  torch::Tensor queries, pos_basis;  // [T,F], [N,P]
  torch::nn::Linear pos_proj{nullptr}, wq{nullptr}, wk{nullptr}, wv{nullptr}, wo{nullptr};
  torch::nn::LayerNorm norm{nullptr};
  torch::nn::Linear m1{nullptr}, m2{nullptr};
  // linear
  torch::nn::Linear lin{nullptr};
  /// Standardises every latent coordinate (batch statistics in training, running
  /// statistics after): keeps the decoder from ignoring a latent whose image-
  /// dependent part starts tiny (the reconstruction plateau). Per-coordinate affine.
  torch::nn::BatchNorm1d latent_norm{nullptr};
};
TORCH_MODULE(Compressor);

/// Spatial broadcast decoder: latent [B,T,D] -> image [B,3,S,S] (Watters et al. 2019).
/// The first 3x3 conv over the tiled latent is computed exactly without tiling.
struct DecoderImpl : torch::nn::Module {
  explicit DecoderImpl(const StamoEncoderOptions& o);
  torch::Tensor forward(torch::Tensor z);
  StamoEncoderOptions opt;
  torch::Tensor w1, b1;          // [C, TD+2, 3, 3], [C]
  torch::Tensor coords, valid;   // [1,2,G,G], [9,G,G] (buffers)
  torch::nn::Conv2d c2{nullptr}, c3{nullptr}, c4{nullptr};
  torch::Tensor canvas;          // [1,3,S,S] when opt.decoder_canvas (registered last: old hashes keep)
};
TORCH_MODULE(Decoder);

/// The whole network: one module so that save/load is one archive.
struct StamoNetImpl : torch::nn::Module {
  explicit StamoNetImpl(const StamoEncoderOptions& o);
  StamoEncoderOptions opt;
  Backbone backbone{nullptr};
  Compressor compressor{nullptr};
  Decoder decoder{nullptr};
};
TORCH_MODULE(StamoNet);

struct StamoEncoder::Impl {
  StamoEncoderOptions opt;
  StamoNet net{nullptr};
};

/// Converts validated RGB images to a float tensor [B,3,S,S] in [0,1]
/// (resizing with INTER_AREA when needed). Throws std::invalid_argument.
torch::Tensor images_to_tensor(const std::vector<cv::Mat>& rgb, int size);
/// Inverse of images_to_tensor for [B,3,S,S] (clamped to [0,1]).
std::vector<cv::Mat> tensor_to_images(const torch::Tensor& x);
/// Options <-> JSON text (stored inside encoder.pt).
std::string options_to_json(const StamoEncoderOptions& o);
StamoEncoderOptions options_from_json(const std::string& text);

}  // namespace stamo
