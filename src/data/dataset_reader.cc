// Dataset: reads robomimic/LIBERO-layout HDF5 files, our own and foreign ones.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "h5_util.h"
#include "split.h"
#include "stamo/common/json_text.h"
#include "stamo/common/text.h"
#include "stamo/data/dataset.h"

namespace stamo::data {

namespace fs = std::filesystem;

namespace {

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
  return s.empty() ? "(none)" : s;
}

/// demo_2 < demo_10 (robomimic sorts by the integer suffix); other names after, by name.
bool natural_less(const std::string& a, const std::string& b) {
  auto num = [](const std::string& s) -> long {
    const auto pos = s.find_last_of('_');
    if (pos == std::string::npos || pos + 1 >= s.size() || s.size() - pos - 1 > 15) return -1;
    long v = 0;
    for (size_t i = pos + 1; i < s.size(); ++i) {
      if (s[i] < '0' || s[i] > '9') return -1;
      v = v * 10 + (s[i] - '0');
    }
    return v;
  };
  const long na = num(a), nb = num(b);
  if (na >= 0 && nb >= 0 && na != nb) return na < nb;
  if ((na >= 0) != (nb >= 0)) return na >= 0;
  return a < b;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

Eigen::VectorXf to_eigen(const std::vector<double>& v) {
  Eigen::VectorXf out(static_cast<Eigen::Index>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) out(static_cast<Eigen::Index>(i)) = static_cast<float>(v[i]);
  return out;
}

}  // namespace

struct Dataset::Impl {
  fs::path path;
  DatasetLimits limits;
  h5::ReadCaps caps;
  std::string obs_key;
  DatasetMeta meta;
  std::vector<std::string> demos;
  std::vector<int> lengths;
  std::vector<std::string> state_keys;  ///< per demo; "" = no states
  std::vector<int> train, valid;
  int action_dim = 0;
  int state_dim = 0;
  bool flip = false;        ///< episode() flips images vertically
  std::string orientation;  ///< why (Dataset::image_orientation())
  H5::H5File file;
  mutable std::mutex mutex;

  std::string where() const { return "dataset '" + path.string() + "'"; }
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(where() + ": " + what);
  }

  void open(const std::string& requested_key);
  void resolve_flip(const H5::Group& data, ImageFlip requested);
  void read_meta(const H5::Group& data);
  void read_split();
  void check_index(int index) const {
    if (index < 0 || index >= static_cast<int>(demos.size()))
      throw std::out_of_range(where() + ": episode index " + std::to_string(index) +
                              " out of range [0, " + std::to_string(demos.size()) + ")");
  }
  MatrixRowF read_matrix(const H5::Group& demo, const std::string& key, int rows) const;
  /// Throws unless `value` (what `what` declares) is <= `cap` (`cap_name` in DatasetLimits).
  void check_cap(const std::string& what, uint64_t value, uint64_t cap, const char* cap_name) const {
    if (value > cap)
      fail(what + " is " + std::to_string(value) + ", more than the limit " + std::to_string(cap) + " (" +
           cap_name + ")");
  }
  /// Element type and storage chunk of a dataset the reader loads.
  void check_storage(const H5::DataSet& ds, const std::string& at, bool image) const;
};

void Dataset::Impl::check_storage(const H5::DataSet& ds, const std::string& at, bool image) const {
  const H5T_class_t c = ds.getTypeClass();
  const size_t size = ds.getDataType().getSize();
  if (image) {
    if (c != H5T_INTEGER || size != 1)
      fail(at + " is not an 8-bit integer (uint8) image array");
  } else if ((c != H5T_INTEGER && c != H5T_FLOAT) || size > 8) {
    fail(at + " is not a numeric (float or integer) array");
  }
  check_cap(at + ": one storage chunk", h5::chunk_bytes(ds), limits.max_chunk_bytes, "max_chunk_bytes");
}

void Dataset::Impl::read_meta(const H5::Group& data) {
  nlohmann::json env_args;
  if (auto s = h5::read_string_attr(data, "env_args", caps)) {
    try {
      check_json_text(*s, {limits.max_string_bytes, 32}, where(), "attribute data/env_args");
      env_args = nlohmann::json::parse(*s);
    } catch (const nlohmann::json::exception&) {
      spdlog::warn("{}: attribute data/env_args is not JSON; ignored", where());
    } catch (const std::runtime_error& e) {
      spdlog::warn("{}; ignored", e.what());
    }
  }
  const nlohmann::json kw = env_args.is_object() && env_args.contains("env_kwargs") &&
                                    env_args["env_kwargs"].is_object()
                                ? env_args["env_kwargs"]
                                : nlohmann::json::object();
  auto kw_number = [&](std::initializer_list<const char*> keys) -> std::optional<double> {
    for (const char* k : keys)
      if (kw.contains(k) && kw[k].is_number()) return kw[k].get<double>();
    return std::nullopt;
  };
  auto kw_strings = [&](const char* key) -> std::vector<std::string> {
    std::vector<std::string> out;
    if (kw.contains(key) && kw[key].is_array())
      for (const auto& e : kw[key])
        if (e.is_string()) out.push_back(e.get<std::string>());
    return out;
  };
  auto kw_floats = [&](const char* key) -> std::vector<double> {
    std::vector<double> out;
    if (kw.contains(key) && kw[key].is_array())
      for (const auto& e : kw[key])
        if (e.is_number()) out.push_back(e.get<double>());
    return out;
  };

  if (auto v = h5::read_string_attr(data, "env", caps))
    meta.env = *v;
  else if (env_args.is_object() && env_args.contains("env_name") && env_args["env_name"].is_string())
    meta.env = env_args["env_name"].get<std::string>();
  meta.action_meaning =
      h5::read_string_list_attr(data, "action_meaning", caps).value_or(kw_strings("action_meaning"));
  meta.state_names =
      h5::read_string_list_attr(data, "state_names", caps).value_or(kw_strings("state_names"));
  meta.action_low = to_eigen(h5::read_number_array_attr(data, "action_low", caps).value_or(kw_floats("action_low")));
  meta.action_high =
      to_eigen(h5::read_number_array_attr(data, "action_high", caps).value_or(kw_floats("action_high")));
  if (auto v = h5::read_number_attr(data, "control_hz", caps))
    meta.control_hz = *v;
  else if (auto k = kw_number({"control_hz", "control_freq"}))
    meta.control_hz = *k;
  if (auto v = h5::read_string_attr(data, "policy", caps)) meta.policy = *v;
  if (auto v = h5::read_uint_attr(data, "seed")) meta.seed = *v;
  if (auto v = h5::read_string_attr(data, "camera", caps)) meta.camera = *v;
  else meta.camera.clear();
  // Extra keys of our own env_args (everything not already a field).
  nlohmann::json extra = nlohmann::json::object();
  for (auto it = kw.begin(); it != kw.end(); ++it) {
    static const char* known[] = {"camera",      "image_width", "image_height", "control_hz",
                                  "action_meaning", "action_low", "action_high", "state_names",
                                  "policy",      "seed"};
    if (std::find_if(std::begin(known), std::end(known),
                     [&](const char* k) { return it.key() == k; }) == std::end(known))
      extra[it.key()] = it.value();
  }
  if (!extra.empty()) meta.extra_json = extra.dump();
}

void Dataset::Impl::open(const std::string& requested_key) {
  std::error_code ec;
  if (!fs::exists(path, ec)) fail("file does not exist");
  if (fs::is_directory(path, ec)) fail("is a directory, not an HDF5 file");
  bool is_h5 = false;
  try {
    is_h5 = H5::H5File::isHdf5(path.string());
  } catch (const H5::Exception& e) {
    fail("cannot open: " + h5::describe(e));
  }
  if (!is_h5) fail("not an HDF5 file");
  file = H5::H5File(path.string(), H5F_ACC_RDONLY);
  if (!h5::has_group(file, "data"))
    fail("no 'data' group (top-level keys: " + join(h5::member_names(file)) + ")");
  const H5::Group data = file.openGroup("data");
  check_cap("the number of links under data/", data.getNumObjs(), limits.max_episodes + 16, "max_episodes");
  for (const auto& name : h5::member_names(data))
    if (h5::has_group(data, name)) demos.push_back(name);
  std::sort(demos.begin(), demos.end(), natural_less);
  if (demos.empty()) fail("no demos under data/");
  check_cap("the number of demos", demos.size(), limits.max_episodes, "max_episodes");
  read_meta(data);

  // Resolve the image key on the first demo.
  const H5::Group demo0 = data.openGroup(demos[0]);
  if (!h5::has_group(demo0, "obs"))
    fail("data/" + demos[0] + " has no 'obs' group (keys: " + join(h5::member_names(demo0)) + ")");
  const std::vector<std::string> keys0 = h5::member_names(demo0.openGroup("obs"));
  auto has_key = [&](const std::string& k) {
    return std::find(keys0.begin(), keys0.end(), k) != keys0.end();
  };
  if (!requested_key.empty()) {
    if (has_key(requested_key))
      obs_key = requested_key;
    else if (has_key(requested_key + "_image"))
      obs_key = requested_key + "_image";
    else if (has_key(requested_key + "_rgb"))
      obs_key = requested_key + "_rgb";
    else
      fail("no obs key '" + requested_key + "' in data/" + demos[0] + "/obs (available: " +
           join(keys0) + ")");
  } else if (!meta.camera.empty() && has_key(meta.camera + "_image")) {
    obs_key = meta.camera + "_image";
  } else {
    for (const auto& k : keys0)
      if (ends_with(k, "_image") || ends_with(k, "_rgb")) {
        obs_key = k;
        break;
      }
    if (obs_key.empty())
      fail("no image key (*_image or *_rgb) in data/" + demos[0] + "/obs (available: " +
           join(keys0) + ")");
  }
  if (meta.camera.empty() || obs_key != meta.camera + "_image") {
    for (const char* suffix : {"_image", "_rgb"})
      if (ends_with(obs_key, suffix)) {
        meta.camera = obs_key.substr(0, obs_key.size() - std::string(suffix).size());
        break;
      }
    if (!ends_with(obs_key, "_image") && !ends_with(obs_key, "_rgb")) meta.camera = obs_key;
  }

  // Check every demo: actions [T,A], obs/<key> [T,H,W,3], states [T,S] (optional), every
  // dimension in 64 bits against the limits before anything is sized from it.
  uint64_t H = 0, W = 0, A = 0, S = 0, total_steps = 0, total_bytes = 0;
  for (const auto& name : demos) {
    const std::string at = "data/" + name;
    const H5::Group demo = data.openGroup(name);
    if (!h5::has_dataset(demo, "actions"))
      fail(at + " has no 'actions' (keys: " + join(h5::member_names(demo)) + ")");
    const H5::DataSet act = demo.openDataSet("actions");
    const auto adims = h5::dims_of(act);
    if (adims.size() != 2) fail(at + "/actions has shape " + h5::dims_str(adims) + ", expected [T,A]");
    check_storage(act, at + "/actions", false);
    const uint64_t T = adims[0];
    check_cap(at + ": the episode length T", T, limits.max_steps, "max_steps");
    check_cap(at + "/actions: the action dimension", adims[1], limits.max_action_dim, "max_action_dim");
    if (adims[1] == 0) fail(at + "/actions has shape " + h5::dims_str(adims) + ": no action dimensions");
    if (!h5::has_group(demo, "obs"))
      fail(at + " has no 'obs' group (keys: " + join(h5::member_names(demo)) + ")");
    const H5::Group obs = demo.openGroup("obs");
    if (!h5::has_dataset(obs, obs_key))
      fail(at + "/obs has no '" + obs_key + "' (available: " + join(h5::member_names(obs)) + ")");
    const H5::DataSet img = obs.openDataSet(obs_key);
    const auto idims = h5::dims_of(img);
    if (idims.size() != 4 || idims[3] != 3)
      fail(at + "/obs/" + obs_key + " has shape " + h5::dims_str(idims) + ", expected [T,H,W,3]");
    check_storage(img, at + "/obs/" + obs_key, true);
    check_cap(at + "/obs/" + obs_key + ": the image height", idims[1], limits.max_image_side, "max_image_side");
    check_cap(at + "/obs/" + obs_key + ": the image width", idims[2], limits.max_image_side, "max_image_side");
    if (idims[1] == 0 || idims[2] == 0)
      fail(at + "/obs/" + obs_key + " has shape " + h5::dims_str(idims) + ": empty images");
    if (H == 0) {
      H = idims[1];
      W = idims[2];
    } else if (idims[1] != H || idims[2] != W) {
      fail(at + "/obs/" + obs_key + " has shape " + h5::dims_str(idims) + ", other demos have " +
           std::to_string(H) + "x" + std::to_string(W) + " images");
    }
    if (idims[0] != T)
      fail(at + ": length mismatch, actions " + h5::dims_str(adims) + " vs obs/" + obs_key + " " +
           h5::dims_str(idims));
    if (A == 0) A = adims[1];
    if (adims[1] != A)
      fail(at + "/actions has shape " + h5::dims_str(adims) + ", other demos have " + std::to_string(A) +
           "-D actions");
    std::string skey;
    for (const char* k : {"states", "robot_states"})
      if (h5::has_dataset(demo, k)) {
        skey = k;
        break;
      }
    uint64_t s_here = 0;
    if (!skey.empty()) {
      const H5::DataSet st = demo.openDataSet(skey);
      const auto sdims = h5::dims_of(st);
      if (sdims.size() != 2 || sdims[0] != T)
        fail(at + "/" + skey + " has shape " + h5::dims_str(sdims) + ", expected [" + std::to_string(T) + ",S]");
      check_storage(st, at + "/" + skey, false);
      check_cap(at + "/" + skey + ": the state dimension", sdims[1], limits.max_state_dim, "max_state_dim");
      if (name == demos.front()) S = sdims[1];
      if (sdims[1] != S)
        fail(at + "/" + skey + " has shape " + h5::dims_str(sdims) + ", other demos have " + std::to_string(S) +
             "-D states");
      s_here = sdims[1];
    } else if (name != demos.front() && S != 0) {
      fail(at + " has no 'states', other demos have them");
    }
    // Bytes one episode takes in memory: images (uint8) + actions and states (float).
    const uint64_t step_bytes = h5::mul_sat(h5::mul_sat(H, W), 3) + 4 * A + 4 * s_here;
    const uint64_t episode_bytes = h5::mul_sat(T, step_bytes);
    check_cap(at + ": the episode's size in memory (bytes)", episode_bytes, limits.max_episode_bytes,
              "max_episode_bytes");
    total_steps += T;
    total_bytes += episode_bytes;  // each term <= max_episode_bytes, at most max_episodes terms: no overflow
    check_cap("the number of steps of all episodes", total_steps, limits.max_total_steps, "max_total_steps");
    check_cap("the size of all episodes in memory (bytes)", total_bytes, limits.max_total_bytes, "max_total_bytes");
    state_keys.push_back(skey);
    lengths.push_back(static_cast<int>(T));
  }
  action_dim = static_cast<int>(A);
  state_dim = static_cast<int>(S);
  // The caps above keep every narrowing below exact.
  static_assert(sizeof(int) >= 4);
  meta.width = static_cast<int>(W);
  meta.height = static_cast<int>(H);
  read_split();
}

void Dataset::Impl::resolve_flip(const H5::Group& data, ImageFlip requested) {
  if (requested == ImageFlip::kNone) {
    flip = false;
    orientation = "as stored (flip none requested)";
    return;
  }
  if (requested == ImageFlip::kVertical) {
    flip = true;
    orientation = "flipped vertically (requested)";
    return;
  }
  if (auto conv = h5::read_string_attr(data, "macros_image_convention", caps)) {
    if (*conv == "opengl") {
      flip = true;
      orientation = "flipped vertically (LIBERO file, macros_image_convention=opengl)";
    } else if (*conv == "opencv") {
      orientation = "as stored (macros_image_convention=opencv)";
    } else {
      fail("data attribute macros_image_convention is '" + escape_for_message(*conv, 32) +
           "', neither 'opengl' nor 'opencv': choose the image orientation (flip none or vertical)");
    }
    return;
  }
  if (data.attrExists("bddl_file_name") || data.attrExists("problem_info")) {
    flip = true;
    orientation = "flipped vertically (LIBERO file: bddl_file_name/problem_info, no macros_image_convention)";
    return;
  }
  orientation = "as stored";
}

void Dataset::Impl::read_split() {
  const int n = static_cast<int>(demos.size());
  if (h5::has_group(file, "mask")) {
    const H5::Group mask = file.openGroup("mask");
    if (h5::has_dataset(mask, "train") && h5::has_dataset(mask, "valid")) {
      std::map<std::string, int> index;
      for (int i = 0; i < n; ++i) index[demos[static_cast<size_t>(i)]] = i;
      auto load = [&](const char* key, std::vector<int>& out) {
        h5::ReadCaps mask_caps = caps;
        mask_caps.max_values = limits.max_episodes;
        for (const auto& name : h5::read_string_dataset(mask.openDataSet(key), mask_caps)) {
          auto it = index.find(name);
          if (it == index.end())
            fail("mask/" + std::string(key) + " names '" + name + "', which is not under data/");
          out.push_back(it->second);
        }
        std::sort(out.begin(), out.end());
      };
      load("train", train);
      load("valid", valid);
      return;
    }
  }
  for (int i = 0; i < n; ++i) (is_valid_index(i, n, 10) ? valid : train).push_back(i);
}

MatrixRowF Dataset::Impl::read_matrix(const H5::Group& demo, const std::string& key,
                                      int rows) const {
  const H5::DataSet ds = demo.openDataSet(key);
  const auto dims = h5::dims_of(ds);
  MatrixRowF m(rows, static_cast<Eigen::Index>(dims.at(1)));
  if (m.size() > 0) ds.read(m.data(), H5::PredType::NATIVE_FLOAT);
  return m;
}

Dataset::Dataset(const fs::path& path, const std::string& obs_key, const DatasetLimits& limits, ImageFlip flip)
    : impl_(std::make_unique<Impl>()) {
  h5::silence_errors();
  impl_->path = path;
  impl_->limits = limits;
  impl_->caps.max_values = limits.max_attribute_values;
  impl_->caps.max_string_bytes = limits.max_string_bytes;
  try {
    impl_->open(obs_key);
    impl_->resolve_flip(impl_->file.openGroup("data"), flip);
  } catch (const H5::Exception& e) {
    impl_->fail("HDF5 error: " + h5::describe(e));
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    if (what.rfind(impl_->where(), 0) == 0) throw;
    impl_->fail(what);  // a cap of h5_util's readers: name the file
  }
}

DatasetSummary check_dataset_file(const fs::path& path, const DatasetLimits& limits) {
  const Dataset ds(path, "", limits);
  for (int i = 0; i < ds.num_episodes(); ++i) (void)ds.episode(i);
  return ds.summary();
}

Dataset::~Dataset() = default;
Dataset::Dataset(Dataset&&) noexcept = default;
Dataset& Dataset::operator=(Dataset&&) noexcept = default;

const DatasetMeta& Dataset::meta() const { return impl_->meta; }
const fs::path& Dataset::path() const { return impl_->path; }
const std::string& Dataset::obs_key() const { return impl_->obs_key; }
bool Dataset::images_flipped() const { return impl_->flip; }
const std::string& Dataset::image_orientation() const { return impl_->orientation; }
int Dataset::num_episodes() const { return static_cast<int>(impl_->demos.size()); }
const std::vector<std::string>& Dataset::demo_names() const { return impl_->demos; }
const std::vector<int>& Dataset::train_indices() const { return impl_->train; }
const std::vector<int>& Dataset::valid_indices() const { return impl_->valid; }

int Dataset::episode_length(int index) const {
  impl_->check_index(index);
  return impl_->lengths[static_cast<size_t>(index)];
}

MatrixRowF Dataset::episode_actions(int index) const {
  const Impl& d = *impl_;
  d.check_index(index);
  std::lock_guard lock(d.mutex);
  try {
    const H5::Group demo = d.file.openGroup("data/" + d.demos[static_cast<size_t>(index)]);
    return d.read_matrix(demo, "actions", d.lengths[static_cast<size_t>(index)]);
  } catch (const H5::Exception& e) {
    d.fail("reading actions of " + d.demos[static_cast<size_t>(index)] + ": " + h5::describe(e));
  }
}

Episode Dataset::episode(int index) const {
  const Impl& d = *impl_;
  d.check_index(index);
  const auto i = static_cast<size_t>(index);
  const int T = d.lengths[i];
  const int H = d.meta.height, W = d.meta.width;
  Episode ep;
  std::lock_guard lock(d.mutex);
  try {
    const H5::Group demo = d.file.openGroup("data/" + d.demos[i]);
    ep.actions = d.read_matrix(demo, "actions", T);
    if (!d.state_keys[i].empty())
      ep.states = d.read_matrix(demo, d.state_keys[i], T);
    else
      ep.states = MatrixRowF(T, 0);
    cv::Mat all(T * H, W, CV_8UC3);
    demo.openGroup("obs").openDataSet(d.obs_key).read(all.data, H5::PredType::NATIVE_UINT8);
    if (auto g = h5::read_number_array_attr(demo, "goal", d.caps)) ep.goal = to_eigen(*g);
    if (auto v = h5::read_number_attr(demo, "success", d.caps)) ep.success = *v != 0;
    if (auto v = h5::read_uint_attr(demo, "seed")) ep.seed = *v;
    ep.images.reserve(static_cast<size_t>(T));
    for (int t = 0; t < T; ++t) {
      cv::Mat img = all.rowRange(t * H, (t + 1) * H);
      if (d.flip) {
        cv::Mat up;
        cv::flip(img, up, 0);  // LIBERO: bottom row first -> upright
        img = up;
      }
      ep.images.push_back(img);
    }
  } catch (const H5::Exception& e) {
    d.fail("reading " + d.demos[i] + ": " + h5::describe(e));
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    if (what.rfind(d.where(), 0) == 0) throw;
    d.fail("reading " + d.demos[i] + ": " + what);
  }
  return ep;
}

DatasetSummary Dataset::summary() const {
  const Impl& d = *impl_;
  DatasetSummary s;
  s.episodes = num_episodes();
  s.min_length = *std::min_element(d.lengths.begin(), d.lengths.end());
  s.max_length = *std::max_element(d.lengths.begin(), d.lengths.end());
  for (int len : d.lengths) s.total_steps += len;
  {
    std::lock_guard lock(d.mutex);
    try {
      s.obs_keys = h5::member_names(d.file.openGroup("data/" + d.demos[0] + "/obs"));
    } catch (const H5::Exception& e) {
      d.fail("reading obs keys: " + h5::describe(e));
    }
  }
  const int A = d.action_dim;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(A), sum2 = Eigen::VectorXd::Zero(A);
  s.action_min = Eigen::VectorXf::Constant(A, std::numeric_limits<float>::infinity());
  s.action_max = Eigen::VectorXf::Constant(A, -std::numeric_limits<float>::infinity());
  for (int e = 0; e < s.episodes; ++e) {
    const MatrixRowF a = episode_actions(e);
    for (Eigen::Index r = 0; r < a.rows(); ++r) {
      const Eigen::VectorXd row = a.row(r).transpose().cast<double>();
      sum += row;
      sum2 += row.cwiseProduct(row);
      s.action_min = s.action_min.cwiseMin(a.row(r).transpose());
      s.action_max = s.action_max.cwiseMax(a.row(r).transpose());
    }
  }
  const double n = std::max(1, s.total_steps);
  const Eigen::VectorXd mean = sum / n;
  s.action_mean = mean.cast<float>();
  s.action_std = (sum2 / n - mean.cwiseProduct(mean)).cwiseMax(0.0).cwiseSqrt().cast<float>();
  s.state_dim = d.state_dim;
  {
    std::lock_guard lock(d.mutex);
    try {
      for (const auto& name : d.demos) {
        const auto v = h5::read_number_attr(d.file.openGroup("data/" + name), "success", d.caps);
        if (!v) {
          s.successes = -1;
          break;
        }
        s.successes = std::max(s.successes, 0) + (*v != 0 ? 1 : 0);
      }
    } catch (const H5::Exception& e) {
      d.fail("reading success attributes: " + h5::describe(e));
    }
  }
  s.train_episodes = static_cast<int>(d.train.size());
  s.valid_episodes = static_cast<int>(d.valid.size());
  return s;
}

}  // namespace stamo::data
