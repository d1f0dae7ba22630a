// Crafted and truncated HDF5 files against the dataset reader: huge dimensions, wrong ranks, wrong
// element types, oversized attributes and chunks, a truncated copy of a real file. Each one is a
// one-line std::runtime_error naming the file (and the limit), never a crash or an allocation sized
// by the file. The files are written with the HDF5 C++ API; the big datasets are chunked and never
// written, so they cost no disk space.
#include <H5Cpp.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "stamo/data/dataset.h"

#include "test_temp_dir.h"

namespace fs = std::filesystem;
using stamo::data::Dataset;
using stamo::data::DatasetLimits;

namespace {

fs::path temp_dir() { return stamo::test_temp_dir(); }

/// One dataset of a crafted demo: dims, file type, chunk dims ({} = contiguous), written or not.
struct Spec {
  std::vector<hsize_t> dims;
  H5::DataType type = H5::PredType::IEEE_F32LE;
  std::vector<hsize_t> chunk;
};

H5::DataSet make(H5::Group& g, const std::string& name, const Spec& s) {
  H5::DSetCreatPropList pl;
  if (!s.chunk.empty()) pl.setChunk(static_cast<int>(s.chunk.size()), s.chunk.data());
  return g.createDataSet(name, s.type, H5::DataSpace(static_cast<int>(s.dims.size()), s.dims.data()), pl);
}

/// A file with `demos` demos of actions / obs/top_image / states as given (zero-filled, unwritten).
void craft(const fs::path& p, const Spec& actions, const Spec& image, const Spec* states = nullptr, int demos = 1) {
  H5::H5File f(p.string(), H5F_ACC_TRUNC);
  H5::Group data = f.createGroup("data");
  for (int d = 0; d < demos; ++d) {
    H5::Group g = data.createGroup("demo_" + std::to_string(d));
    make(g, "actions", actions);
    if (states) make(g, "states", *states);
    H5::Group obs = g.createGroup("obs");
    make(obs, "top_image", image);
  }
}

Spec actions(hsize_t T, hsize_t A) { return {{T, A}, H5::PredType::IEEE_F32LE, {1, std::min<hsize_t>(A, 1024)}}; }
Spec image(hsize_t T, hsize_t H, hsize_t W) {
  return {{T, H, W, 3}, H5::PredType::STD_U8LE, {1, std::min<hsize_t>(H, 64), std::min<hsize_t>(W, 64), 3}};
}

/// Opening `p` throws one std::runtime_error line naming the file and every needle.
void expect_refused(const fs::path& p, std::initializer_list<std::string> needles, const DatasetLimits& lim = {}) {
  try {
    const Dataset ds(p, "", lim);
    for (int i = 0; i < ds.num_episodes(); ++i) (void)ds.episode(i);
    ADD_FAILURE() << p << " was accepted";
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "not one line: " << msg;
    EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
    for (const auto& n : needles) EXPECT_NE(msg.find(n), std::string::npos) << "expected '" << n << "' in: " << msg;
  }
}

}  // namespace

TEST(DatasetLimits, ASmallCraftedFileWithinTheLimitsIsRead) {
  // The crafting helper itself makes readable files: the refusals below are about their numbers.
  const fs::path p = temp_dir() / "ok.hdf5";
  craft(p, actions(5, 2), image(5, 8, 8));
  const Dataset ds(p);
  EXPECT_EQ(ds.num_episodes(), 1);
  EXPECT_EQ(ds.episode(0).length(), 5);
  EXPECT_NO_THROW(stamo::data::check_dataset_file(p));
}

TEST(DatasetLimits, HugeDimensionsAreRefusedBeforeAnyAllocation) {
  const fs::path d = temp_dir();
  craft(d / "long.hdf5", actions(4'000'000'000ull, 2), image(4'000'000'000ull, 8, 8));
  expect_refused(d / "long.hdf5", {"episode length", "4000000000", "max_steps"});
  craft(d / "wide.hdf5", actions(4, 2), image(4, 100000, 8));
  expect_refused(d / "wide.hdf5", {"image height", "100000", "max_image_side"});
  craft(d / "tall.hdf5", actions(4, 2), image(4, 8, 1ull << 40));
  expect_refused(d / "tall.hdf5", {"image width", "max_image_side"});
  craft(d / "adim.hdf5", actions(4, 1'000'000), image(4, 8, 8));
  expect_refused(d / "adim.hdf5", {"action dimension", "1000000", "max_action_dim"});
  const Spec states{{4, 10'000'000}, H5::PredType::IEEE_F32LE, {1, 1000}};
  craft(d / "sdim.hdf5", actions(4, 2), image(4, 8, 8), &states);
  expect_refused(d / "sdim.hdf5", {"state dimension", "max_state_dim"});
  // Every dimension within its cap, their product is not: 90000 frames of 4096 x 4096.
  craft(d / "bytes.hdf5", actions(90000, 2), image(90000, 4096, 4096));
  expect_refused(d / "bytes.hdf5", {"size in memory", "max_episode_bytes"});
}

TEST(DatasetLimits, TotalsOverAllEpisodesAreCapped) {
  const fs::path d = temp_dir();
  craft(d / "many.hdf5", actions(100, 2), image(100, 8, 8), nullptr, 6);
  DatasetLimits lim;
  lim.max_episodes = 5;
  expect_refused(d / "many.hdf5", {"max_episodes"}, lim);
  lim = {};
  lim.max_total_steps = 500;
  expect_refused(d / "many.hdf5", {"steps of all episodes", "600", "max_total_steps"}, lim);
  lim = {};
  lim.max_total_bytes = 100000;
  expect_refused(d / "many.hdf5", {"size of all episodes", "max_total_bytes"}, lim);
}

TEST(DatasetLimits, WrongRanksAreRefused) {
  const fs::path d = temp_dir();
  craft(d / "a3.hdf5", {{4, 2, 2}, H5::PredType::IEEE_F32LE, {}}, image(4, 8, 8));
  expect_refused(d / "a3.hdf5", {"actions has shape [4,2,2]", "expected [T,A]"});
  craft(d / "i3.hdf5", actions(4, 2), {{4, 8, 8}, H5::PredType::STD_U8LE, {}});
  expect_refused(d / "i3.hdf5", {"top_image has shape [4,8,8]", "[T,H,W,3]"});
  craft(d / "i5.hdf5", actions(4, 2), {{4, 8, 8, 3, 1}, H5::PredType::STD_U8LE, {}});
  expect_refused(d / "i5.hdf5", {"[T,H,W,3]"});
  craft(d / "c4.hdf5", actions(4, 2), {{4, 8, 8, 4}, H5::PredType::STD_U8LE, {}});
  expect_refused(d / "c4.hdf5", {"[4,8,8,4]"});
  craft(d / "len.hdf5", actions(4, 2), image(5, 8, 8));
  expect_refused(d / "len.hdf5", {"length mismatch"});
  const Spec states{{3, 2}, H5::PredType::IEEE_F32LE, {}};
  craft(d / "st.hdf5", actions(4, 2), image(4, 8, 8), &states);
  expect_refused(d / "st.hdf5", {"states has shape [3,2]"});
  {
    H5::H5File f((d / "scalar.hdf5").string(), H5F_ACC_TRUNC);
    H5::Group g = f.createGroup("data").createGroup("demo_0");
    g.createDataSet("actions", H5::PredType::IEEE_F32LE, H5::DataSpace(H5S_SCALAR));
    H5::Group obs = g.createGroup("obs");
    make(obs, "top_image", image(1, 8, 8));
  }
  expect_refused(d / "scalar.hdf5", {"actions has shape []"});
}

TEST(DatasetLimits, WrongElementTypesAreRefused) {
  const fs::path d = temp_dir();
  craft(d / "fimg.hdf5", actions(4, 2), {{4, 8, 8, 3}, H5::PredType::IEEE_F32LE, {}});
  expect_refused(d / "fimg.hdf5", {"top_image", "uint8"});
  craft(d / "u16img.hdf5", actions(4, 2), {{4, 8, 8, 3}, H5::PredType::STD_U16LE, {}});
  expect_refused(d / "u16img.hdf5", {"top_image", "uint8"});
  craft(d / "sact.hdf5", {{4, 2}, H5::StrType(H5::PredType::C_S1, 8), {}}, image(4, 8, 8));
  expect_refused(d / "sact.hdf5", {"actions", "numeric"});
  H5::CompType ct(static_cast<size_t>(8));
  ct.insertMember("a", 0, H5::PredType::NATIVE_FLOAT);
  ct.insertMember("b", 4, H5::PredType::NATIVE_FLOAT);
  craft(d / "cact.hdf5", {{4, 2}, ct, {}}, image(4, 8, 8));
  expect_refused(d / "cact.hdf5", {"actions", "numeric"});
}

TEST(DatasetLimits, OversizedChunksAttributesAndMaskStringsAreRefused) {
  const fs::path d = temp_dir();
  craft(d / "chunk.hdf5", actions(4, 2), {{4, 64, 64, 3}, H5::PredType::STD_U8LE, {4, 64, 64, 3}});
  DatasetLimits lim;
  lim.max_chunk_bytes = 10000;
  expect_refused(d / "chunk.hdf5", {"storage chunk", "49152", "max_chunk_bytes"}, lim);

  craft(d / "attr.hdf5", actions(4, 2), image(4, 8, 8));
  {
    H5::H5File f((d / "attr.hdf5").string(), H5F_ACC_RDWR);
    H5::Group data = f.openGroup("data");
    const hsize_t n = 1000;  // over the (lowered) limit: the reader must not size a buffer by it
    std::vector<float> v(n, 0.f);
    H5::Attribute a = data.createAttribute("action_low", H5::PredType::IEEE_F32LE, H5::DataSpace(1, &n));
    a.write(H5::PredType::NATIVE_FLOAT, v.data());
  }
  lim = {};
  lim.max_attribute_values = 100;
  expect_refused(d / "attr.hdf5", {"action_low", "1000", "limit"}, lim);

  craft(d / "mask.hdf5", actions(4, 2), image(4, 8, 8));
  {
    H5::H5File f((d / "mask.hdf5").string(), H5F_ACC_RDWR);
    H5::Group mask = f.createGroup("mask");
    const hsize_t n = 1;
    H5::StrType wide(H5::PredType::C_S1, 1 << 20);  // one 1 MiB fixed-length name
    mask.createDataSet("train", wide, H5::DataSpace(1, &n));
    mask.createDataSet("valid", wide, H5::DataSpace(1, &n));
  }
  expect_refused(d / "mask.hdf5", {"mask", "1048576", "limit"});
}

TEST(DatasetLimits, ATruncatedCopyOfARealFileIsAOneLineError) {
  const fs::path d = temp_dir();
  const fs::path full = d / "full.hdf5";
  {
    stamo::data::DatasetMeta m;
    m.env = "reach";
    m.camera = "top";
    m.width = m.height = 16;
    m.action_low = Eigen::VectorXf::Constant(2, -1.f);
    m.action_high = Eigen::VectorXf::Constant(2, 1.f);
    stamo::data::DatasetWriter w(full, m);
    std::mt19937 rng(3);
    for (int e = 0; e < 6; ++e) {
      stamo::data::Episode ep;
      ep.actions = stamo::data::MatrixRowF::Random(20, 2);
      ep.states = stamo::data::MatrixRowF::Random(20, 3);
      for (int t = 0; t < 20; ++t) {
        cv::Mat im(16, 16, CV_8UC3);
        cv::randu(im, 0, 256);
        ep.images.push_back(im);
      }
      w.append(ep);
    }
    w.finish();
  }
  ASSERT_NO_THROW(stamo::data::check_dataset_file(full));
  const auto size = fs::file_size(full);
  for (double frac : {0.9, 0.5, 0.1, 0.01}) {
    const fs::path cut = d / ("cut" + std::to_string(static_cast<int>(frac * 100)) + ".hdf5");
    fs::copy_file(full, cut, fs::copy_options::overwrite_existing);
    fs::resize_file(cut, static_cast<uintmax_t>(static_cast<double>(size) * frac));
    SCOPED_TRACE(cut.string());
    try {
      (void)stamo::data::check_dataset_file(cut);
      ADD_FAILURE() << "a truncated file was accepted";
    } catch (const std::runtime_error& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
      EXPECT_NE(msg.find(cut.string()), std::string::npos) << msg;
    }
  }
}

TEST(DatasetLimits, DemoNamesWithHugeNumbersAreSortedWithoutOverflow) {
  const fs::path p = temp_dir() / "names.hdf5";
  {
    H5::H5File f(p.string(), H5F_ACC_TRUNC);
    H5::Group data = f.createGroup("data");
    for (const char* n : {"demo_99999999999999999999999", "demo_2", "demo_10"}) {
      H5::Group g = data.createGroup(n);
      make(g, "actions", actions(2, 1));
      H5::Group obs = g.createGroup("obs");
      make(obs, "top_image", image(2, 4, 4));
    }
  }
  const Dataset ds(p);
  EXPECT_EQ(ds.demo_names(), (std::vector<std::string>{"demo_2", "demo_10", "demo_99999999999999999999999"}));
}
