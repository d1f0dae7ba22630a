#pragma once

#include <opencv2/core.hpp>

#include "stamo/data/dataset.h"

namespace stamo::data {

/// Layout of a contact sheet: rows are episodes, columns evenly spaced frames.
struct ContactSheetOptions {
  int episodes = 8;     ///< rows; episodes are spread evenly over the dataset
  int frames = 8;       ///< columns; frames spread evenly from the first to the last step
  int cell = 96;        ///< side of one frame after INTER_NEAREST upscaling [px]
  int separator = 2;    ///< gap between cells [px]
  bool labels = true;   ///< episode index at the left of each row, step above each column
  /// Throws std::invalid_argument naming the values: episodes, frames and cell >= 1 (cell at most
  /// 1024), separator in [0, 64].
  void validate() const;
};

/// Renders a contact sheet of `dataset` as an RGB CV_8UC3 image. Throws
/// std::invalid_argument for non-positive counts or sizes.
cv::Mat contact_sheet(const Dataset& dataset, const ContactSheetOptions& options = {});

}  // namespace stamo::data
