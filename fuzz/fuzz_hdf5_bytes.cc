// libFuzzer target: opening a dataset file (stamo::data::Dataset) whose bytes are the input, then
// reading what a user of the dataset reads: the summary and the first episodes. Properties: no
// crash, no sanitizer report, no leak; every failure is a std::exception (one-line message).
#include <H5public.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <string>

#include "stamo/data/dataset.h"

namespace {

/// A file per process in memory-backed /dev/shm when it exists (speed), else /tmp.
const std::string& temp_path() {
  static const std::string path = [] {
    const char* dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    return std::string(dir) + "/stamo-fuzz-hdf5-" + std::to_string(getpid()) + ".hdf5";
  }();
  return path;
}

struct RemoveAtExit {
  ~RemoveAtExit() { std::remove(temp_path().c_str()); }
} remove_at_exit;

}  // namespace

// HDF5 1.10 callocs its ~1 MB metadata cache on every file open; keeping freed blocks on HDF5's
// own free lists (no size limits) makes that a reuse instead of fresh pages: several times more
// executions per second, the same parsing.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  H5set_free_list_limits(-1, -1, -1, -1, -1, -1);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  {
    std::ofstream f(temp_path(), std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    if (!f) std::abort();
  }
  try {
    stamo::data::Dataset ds(temp_path());
    const int n = ds.num_episodes();
    if (n > 0) {
      (void)ds.summary();
      for (int i = 0; i < n && i < 2; ++i) {
        const stamo::data::Episode ep = ds.episode(i);
        if (ep.length() != ds.episode_length(i)) std::abort();
      }
    }
  } catch (const std::exception&) {
    // A one-line refusal is the expected outcome for a damaged file.
  }
  return 0;
}
