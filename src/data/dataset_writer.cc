// DatasetWriter: robomimic/LIBERO-layout HDF5, written under a unique temporary name (AtomicFile) and
// renamed onto its path by finish().
#include <spdlog/spdlog.h>

#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <system_error>

#include "h5_util.h"
#include "split.h"
#include "stamo/data/dataset.h"

namespace stamo::data {

namespace fs = std::filesystem;

struct DatasetWriter::Impl {
  fs::path path;
  fs::path partial;  ///< the AtomicFile's temporary path
  std::optional<AtomicFile> out;
  DatasetMeta meta;
  H5::H5File file;
  H5::Group data;
  int count = 0;
  int64_t total = 0;
  long state_dim = -1;
  long action_dim = -1;
  bool open = false;
  bool finished = false;

  [[noreturn]] void fail(const H5::Exception& e) const {
    throw std::runtime_error("cannot write dataset '" + partial.string() + "': " + h5::describe(e));
  }

  void close_and_remove() noexcept {
    try {
      if (open) {
        data.close();
        file.close();
        open = false;
      }
    } catch (...) {
    }
    out.reset();  // removes the temporary file
  }
};

namespace {

std::vector<float> to_vector(const Eigen::VectorXf& v) { return {v.data(), v.data() + v.size()}; }

std::string env_args_json(const DatasetMeta& m) {
  nlohmann::json kw = {
      {"camera", m.camera},
      {"image_width", m.width},
      {"image_height", m.height},
      {"control_hz", m.control_hz},
      {"action_meaning", m.action_meaning},
      {"action_low", to_vector(m.action_low)},
      {"action_high", to_vector(m.action_high)},
      {"state_names", m.state_names},
      {"policy", m.policy},
      {"seed", m.seed},
  };
  if (!m.extra_json.empty()) {
    nlohmann::json extra;
    try {
      extra = nlohmann::json::parse(m.extra_json);
    } catch (const nlohmann::json::exception& e) {
      throw std::invalid_argument("DatasetMeta::extra_json is not JSON: " + std::string(e.what()));
    }
    if (!extra.is_object())
      throw std::invalid_argument("DatasetMeta::extra_json must be a JSON object, got '" +
                                  m.extra_json + "'");
    kw.update(extra);
  }
  return nlohmann::json{{"env_name", m.env}, {"type", "stamo_mujoco"}, {"env_kwargs", kw}}.dump();
}

}  // namespace

DatasetWriter::DatasetWriter(const fs::path& path, const DatasetMeta& meta, const AtomicWriteOptions& write)
    : impl_(std::make_unique<Impl>()) {
  h5::silence_errors();
  Impl& d = *impl_;
  d.path = path;
  d.meta = meta;
  if (meta.width <= 0 || meta.height <= 0)
    throw std::invalid_argument("DatasetWriter: image size " + std::to_string(meta.width) + "x" +
                                std::to_string(meta.height) + " must be positive");
  if (meta.camera.empty()) throw std::invalid_argument("DatasetWriter: camera name is empty");
  if (meta.action_low.size() != meta.action_high.size())
    throw std::invalid_argument("DatasetWriter: action_low has " +
                                std::to_string(meta.action_low.size()) + " entries, action_high " +
                                std::to_string(meta.action_high.size()));
  if (meta.action_low.size() > 0) d.action_dim = meta.action_low.size();
  const std::string env_args = env_args_json(meta);
  d.out.emplace(path, write);  // refuses an existing file unless write.force
  d.partial = d.out->temp_path();
  try {
    d.file = H5::H5File(d.partial.string(), H5F_ACC_TRUNC);
    d.open = true;
    d.data = h5::create_group(d.file, "data");
    h5::write_string_attr(d.data, "env", meta.env);
    h5::write_string_attr(d.data, "env_args", env_args);
    h5::write_string_list_attr(d.data, "action_meaning", meta.action_meaning);
    h5::write_float_array_attr(d.data, "action_low", to_vector(meta.action_low));
    h5::write_float_array_attr(d.data, "action_high", to_vector(meta.action_high));
    h5::write_double_attr(d.data, "control_hz", meta.control_hz);
    h5::write_string_attr(d.data, "camera", meta.camera);
    h5::write_int_attr(d.data, "image_width", meta.width);
    h5::write_int_attr(d.data, "image_height", meta.height);
    h5::write_string_attr(d.data, "policy", meta.policy);
    h5::write_uint_attr(d.data, "seed", meta.seed);
    h5::write_string_list_attr(d.data, "state_names", meta.state_names);
  } catch (const H5::Exception& e) {
    d.close_and_remove();
    d.fail(e);
  }
}

DatasetWriter::~DatasetWriter() {
  if (impl_ && !impl_->finished) {
    if (impl_->open) spdlog::debug("dataset writer: removing unfinished '{}'", impl_->partial.string());
    impl_->close_and_remove();
  }
}

void DatasetWriter::append(const Episode& ep) {
  Impl& d = *impl_;
  if (!d.open) throw std::logic_error("DatasetWriter::append after finish");
  const std::string who = "episode " + std::to_string(d.count) + " for '" + d.path.string() + "'";
  const long T = ep.length();
  if (T <= 0) throw std::invalid_argument(who + " has no frames");
  if (ep.actions.rows() != T)
    throw std::invalid_argument(who + ": " + std::to_string(ep.actions.rows()) + " actions but " +
                                std::to_string(T) + " images");
  if (ep.states.rows() != T)
    throw std::invalid_argument(who + ": " + std::to_string(ep.states.rows()) + " states but " +
                                std::to_string(T) + " images");
  if (d.action_dim >= 0 && ep.actions.cols() != d.action_dim)
    throw std::invalid_argument(who + ": action dimension " + std::to_string(ep.actions.cols()) +
                                ", expected " + std::to_string(d.action_dim));
  const long S = ep.states.cols();
  if (d.state_dim >= 0 && S != d.state_dim)
    throw std::invalid_argument(who + ": state dimension " + std::to_string(S) + ", expected " +
                                std::to_string(d.state_dim));
  if (!d.meta.state_names.empty() && static_cast<size_t>(S) != d.meta.state_names.size())
    throw std::invalid_argument(who + ": state dimension " + std::to_string(S) + " but " +
                                std::to_string(d.meta.state_names.size()) + " state names");
  const int H = d.meta.height, W = d.meta.width;
  for (long t = 0; t < T; ++t) {
    const cv::Mat& im = ep.images[static_cast<size_t>(t)];
    if (im.type() != CV_8UC3 || im.rows != H || im.cols != W)
      throw std::invalid_argument(who + ": image " + std::to_string(t) + " is " +
                                  std::to_string(im.cols) + "x" + std::to_string(im.rows) +
                                  " type " + std::to_string(im.type()) + ", expected " +
                                  std::to_string(W) + "x" + std::to_string(H) + " CV_8UC3 (RGB)");
  }
  const size_t frame_bytes = static_cast<size_t>(H) * W * 3;
  std::vector<uint8_t> pixels(frame_bytes * static_cast<size_t>(T));
  for (long t = 0; t < T; ++t) {
    const cv::Mat& im = ep.images[static_cast<size_t>(t)];
    uint8_t* dst = pixels.data() + frame_bytes * static_cast<size_t>(t);
    for (int r = 0; r < H; ++r) std::memcpy(dst + static_cast<size_t>(r) * W * 3, im.ptr(r), W * 3);
  }
  try {
    const std::string name = "demo_" + std::to_string(d.count);
    H5::Group demo = h5::create_group(d.data, name);
    h5::write_int_attr(demo, "num_samples", T);
    h5::write_int_attr(demo, "success", ep.success ? 1 : 0);
    h5::write_uint_attr(demo, "seed", ep.seed);
    if (ep.goal.size() > 0) h5::write_float_array_attr(demo, "goal", to_vector(ep.goal));
    {
      const hsize_t dims[2] = {static_cast<hsize_t>(T), static_cast<hsize_t>(ep.actions.cols())};
      H5::DataSet ds = demo.createDataSet("actions", H5::PredType::IEEE_F32LE, H5::DataSpace(2, dims),
                                         h5::untimed_dataset_props());
      if (ep.actions.size() > 0) ds.write(ep.actions.data(), H5::PredType::NATIVE_FLOAT);
    }
    {
      const hsize_t dims[2] = {static_cast<hsize_t>(T), static_cast<hsize_t>(S)};
      H5::DataSet ds = demo.createDataSet("states", H5::PredType::IEEE_F32LE, H5::DataSpace(2, dims),
                                         h5::untimed_dataset_props());
      if (ep.states.size() > 0) ds.write(ep.states.data(), H5::PredType::NATIVE_FLOAT);
    }
    {
      H5::Group obs = h5::create_group(demo, "obs");
      const hsize_t dims[4] = {static_cast<hsize_t>(T), static_cast<hsize_t>(H),
                               static_cast<hsize_t>(W), 3};
      const hsize_t chunk[4] = {1, static_cast<hsize_t>(H), static_cast<hsize_t>(W), 3};
      H5::DSetCreatPropList plist = h5::untimed_dataset_props();
      plist.setChunk(4, chunk);
      plist.setDeflate(4);
      H5::DataSet ds = obs.createDataSet(d.meta.camera + "_image", H5::PredType::STD_U8LE,
                                         H5::DataSpace(4, dims), plist);
      ds.write(pixels.data(), H5::PredType::NATIVE_UINT8);
    }
  } catch (const H5::Exception& e) {
    d.fail(e);
  }
  d.state_dim = S;
  d.action_dim = ep.actions.cols();
  d.total += T;
  ++d.count;
}

void DatasetWriter::finish(int valid_every) {
  Impl& d = *impl_;
  if (!d.open) throw std::logic_error("DatasetWriter::finish called twice");
  if (valid_every < 2)
    throw std::invalid_argument("DatasetWriter::finish: valid_every " +
                                std::to_string(valid_every) + " must be >= 2");
  std::vector<std::string> train, valid;
  for (int i = 0; i < d.count; ++i)
    (is_valid_index(i, d.count, valid_every) ? valid : train).push_back("demo_" + std::to_string(i));
  try {
    h5::write_int_attr(d.data, "total", d.total);
    H5::Group mask = h5::create_group(d.file, "mask");
    h5::write_string_dataset(mask, "train", train);
    h5::write_string_dataset(mask, "valid", valid);
    mask.close();
    d.data.close();
    d.file.close();
    d.open = false;
  } catch (const H5::Exception& e) {
    d.fail(e);
  }
  d.out->commit();  // fsync, rename into place (refusing an existing file unless forced), fsync the folder
  d.finished = true;
}

}  // namespace stamo::data
