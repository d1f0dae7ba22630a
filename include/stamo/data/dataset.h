#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "stamo/common/atomic_file.h"
#include "stamo/common/eigen_types.h"

namespace stamo::data {

/// Row-major float matrix (stamo::MatrixRowF): one row per time step.
using stamo::MatrixRowF;

/// One demonstration. images[t] is observed before actions.row(t) is applied
/// (robomimic convention); all three have the same length T.
struct Episode {
  MatrixRowF actions;           ///< T x A
  MatrixRowF states;            ///< T x S
  std::vector<cv::Mat> images;  ///< T images, RGB CV_8UC3, all of one size
  Eigen::VectorXf goal;         ///< the episode's goal state (size 0 = unknown)
  bool success = false;         ///< the goal was reached (stored as attribute "success")
  uint64_t seed = 0;            ///< the environment seed of the episode (attribute "seed")
  int length() const { return static_cast<int>(images.size()); }
};

/// File-level attributes (stored as HDF5 attributes on /data).
struct DatasetMeta {
  std::string env;                        ///< environment name ("" for foreign files)
  std::vector<std::string> action_meaning;
  std::vector<std::string> state_names;
  Eigen::VectorXf action_low, action_high;
  double control_hz = 0;
  std::string camera = "top";             ///< obs key is "<camera>_image"
  int width = 0, height = 0;
  std::string policy;                     ///< e.g. "expert noise=0.3"
  uint64_t seed = 0;
  /// Extra key/values (a JSON object, "" = none) stored in the env_args
  /// attribute's "env_kwargs", e.g. visual variation and episode seed rule.
  std::string extra_json;
};

/// Writes a robomimic/LIBERO-layout HDF5 file crash-safely: everything goes
/// to a unique temporary file next to `path` (AtomicFile) that finish() syncs
/// and renames onto `path`. Destroying an unfinished writer removes it.
class DatasetWriter {
 public:
  /// Throws OutputExistsError if `path` exists and !write.force (checked here,
  /// before any episode is produced, and again at the rename).
  DatasetWriter(const std::filesystem::path& path, const DatasetMeta& meta,
                const AtomicWriteOptions& write = {});
  ~DatasetWriter();
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;
  /// Appends data/demo_<n>; throws std::invalid_argument on inconsistent shapes.
  void append(const Episode& episode);
  /// Writes mask/train and mask/valid (every `valid_every`-th episode is
  /// held out), closes, and renames into place.
  void finish(int valid_every = 10);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Caps on what a dataset file may declare, each checked in 64 bits when the file
/// is opened, before anything is allocated from it (a crafted or truncated file is
/// a one-line std::runtime_error, never an allocation sized by the file).
struct DatasetLimits {
  uint64_t max_episodes = 100000;           ///< demos under data/
  uint64_t max_steps = 100000;              ///< steps T of one episode
  uint64_t max_total_steps = 100000000;     ///< steps of all episodes together
  uint64_t max_image_side = 4096;           ///< image height and width (pixels)
  uint64_t max_action_dim = 256;            ///< A
  uint64_t max_state_dim = 4096;            ///< S
  uint64_t max_episode_bytes = 1ULL << 30;  ///< one episode in memory: T x (H x W x 3 + 4 A + 4 S)
  uint64_t max_total_bytes = 1ULL << 40;    ///< all episodes in memory together
  uint64_t max_chunk_bytes = 64ULL << 20;   ///< one HDF5 storage chunk, decompressed
  uint64_t max_attribute_values = 1 << 16;  ///< entries of one attribute (bounds, names, goal)
  uint64_t max_string_bytes = 1 << 16;      ///< one fixed-length string (attributes, mask entries)
};

/// Summary statistics of a dataset, as `stamo dataset info` prints.
struct DatasetSummary {
  int episodes = 0;
  int total_steps = 0;
  int min_length = 0, max_length = 0;
  int state_dim = 0;                    ///< S (0 when the file has no states)
  int successes = -1;                   ///< episodes with success=1 (-1: not recorded)
  std::vector<std::string> obs_keys;
  Eigen::VectorXf action_mean, action_std, action_min, action_max;
  int train_episodes = 0, valid_episodes = 0;
};

/// How Dataset orients the camera images it returns.
enum class ImageFlip {
  /// Upright: LIBERO files store their images upside down (MuJoCo's OpenGL
  /// rows, bottom first), so they are flipped vertically; other files are
  /// returned as stored. A LIBERO file is one whose data/ group has the
  /// attribute macros_image_convention = "opengl" ("opencv": already upright,
  /// not flipped), or, without that attribute, LIBERO's bddl_file_name or
  /// problem_info attribute.
  kAuto,
  kNone,      ///< every image as stored
  kVertical,  ///< every image flipped vertically (top row <-> bottom row)
};

/// Reads a robomimic/LIBERO-layout HDF5 file. Also reads real LIBERO files
/// (obs keys such as "agentview_rgb"; the camera key is selectable). Opening
/// validates the whole layout: every demo's ranks, element types (numeric
/// actions/states, 8-bit integer images) and dimensions against DatasetLimits.
/// Throws std::runtime_error (one line) naming the file and the missing key,
/// wrong shape, wrong type or exceeded limit; a truncated file is refused by
/// HDF5 at open. Torch-free: the fuzzing entry point for HDF5 files (with
/// check_dataset_file).
class Dataset {
 public:
  /// `obs_key`: the image dataset under obs/ ("" = "<meta.camera>_image", or
  /// the first *_image / *_rgb key found).
  /// `flip`: image orientation (ImageFlip::kAuto turns LIBERO's upside-down
  /// images upright).
  explicit Dataset(const std::filesystem::path& path, const std::string& obs_key = "",
                   const DatasetLimits& limits = {}, ImageFlip flip = ImageFlip::kAuto);
  ~Dataset();
  Dataset(Dataset&&) noexcept;
  Dataset& operator=(Dataset&&) noexcept;

  const DatasetMeta& meta() const;
  const std::filesystem::path& path() const;
  const std::string& obs_key() const;
  /// True when episode() flips the stored images vertically (see ImageFlip).
  bool images_flipped() const;
  /// Why the images are (not) flipped, one phrase for `stamo dataset info`, e.g.
  /// "flipped vertically (LIBERO file, macros_image_convention=opengl)".
  const std::string& image_orientation() const;
  int num_episodes() const;
  /// Names of the demos in file order ("demo_0", ...).
  const std::vector<std::string>& demo_names() const;
  /// Indices of the train and held-out episodes (from mask/, or 90/10 by index).
  const std::vector<int>& train_indices() const;
  const std::vector<int>& valid_indices() const;
  int episode_length(int index) const;
  /// Loads one whole episode. Thread-safe: file access is serialised by a mutex.
  Episode episode(int index) const;
  /// Loads only the actions of one episode (T x A), without images.
  MatrixRowF episode_actions(int index) const;
  DatasetSummary summary() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Opens `path` as a Dataset (default image key) under `limits` and reads every
/// episode once, so that every byte the reader would use is checked; returns the
/// summary. Throws std::runtime_error (one line) for any problem. The HDF5 fuzz
/// target's entry point (`stamo dataset info --check FILE` does the same).
DatasetSummary check_dataset_file(const std::filesystem::path& path, const DatasetLimits& limits = {});

}  // namespace stamo::data
