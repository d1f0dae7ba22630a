// libFuzzer target: a dataset file that is valid HDF5 but hostile to the reader, built from the
// input with the HDF5 C API (groups, datasets of any rank, 64-bit dimensions up to 2^62, element
// types, attributes of any type, mask lists), then opened and read with stamo::data::Dataset: the
// summary and the first episodes. What the reader must survive is the content of a well-formed
// file (fuzz_hdf5_bytes mutates the bytes, which mostly tests libhdf5 itself; docs/proof.md).
// Properties: no crash, no sanitizer report, no leak, no allocation over the fuzzer's malloc
// limit (2 GiB: the reader must check dimensions before it allocates); every refusal is a
// std::exception.
#include <fuzzer/FuzzedDataProvider.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "stamo/data/dataset.h"

namespace {

const std::string& temp_path() {
  static const std::string path = [] {
    const char* dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    return std::string(dir) + "/stamo-fuzz-hdf5-gen-" + std::to_string(getpid()) + ".hdf5";
  }();
  return path;
}

struct RemoveAtExit {
  ~RemoveAtExit() { std::remove(temp_path().c_str()); }
} remove_at_exit;

/// A dimension: mostly small, sometimes at the edges of int and beyond (64-bit).
hsize_t dim(FuzzedDataProvider& p) {
  switch (p.ConsumeIntegralInRange<int>(0, 9)) {
    case 0: return 0;
    case 1: return 3;
    case 2: return (hsize_t{1} << 31) - 1;
    case 3: return (hsize_t{1} << 31) + 3;
    case 4: return (hsize_t{1} << 32) + 2;
    case 5: return p.ConsumeIntegralInRange<hsize_t>(0, hsize_t{1} << 62);
    default: return p.ConsumeIntegralInRange<hsize_t>(1, 8);
  }
}

hid_t element_type(FuzzedDataProvider& p, hid_t& to_close) {
  to_close = -1;
  switch (p.ConsumeIntegralInRange<int>(0, 7)) {
    case 0: return H5T_NATIVE_DOUBLE;
    case 1: return H5T_NATIVE_INT32;
    case 2: return H5T_NATIVE_UINT8;
    case 3: return H5T_NATIVE_INT64;
    case 4: {
      to_close = H5Tcopy(H5T_C_S1);
      H5Tset_size(to_close, p.ConsumeIntegralInRange<size_t>(1, 16));
      return to_close;
    }
    case 5: {
      to_close = H5Tcopy(H5T_C_S1);
      H5Tset_size(to_close, H5T_VARIABLE);
      return to_close;
    }
    case 6: return H5T_NATIVE_UINT16;
    default: return H5T_NATIVE_FLOAT;
  }
}

/// Elements of a dataspace, or SIZE_MAX if the product overflows 64 bits.
uint64_t elements(const std::vector<hsize_t>& dims) {
  uint64_t n = 1;
  for (hsize_t d : dims) {
    if (d != 0 && n > UINT64_MAX / d) return UINT64_MAX;
    n *= d;
  }
  return n;
}

/// Fills a buffer for `n` elements of `type` from the input (vlen strings: pointers to strings).
void write_values(FuzzedDataProvider& p, hid_t obj, hid_t type, uint64_t n, bool attribute) {
  if (H5Tis_variable_str(type) > 0) {
    std::vector<std::string> s;
    std::vector<const char*> ptrs;
    for (uint64_t i = 0; i < n; ++i) s.push_back(p.ConsumeRandomLengthString(24));
    for (const auto& x : s) ptrs.push_back(x.c_str());
    if (attribute) H5Awrite(obj, type, ptrs.data());
    else H5Dwrite(obj, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data());
    return;
  }
  const size_t bytes = static_cast<size_t>(n) * H5Tget_size(type);
  std::vector<uint8_t> buf = p.ConsumeBytes<uint8_t>(bytes);
  buf.resize(bytes, 0);
  if (attribute) H5Awrite(obj, type, buf.data());
  else H5Dwrite(obj, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data());
}

/// An attribute `name` on `obj` of a fuzzed type and shape (scalar or 1-D).
void attribute(FuzzedDataProvider& p, hid_t obj, const char* name) {
  hid_t owned;
  const hid_t type = element_type(p, owned);
  const bool scalar = p.ConsumeBool();
  const hsize_t len = p.ConsumeIntegralInRange<hsize_t>(0, 6);
  const hid_t space = scalar ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &len, nullptr);
  const hid_t a = H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    write_values(p, a, type, scalar ? 1 : len, true);
    H5Aclose(a);
  }
  H5Sclose(space);
  if (owned >= 0) H5Tclose(owned);
}

/// A dataset `name` of fuzzed rank (`rank_hint` most of the time), dims and type. Small ones
/// are written from the input; large ones are chunked and never written (the file stays small; a
/// read fills the caller's buffer with the fill value, so a buffer sized from narrowed dimensions
/// overflows visibly).
void dataset(FuzzedDataProvider& p, hid_t group, const std::string& name, int rank_hint) {
  int rank = rank_hint;
  if (p.ConsumeIntegralInRange<int>(0, 7) == 0) rank = p.ConsumeIntegralInRange<int>(0, 5);
  std::vector<hsize_t> dims(static_cast<size_t>(rank));
  for (auto& d : dims) d = dim(p);
  hid_t owned;
  const hid_t type = element_type(p, owned);
  const uint64_t n = elements(dims);
  const hid_t space = rank == 0 ? H5Screate(H5S_SCALAR) : H5Screate_simple(rank, dims.data(), nullptr);
  const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  const bool small = n <= 4096;
  if (!small && rank > 0) {
    std::vector<hsize_t> chunk(dims.size());
    for (size_t i = 0; i < dims.size(); ++i) chunk[i] = std::max<hsize_t>(1, std::min<hsize_t>(dims[i], 4));
    H5Pset_chunk(dcpl, rank, chunk.data());  // chunks allocated on write: none. A read returns the fill value

  }
  const hid_t ds = H5Dcreate2(group, name.c_str(), type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  if (ds >= 0) {
    if (small && n > 0) write_values(p, ds, type, n, false);
    if (p.ConsumeIntegralInRange<int>(0, 3) == 0) attribute(p, ds, "units");
    H5Dclose(ds);
  }
  H5Pclose(dcpl);
  H5Sclose(space);
  if (owned >= 0) H5Tclose(owned);
}

std::string demo_name(FuzzedDataProvider& p, int i) {
  if (p.ConsumeIntegralInRange<int>(0, 9) == 0) {
    std::string s = p.ConsumeRandomLengthString(12);
    if (!s.empty() && s.find('/') == std::string::npos && s != "." && s.find('\0') == std::string::npos) return s;
  }
  return "demo_" + std::to_string(i);
}

/// Builds the whole file; false if HDF5 refused to create it.
bool build(FuzzedDataProvider& p, const std::string& path) {
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f < 0) return false;
  if (p.ConsumeIntegralInRange<int>(0, 15) != 0) {
    const hid_t data = H5Gcreate2(f, "data", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    for (const char* a : {"env", "env_args", "camera", "policy", "seed", "control_hz", "action_meaning",
                          "state_names", "action_low", "action_high"})
      if (p.ConsumeBool()) attribute(p, data, a);
    const std::string camera = p.ConsumeBool() ? "top" : p.ConsumeRandomLengthString(8);
    const int demos = p.ConsumeIntegralInRange<int>(0, 3);
    std::vector<std::string> names;
    for (int i = 0; i < demos; ++i) {
      const std::string name = demo_name(p, i);
      const hid_t g = H5Gcreate2(data, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      if (g < 0) continue;
      names.push_back(name);
      for (const char* a : {"goal", "success", "seed", "num_samples"})
        if (p.ConsumeIntegralInRange<int>(0, 2) == 0) attribute(p, g, a);
      if (p.ConsumeIntegralInRange<int>(0, 9) != 0) dataset(p, g, "actions", 2);
      if (p.ConsumeBool()) dataset(p, g, p.ConsumeBool() ? "states" : "robot_states", 2);
      if (p.ConsumeIntegralInRange<int>(0, 9) != 0) {
        const hid_t obs = H5Gcreate2(g, "obs", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        if (obs >= 0) {
          std::string key = camera + (p.ConsumeBool() ? "_image" : "_rgb");
          if (key.find('/') != std::string::npos || key.find('\0') != std::string::npos) key = "top_image";
          dataset(p, obs, key, 4);
          if (p.ConsumeIntegralInRange<int>(0, 3) == 0) dataset(p, obs, "wrist_image", 4);
          H5Gclose(obs);
        }
      }
      H5Gclose(g);
    }
    H5Gclose(data);
    if (p.ConsumeBool()) {
      const hid_t mask = H5Gcreate2(f, "mask", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      for (const char* key : {"train", "valid"}) {
        if (p.ConsumeIntegralInRange<int>(0, 5) == 0) continue;
        hid_t owned;
        const hid_t type = element_type(p, owned);
        std::vector<std::string> list;
        for (const auto& n : names)
          if (p.ConsumeBool()) list.push_back(p.ConsumeIntegralInRange<int>(0, 9) == 0 ? p.ConsumeRandomLengthString(8) : n);
        const hsize_t len = list.size();
        const hid_t space = H5Screate_simple(1, &len, nullptr);
        const hid_t ds = H5Dcreate2(mask, key, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        if (ds >= 0 && len > 0) {
          if (H5Tis_variable_str(type) > 0) {
            std::vector<const char*> ptrs;
            for (const auto& s : list) ptrs.push_back(s.c_str());
            H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data());
          } else if (H5Tget_class(type) == H5T_STRING) {
            const size_t w = H5Tget_size(type);
            std::vector<char> buf(len * w, 0);
            for (size_t i = 0; i < list.size(); ++i) list[i].copy(buf.data() + i * w, w);
            H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data());
          } else {
            write_values(p, ds, type, len, false);
          }
        }
        if (ds >= 0) H5Dclose(ds);
        H5Sclose(space);
        if (owned >= 0) H5Tclose(owned);
      }
      H5Gclose(mask);
    }
  }
  H5Fclose(f);
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // the builder's refusals are expected
  H5set_free_list_limits(-1, -1, -1, -1, -1, -1);  // see fuzz_hdf5_bytes.cc
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider p(data, size);
  if (!build(p, temp_path())) return 0;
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
    // A one-line refusal is the expected outcome for a hostile file.
  }
  return 0;
}
