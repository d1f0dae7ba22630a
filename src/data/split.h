// Internal: the default train/valid split shared by the writer and the reader.
#pragma once

namespace stamo::data {

/// Whether episode `i` of `n` is held out: the last of every block of `every`
/// episodes; with fewer than `every` (but at least 2) episodes, the last one.
inline bool is_valid_index(int i, int n, int every) {
  if (n < 2) return false;
  if (n < every) return i == n - 1;
  return i % every == every - 1;
}

}  // namespace stamo::data
