// Dataset writer/reader: round trip, LIBERO-style foreign files, bad input, crash safety.
#include "stamo/data/dataset.h"

#include <H5Cpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <vector>
#include <fstream>
#include <random>
#include <thread>

#include "stamo/data/contact_sheet.h"

#include "test_temp_dir.h"

namespace fs = std::filesystem;
using stamo::data::Dataset;
using stamo::data::DatasetMeta;
using stamo::data::DatasetWriter;
using stamo::data::Episode;
using stamo::data::MatrixRowF;

namespace {

fs::path temp_dir() { return stamo::test_temp_dir(); }

DatasetMeta test_meta(int w = 16, int h = 12) {
  DatasetMeta m;
  m.env = "push_cube";
  m.action_meaning = {"dx [m]", "dy [m]"};
  m.state_names = {"ee_x", "ee_y", "cube_x"};
  m.action_low = Eigen::VectorXf::Constant(2, -0.05f);
  m.action_high = Eigen::VectorXf::Constant(2, 0.05f);
  m.control_hz = 10;
  m.camera = "top";
  m.width = w;
  m.height = h;
  m.policy = "expert noise=0.3";
  m.seed = 1234567890123ull;
  m.extra_json = R"({"variation": false})";
  return m;
}

Episode random_episode(std::mt19937_64& rng, int T, int w = 16, int h = 12) {
  std::uniform_real_distribution<float> u(-1, 1);
  Episode ep;
  ep.actions = MatrixRowF(T, 2);
  ep.states = MatrixRowF(T, 3);
  for (Eigen::Index i = 0; i < ep.actions.size(); ++i) ep.actions.data()[i] = u(rng);
  for (Eigen::Index i = 0; i < ep.states.size(); ++i) ep.states.data()[i] = u(rng);
  for (int t = 0; t < T; ++t) {
    cv::Mat im(h, w, CV_8UC3);
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w * 3; ++c) im.ptr(r)[c] = static_cast<uint8_t>(rng() & 0xFF);
    ep.images.push_back(im);
  }
  ep.goal = Eigen::VectorXf::Constant(3, u(rng));
  ep.success = T % 2 == 0;
  ep.seed = rng();
  return ep;
}

bool same_image(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

/// Expects `fn` to throw std::runtime_error whose message contains every needle.
template <typename Fn>
void expect_error(Fn fn, std::initializer_list<std::string> needles) {
  try {
    fn();
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    for (const auto& n : needles) EXPECT_NE(msg.find(n), std::string::npos) << msg;
  }
}

/// Writes a file with LIBERO's layout by hand: obs/agentview_rgb, eye_in_hand_rgb, 7-D float64
/// actions, "states" and "robot_states", env_args JSON, no mask/ group.
void write_libero_like(const fs::path& p, int demos, int T, bool with_states = true) {
  H5::H5File f(p.string(), H5F_ACC_TRUNC);
  H5::Group data = f.createGroup("data");
  {
    H5::StrType st(H5::PredType::C_S1, H5T_VARIABLE);
    H5::Attribute a = data.createAttribute("env_args", st, H5::DataSpace(H5S_SCALAR));
    a.write(st, std::string(R"({"env_name": "Libero_Kitchen", "type": 1,)"
                            R"( "env_kwargs": {"control_freq": 20, "camera_names": ["agentview"]}})"));
  }
  for (int d = 0; d < demos; ++d) {
    H5::Group g = data.createGroup("demo_" + std::to_string(d));
    std::vector<double> actions(static_cast<size_t>(T) * 7);
    for (size_t i = 0; i < actions.size(); ++i) actions[i] = 0.001 * static_cast<double>(i) + d;
    const hsize_t adims[2] = {static_cast<hsize_t>(T), 7};
    g.createDataSet("actions", H5::PredType::IEEE_F64LE, H5::DataSpace(2, adims))
        .write(actions.data(), H5::PredType::NATIVE_DOUBLE);
    if (with_states) {
      const hsize_t sdims[2] = {static_cast<hsize_t>(T), 9};
      std::vector<double> s(static_cast<size_t>(T) * 9, 0.5);
      g.createDataSet("states", H5::PredType::IEEE_F64LE, H5::DataSpace(2, sdims))
          .write(s.data(), H5::PredType::NATIVE_DOUBLE);
      g.createDataSet("robot_states", H5::PredType::IEEE_F64LE, H5::DataSpace(2, sdims))
          .write(s.data(), H5::PredType::NATIVE_DOUBLE);
    }
    H5::Group obs = g.createGroup("obs");
    const hsize_t idims[4] = {static_cast<hsize_t>(T), 8, 10, 3};
    std::vector<uint8_t> px(static_cast<size_t>(T) * 8 * 10 * 3);
    for (size_t i = 0; i < px.size(); ++i) px[i] = static_cast<uint8_t>(i * 7 + d);
    obs.createDataSet("agentview_rgb", H5::PredType::STD_U8LE, H5::DataSpace(4, idims))
        .write(px.data(), H5::PredType::NATIVE_UINT8);
    for (auto& v : px) v = static_cast<uint8_t>(255 - v);
    obs.createDataSet("eye_in_hand_rgb", H5::PredType::STD_U8LE, H5::DataSpace(4, idims))
        .write(px.data(), H5::PredType::NATIVE_UINT8);
    const hsize_t jdims[2] = {static_cast<hsize_t>(T), 7};
    std::vector<double> j(static_cast<size_t>(T) * 7, 0.0);
    obs.createDataSet("joint_states", H5::PredType::IEEE_F64LE, H5::DataSpace(2, jdims))
        .write(j.data(), H5::PredType::NATIVE_DOUBLE);
  }
}

}  // namespace

TEST(DatasetRoundTrip, WrittenEpisodesAndMetaReadBackBitExact) {
  const fs::path dir = temp_dir();
  const fs::path out = dir / "rt.hdf5";
  std::mt19937_64 rng(7);
  std::vector<Episode> eps;
  for (int i = 0; i < 12; ++i) eps.push_back(random_episode(rng, 3 + i % 5));
  {
    DatasetWriter w(out, test_meta());
    for (const auto& e : eps) w.append(e);
    w.finish(10);
  }
  ASSERT_TRUE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));

  const Dataset ds(out);
  ASSERT_EQ(ds.num_episodes(), 12);
  EXPECT_EQ(ds.obs_key(), "top_image");
  EXPECT_EQ(ds.demo_names()[10], "demo_10");  // natural order, not demo_1, demo_10, demo_11, demo_2
  const DatasetMeta m = ds.meta(), ref = test_meta();
  EXPECT_EQ(m.env, ref.env);
  EXPECT_EQ(m.action_meaning, ref.action_meaning);
  EXPECT_EQ(m.state_names, ref.state_names);
  EXPECT_EQ(m.action_low, ref.action_low);
  EXPECT_EQ(m.action_high, ref.action_high);
  EXPECT_EQ(m.control_hz, ref.control_hz);
  EXPECT_EQ(m.camera, "top");
  EXPECT_EQ(m.width, 16);
  EXPECT_EQ(m.height, 12);
  EXPECT_EQ(m.policy, ref.policy);
  EXPECT_EQ(m.seed, ref.seed);
  EXPECT_NE(m.extra_json.find("variation"), std::string::npos) << m.extra_json;
  for (int i = 0; i < 12; ++i) {
    const Episode e = ds.episode(i);
    ASSERT_EQ(e.length(), eps[i].length());
    EXPECT_EQ(ds.episode_length(i), eps[i].length());
    EXPECT_EQ(e.actions, eps[i].actions) << "episode " << i;
    EXPECT_EQ(e.states, eps[i].states) << "episode " << i;
    for (int t = 0; t < e.length(); ++t)
      EXPECT_TRUE(same_image(e.images[t], eps[i].images[t])) << "episode " << i << " t " << t;
    EXPECT_EQ(ds.episode_actions(i), eps[i].actions);
    EXPECT_EQ(e.goal, eps[i].goal);
    EXPECT_EQ(e.success, eps[i].success);
    EXPECT_EQ(e.seed, eps[i].seed);
  }
  // Every 10th episode is held out: demo_9 valid, the other 11 train.
  EXPECT_EQ(ds.valid_indices(), std::vector<int>{9});
  EXPECT_EQ(ds.train_indices().size(), 11u);
}

TEST(DatasetRoundTrip, SummaryStatisticsMatchTheActions) {
  const fs::path out = temp_dir() / "s.hdf5";
  std::mt19937_64 rng(3);
  std::vector<Episode> eps{random_episode(rng, 4), random_episode(rng, 6)};
  {
    DatasetWriter w(out, test_meta());
    for (const auto& e : eps) w.append(e);
    w.finish();
  }
  const auto s = Dataset(out).summary();
  EXPECT_EQ(s.episodes, 2);
  EXPECT_EQ(s.total_steps, 10);
  EXPECT_EQ(s.min_length, 4);
  EXPECT_EQ(s.max_length, 6);
  EXPECT_EQ(s.obs_keys, std::vector<std::string>{"top_image"});
  EXPECT_EQ(s.state_dim, 3);
  EXPECT_EQ(s.successes, 2);  // lengths 4 and 6 are even: random_episode marks them successful
  EXPECT_EQ(s.train_episodes, 1);  // with fewer than 10 episodes, the last one is held out
  EXPECT_EQ(s.valid_episodes, 1);
  MatrixRowF all(10, 2);
  all << eps[0].actions, eps[1].actions;
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR(s.action_mean(j), all.col(j).mean(), 1e-6);
    EXPECT_EQ(s.action_min(j), all.col(j).minCoeff());
    EXPECT_EQ(s.action_max(j), all.col(j).maxCoeff());
    const double var = (all.col(j).array() - all.col(j).mean()).square().mean();
    EXPECT_NEAR(s.action_std(j), std::sqrt(var), 1e-5);
  }
}

TEST(DatasetRoundTrip, ImagesAreStoredChunkedPerFrameWithGzip) {
  const fs::path out = temp_dir() / "c.hdf5";
  std::mt19937_64 rng(1);
  {
    DatasetWriter w(out, test_meta());
    w.append(random_episode(rng, 5));
    w.finish();
  }
  H5::H5File f(out.string(), H5F_ACC_RDONLY);
  const H5::DataSet ds = f.openDataSet("data/demo_0/obs/top_image");
  const H5::DSetCreatPropList p = ds.getCreatePlist();
  ASSERT_EQ(p.getLayout(), H5D_CHUNKED);
  hsize_t chunk[4];
  ASSERT_EQ(p.getChunk(4, chunk), 4);
  EXPECT_EQ(chunk[0], 1u);
  EXPECT_EQ(chunk[1], 12u);
  EXPECT_EQ(chunk[2], 16u);
  EXPECT_EQ(chunk[3], 3u);
  EXPECT_TRUE(p.allFiltersAvail());
  ASSERT_GE(p.getNfilters(), 1);
  unsigned flags = 0;
  size_t nelem = 1;
  unsigned level = 0;
  char name[32];
  unsigned config = 0;
  EXPECT_EQ(p.getFilter(0, flags, nelem, &level, sizeof(name), name, config), H5Z_FILTER_DEFLATE);
  // robomimic's per-demo attribute and the masks as demo-name strings.
  const H5::Group demo = f.openGroup("data/demo_0");
  int64_t n = 0;
  demo.openAttribute("num_samples").read(H5::PredType::NATIVE_INT64, &n);
  EXPECT_EQ(n, 5);
  EXPECT_TRUE(f.nameExists("mask/train"));
  EXPECT_TRUE(f.nameExists("mask/valid"));
  EXPECT_TRUE(f.openGroup("data").attrExists("env_args"));
}

TEST(DatasetRoundTrip, SameEpisodesGiveByteIdenticalFiles) {
  const fs::path dir = temp_dir();
  for (const char* name : {"a.hdf5", "b.hdf5"}) {
    std::mt19937_64 rng(8);
    DatasetWriter w(dir / name, test_meta());
    for (int i = 0; i < 3; ++i) w.append(random_episode(rng, 4));
    w.finish();
    std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // a stored time would differ
  }
  std::ifstream a(dir / "a.hdf5", std::ios::binary), b(dir / "b.hdf5", std::ios::binary);
  const std::string ba{std::istreambuf_iterator<char>(a), {}}, bb{std::istreambuf_iterator<char>(b), {}};
  EXPECT_FALSE(ba.empty());
  EXPECT_TRUE(ba == bb) << "files differ";
}

TEST(DatasetLibero, FileWithLiberoKeyNamesIsRead) {
  const fs::path p = temp_dir() / "libero.hdf5";
  write_libero_like(p, 12, 5);
  const Dataset ds(p);
  EXPECT_EQ(ds.obs_key(), "agentview_rgb");  // first *_rgb key by default
  EXPECT_EQ(ds.num_episodes(), 12);
  EXPECT_EQ(ds.meta().env, "Libero_Kitchen");
  EXPECT_EQ(ds.meta().control_hz, 20);
  EXPECT_EQ(ds.meta().camera, "agentview");
  EXPECT_EQ(ds.meta().width, 10);
  EXPECT_EQ(ds.meta().height, 8);
  // No mask/: 90/10 by index, every 10th held out.
  EXPECT_EQ(ds.valid_indices(), std::vector<int>{9});
  EXPECT_EQ(ds.train_indices().size(), 11u);
  const Episode e = ds.episode(2);
  ASSERT_EQ(e.length(), 5);
  EXPECT_EQ(e.actions.cols(), 7);
  EXPECT_FLOAT_EQ(e.actions(1, 3), static_cast<float>(0.001 * 10 + 2));
  EXPECT_EQ(e.states.cols(), 9);
  EXPECT_EQ(e.images[0].type(), CV_8UC3);
  EXPECT_EQ(e.images[0].at<cv::Vec3b>(0, 0)[1], static_cast<uint8_t>(1 * 7 + 2));
  EXPECT_EQ(e.images[1].at<cv::Vec3b>(0, 0)[0], static_cast<uint8_t>(240 * 7 + 2));
}

TEST(DatasetLibero, CameraKeyIsSelectableByKeyOrCameraName) {
  const fs::path p = temp_dir() / "libero.hdf5";
  write_libero_like(p, 2, 3);
  const Dataset a(p, "eye_in_hand_rgb");
  const Dataset b(p, "eye_in_hand");
  EXPECT_EQ(a.obs_key(), "eye_in_hand_rgb");
  EXPECT_EQ(b.obs_key(), "eye_in_hand_rgb");
  EXPECT_EQ(a.meta().camera, "eye_in_hand");
  EXPECT_EQ(a.episode(0).images[0].at<cv::Vec3b>(0, 0)[0], 255);
}

TEST(DatasetLibero, MissingStatesGiveAnEmptyStateMatrix) {
  const fs::path p = temp_dir() / "nostates.hdf5";
  write_libero_like(p, 1, 4, /*with_states=*/false);
  const Episode e = Dataset(p).episode(0);
  EXPECT_EQ(e.states.rows(), 4);
  EXPECT_EQ(e.states.cols(), 0);
}

TEST(DatasetBadInput, MissingFileNamesTheFile) {
  const fs::path p = temp_dir() / "nope.hdf5";
  expect_error([&] { Dataset ds(p); }, {p.string(), "does not exist"});
}

TEST(DatasetBadInput, TextFileIsNotHdf5) {
  const fs::path p = temp_dir() / "text.hdf5";
  std::ofstream(p) << "this is not an HDF5 file\n";
  expect_error([&] { Dataset ds(p); }, {p.string(), "not an HDF5 file"});
}

TEST(DatasetBadInput, MissingDataGroupListsTopLevelKeys) {
  const fs::path p = temp_dir() / "nodata.hdf5";
  { H5::H5File(p.string(), H5F_ACC_TRUNC).createGroup("something"); }
  expect_error([&] { Dataset ds(p); }, {p.string(), "'data'", "something"});
}

TEST(DatasetBadInput, MissingObsKeyListsAvailableKeys) {
  const fs::path p = temp_dir() / "libero.hdf5";
  write_libero_like(p, 1, 3);
  expect_error([&] { Dataset ds(p, "frontview_image"); },
               {p.string(), "frontview_image", "agentview_rgb", "eye_in_hand_rgb"});
}

TEST(DatasetBadInput, MissingActionsNamesTheDemo) {
  const fs::path p = temp_dir() / "noactions.hdf5";
  write_libero_like(p, 2, 3);
  { H5::H5File(p.string(), H5F_ACC_RDWR).unlink("data/demo_1/actions"); }
  expect_error([&] { Dataset ds(p); }, {p.string(), "data/demo_1", "'actions'"});
}

TEST(DatasetBadInput, WrongImageRankIsReportedWithTheShape) {
  const fs::path p = temp_dir() / "rank.hdf5";
  {
    H5::H5File f(p.string(), H5F_ACC_TRUNC);
    H5::Group g = f.createGroup("data").createGroup("demo_0");
    const hsize_t ad[2] = {3, 2};
    std::vector<float> a(6, 0);
    g.createDataSet("actions", H5::PredType::IEEE_F32LE, H5::DataSpace(2, ad))
        .write(a.data(), H5::PredType::NATIVE_FLOAT);
    const hsize_t id[3] = {3, 8, 8};
    std::vector<uint8_t> px(3 * 8 * 8, 0);
    g.createGroup("obs")
        .createDataSet("top_image", H5::PredType::STD_U8LE, H5::DataSpace(3, id))
        .write(px.data(), H5::PredType::NATIVE_UINT8);
  }
  expect_error([&] { Dataset ds(p); }, {p.string(), "top_image", "[3,8,8]", "[T,H,W,3]"});
}

TEST(DatasetBadInput, LengthMismatchBetweenActionsAndImages) {
  const fs::path p = temp_dir() / "len.hdf5";
  {
    H5::H5File f(p.string(), H5F_ACC_TRUNC);
    H5::Group g = f.createGroup("data").createGroup("demo_0");
    const hsize_t ad[2] = {4, 2};
    std::vector<float> a(8, 0);
    g.createDataSet("actions", H5::PredType::IEEE_F32LE, H5::DataSpace(2, ad))
        .write(a.data(), H5::PredType::NATIVE_FLOAT);
    const hsize_t id[4] = {3, 8, 8, 3};
    std::vector<uint8_t> px(3 * 8 * 8 * 3, 0);
    g.createGroup("obs")
        .createDataSet("top_image", H5::PredType::STD_U8LE, H5::DataSpace(4, id))
        .write(px.data(), H5::PredType::NATIVE_UINT8);
  }
  expect_error([&] { Dataset ds(p); }, {p.string(), "length mismatch", "[4,2]", "[3,8,8,3]"});
}

TEST(DatasetBadInput, OutOfRangeEpisodeIndexThrows) {
  const fs::path p = temp_dir() / "libero.hdf5";
  write_libero_like(p, 2, 3);
  const Dataset ds(p);
  EXPECT_THROW(ds.episode(2), std::out_of_range);
  EXPECT_THROW(ds.episode_length(-1), std::out_of_range);
}

TEST(DatasetWriterChecks, InconsistentEpisodesAreRejected) {
  const fs::path out = temp_dir() / "bad.hdf5";
  std::mt19937_64 rng(5);
  DatasetWriter w(out, test_meta());
  Episode e = random_episode(rng, 3);
  e.actions.conservativeResize(2, Eigen::NoChange);
  EXPECT_THROW(w.append(e), std::invalid_argument);
  Episode wrong_size = random_episode(rng, 3, 8, 8);
  EXPECT_THROW(w.append(wrong_size), std::invalid_argument);
  Episode wrong_dim = random_episode(rng, 3);
  wrong_dim.actions = MatrixRowF::Zero(3, 3);
  EXPECT_THROW(w.append(wrong_dim), std::invalid_argument);
}

TEST(DatasetCrashSafety, UnfinishedWriterLeavesNothingAtTheDestination) {
  const fs::path dir = temp_dir();
  const fs::path out = dir / "x.hdf5";
  std::mt19937_64 rng(2);
  try {
    DatasetWriter w(out, test_meta());
    w.append(random_episode(rng, 4));
    int temps = 0;  // the file being written: one temporary file next to the destination
    for (const auto& e : fs::directory_iterator(dir)) temps += stamo::is_atomic_temp_name(e.path().filename().string());
    EXPECT_EQ(temps, 1);
    EXPECT_FALSE(fs::exists(out));
    throw std::runtime_error("simulated failure during collection");
  } catch (const std::runtime_error&) {
  }
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(DatasetCrashSafety, InterruptedRewriteKeepsThePreviousFileIntact) {
  const fs::path out = temp_dir() / "keep.hdf5";
  std::mt19937_64 rng(4);
  {
    DatasetWriter w(out, test_meta());
    w.append(random_episode(rng, 2));
    w.finish();
  }
  {
    stamo::AtomicWriteOptions replace;
    replace.force = true;
    DatasetWriter w(out, test_meta(), replace);
    w.append(random_episode(rng, 7));
    // destroyed without finish()
  }
  const Dataset ds(out);
  EXPECT_EQ(ds.num_episodes(), 1);
  EXPECT_EQ(ds.episode_length(0), 2);
  EXPECT_EQ(std::distance(fs::directory_iterator(out.parent_path()), fs::directory_iterator()), 1);
}

TEST(DatasetCrashSafety, AnExistingFileIsReplacedOnlyWhenForced) {
  const fs::path out = temp_dir() / "keep.hdf5";
  std::mt19937_64 rng(5);
  {
    DatasetWriter w(out, test_meta());
    w.append(random_episode(rng, 2));
    w.finish();
  }
  try {
    DatasetWriter w(out, test_meta());
    FAIL() << "an existing dataset was opened for replacing without force";
  } catch (const stamo::OutputExistsError& e) {
    EXPECT_NE(std::string(e.what()).find(out.string()), std::string::npos) << e.what();
  }
  EXPECT_EQ(Dataset(out).episode_length(0), 2);
  {
    stamo::AtomicWriteOptions replace;
    replace.force = true;
    DatasetWriter w(out, test_meta(), replace);
    w.append(random_episode(rng, 5));
    w.finish();
  }
  EXPECT_EQ(Dataset(out).episode_length(0), 5);
}

TEST(ContactSheet, HasOneRowPerEpisodeAndOneColumnPerFrame) {
  const fs::path out = temp_dir() / "sheet.hdf5";
  std::mt19937_64 rng(9);
  {
    DatasetWriter w(out, test_meta(16, 16));
    for (int i = 0; i < 5; ++i) w.append(random_episode(rng, 10, 16, 16));
    w.finish();
  }
  const Dataset ds(out);
  stamo::data::ContactSheetOptions o;
  o.episodes = 3;
  o.frames = 4;
  o.cell = 32;
  o.separator = 2;
  o.labels = false;
  const cv::Mat sheet = stamo::data::contact_sheet(ds, o);
  ASSERT_EQ(sheet.type(), CV_8UC3);
  EXPECT_EQ(sheet.rows, 2 + 3 * (32 + 2));
  EXPECT_EQ(sheet.cols, 2 + 4 * (32 + 2));
  // Row 1 is episode 2 (0, 2, 4 spread over 5); column 3 is its last frame, upscaled x2 nearest.
  const cv::Mat last = ds.episode(2).images[9];
  const cv::Vec3b px = sheet.at<cv::Vec3b>(2 + 34 + 2 * 5, 2 + 3 * 34 + 2 * 7);
  EXPECT_EQ(px, last.at<cv::Vec3b>(5, 7));
  EXPECT_THROW(stamo::data::contact_sheet(ds, {.episodes = 0}), std::invalid_argument);
}

TEST(ContactSheetOptions, ValidateRefusesEmptyOrHugeSheets) {
  using stamo::data::ContactSheetOptions;
  EXPECT_NO_THROW(ContactSheetOptions{}.validate());
  std::vector<ContactSheetOptions> bads(4);
  bads[0].episodes = 0;
  bads[1].frames = -1;
  bads[2].cell = 2000;
  bads[3].separator = 65;
  for (const ContactSheetOptions& bad : bads)
    EXPECT_THROW(bad.validate(), std::invalid_argument) << bad.episodes << " " << bad.frames << " " << bad.cell;
}
