#pragma once

#include <Eigen/Core>

namespace stamo {

/// Row-major float matrix: latents and feature maps (a row per token), dataset actions and
/// states (a row per time step).
using MatrixRowF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

}  // namespace stamo
