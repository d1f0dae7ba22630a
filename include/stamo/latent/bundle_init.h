#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/encoder.h"

namespace stamo {

/// What init_bundle writes into a new manifest besides the encoder: the environment, the
/// camera and the action space the bundle is for.
struct BundleTarget {
  std::string env;     ///< environment name ("" for a dataset without one)
  std::string camera;  ///< camera the images come from
  ActionSpec action;   ///< dimension, bounds, meaning
};

/// Which encoder init_bundle loads from the folder. Its name is the spelling of
/// `stamo init-bundle --kind` (and, but for "auto", of the manifest's encoder kind).
enum class BundleEncoderKind {
  kAuto,          ///< "auto": torchscript when the sidecar exists, else stamo-builtin
  kTorchScript,   ///< "torchscript": a TorchScript export with its JSON sidecar
  kStamoBuiltin,  ///< "stamo-builtin": the built-in encoder
};
/// "auto", "torchscript", "stamo-builtin".
std::string_view to_string(BundleEncoderKind kind);
/// Inverse of to_string; throws std::invalid_argument "unknown encoder kind 'x' (auto, torchscript,
/// stamo-builtin)" (x escaped, cut).
BundleEncoderKind parse_bundle_encoder_kind(std::string_view name);

/// How init_bundle finds the encoder in the bundle folder.
struct BundleInitOptions {
  std::string encoder = "encoder.pt";  ///< encoder file name inside the folder
  std::string sidecar;                 ///< TorchScript sidecar file name ("": <encoder>.json)
  BundleEncoderKind kind = BundleEncoderKind::kAuto;  ///< which encoder to load
  int chunk = 4;                       ///< k: actions per latent motion, 1..64
  bool force = false;                  ///< replace an existing manifest (its parts are dropped)

  /// Throws std::invalid_argument naming the first bad field and its value.
  void validate() const;
};

/// What init_bundle did.
struct BundleInitResult {
  Manifest manifest;                 ///< the manifest written
  std::vector<std::string> removed;  ///< files the replaced manifest listed (deleted)
};

/// The action space and camera of an HDF5 dataset (a LIBERO file, say): dimension from its
/// actions, bounds from its metadata when complete (else the actions' range), names from its
/// action_meaning (else a0, a1, ...). Throws std::invalid_argument for an unreadable dataset.
BundleTarget bundle_target_of_dataset(const std::filesystem::path& data);

/// Writes the manifest of the bundle folder `dir` holding an encoder (the built-in one, or a
/// TorchScript export with its JSON sidecar): the encoder's kind, shape and hashes, `target`,
/// and options.chunk. A folder with a manifest is refused unless options.force; with it, the
/// old manifest is replaced in one BundleUpdate and the files of its parts are deleted.
/// Throws std::invalid_argument for bad options, a missing or unloadable encoder, or an
/// existing manifest without force; std::runtime_error on I/O.
BundleInitResult init_bundle(const std::filesystem::path& dir, const BundleTarget& target,
                             const BundleInitOptions& options);

/// What a tool that trains a part of a bundle reads: the manifest, its encoder, the dataset.
struct TrainingInputs {
  Manifest manifest;
  std::unique_ptr<Encoder> encoder;
  std::unique_ptr<data::Dataset> dataset;
};

/// Opens the bundle in `bundle` (manifest and encoder, hashes checked) and the dataset `data`
/// (images under obs/`obs_key`, "": the camera's). Throws std::invalid_argument, with the reader's
/// message, for an unreadable bundle or dataset, or a dataset of another environment than the
/// bundle's (naming both).
TrainingInputs open_training_inputs(const std::filesystem::path& bundle, const std::filesystem::path& data,
                                    const std::string& obs_key = "");

}  // namespace stamo
