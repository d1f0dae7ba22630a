#include "stamo/eval/training_seeds.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <opencv2/core.hpp>

#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "test_temp_dir.h"

namespace stamo {
namespace {

namespace fs = std::filesystem;

TEST(TrainingSeeds, EvalSeedOneStartsFromTheEpisodesCollectSeedOneCollected) {
  EXPECT_EQ(overlapping_episodes({1, 200, "d"}, 1, 0, 40), 40);  // every eval episode is a training episode
  EXPECT_EQ(overlapping_episodes({1, 36, "d"}, 1, 0, 40), 36);
  EXPECT_EQ(overlapping_episodes({1, 200, "d"}, 100, 0, 40), 0);  // seed 100 shares no start with seed 1
  EXPECT_EQ(overlapping_episodes({1000, 40, "d"}, 1000, 30, 20), 10);  // --first-episode 30: episodes 30..39
  EXPECT_EQ(overlapping_episodes({1000, 40, "d"}, 1000, 40, 20), 0);
  EXPECT_EQ(overlapping_episodes({1000, 0, "d"}, 1000, 0, 20), 0);
}

TEST(TrainingSeeds, EvalAndCompareRefuseOverlapNamingBothSeedsUnlessAllowed) {
  const std::vector<TrainingSeeds> data = {{1, 200, "data/reach.hdf5"}};
  try {
    check_training_seeds(data, 1, 0, 40, false);
    FAIL() << "seed 1 overlaps the data of seed 1";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("episode seed 1 overlaps the training data's seed 1"), std::string::npos) << m;
    EXPECT_NE(m.find("40 of the 40 episodes"), std::string::npos) << m;
    EXPECT_NE(m.find("--allow-training-seeds"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
  EXPECT_EQ(check_training_seeds(data, 1, 0, 40, true), 40);  // allowed: a warning, the count
  EXPECT_EQ(check_training_seeds(data, 100, 0, 40, false), 0);
}

/// A dataset of `episodes` short episodes as `stamo collect --seed seed` records it.
void write_dataset(const fs::path& path, uint64_t seed, int episodes) {
  data::DatasetMeta m;
  m.env = "reach";
  m.width = m.height = 8;
  m.action_low = Eigen::VectorXf::Constant(2, -1.f);
  m.action_high = Eigen::VectorXf::Constant(2, 1.f);
  m.seed = seed;
  m.extra_json = R"j({"episode_seed_rule": "seed * 1000003 + i (uint64)"})j";
  data::DatasetWriter w(path, m);
  for (int e = 0; e < episodes; ++e) {
    data::Episode ep;
    ep.actions = data::MatrixRowF::Zero(3, 2);
    ep.states = data::MatrixRowF::Zero(3, 2);
    for (int t = 0; t < 3; ++t) ep.images.emplace_back(8, 8, CV_8UC3, cv::Scalar(1, 2, 3));
    ep.seed = seed * 1000003ull + static_cast<uint64_t>(e);
    w.append(ep);
  }
  w.finish();
}

TEST(TrainingSeeds, TheBundleKnowsItsDataSeedFromTheDatasetItsPartsName) {
  const fs::path dir = test_temp_dir();
  write_dataset(dir / "d.hdf5", 7, 3);
  Manifest m;
  m.parts["head_linear"].extra = R"({"data": "d.hdf5"})";
  m.parts["head_mlp"].extra = R"({"data": "d.hdf5"})";  // the same file: counted once
  const auto seeds = bundle_training_seeds(m, dir);
  ASSERT_EQ(seeds.size(), 1u);
  EXPECT_EQ(seeds[0].seed, 7u);
  EXPECT_EQ(seeds[0].episodes, 3);
  // A record in the manifest wins over the files.
  m.extra = nlohmann::json({{"training_data", training_data_record({9, 5, "x.hdf5"})}}).dump();
  const auto recorded = bundle_training_seeds(m, dir);
  ASSERT_EQ(recorded.size(), 1u);
  EXPECT_EQ(recorded[0].seed, 9u);
  EXPECT_EQ(recorded[0].episodes, 5);
}

int run_cli(const std::string& args, std::string* err) {
  const fs::path errf = test_temp_dir("cli") / "stderr.txt";
  const std::string cmd = std::string("cd ") + STAMO_SOURCE_DIR + " && " + STAMO_BIN + " " + args +
                          " >/dev/null 2>" + errf.string();
  const int status = std::system(cmd.c_str());
  std::ifstream in(errf);
  err->assign(std::istreambuf_iterator<char>(in), {});
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The shipped reach bundle was trained on data/reach.hdf5: `stamo eval` and `stamo compare` on its
// collection seed are refused (exit 2, one line naming both seeds), run with a loud warning when allowed.
TEST(TrainingSeeds, EvalAndCompareRefuseTheShippedBundlesTrainingSeeds) {
  const fs::path src = STAMO_SOURCE_DIR;
  if (!fs::exists(src / "data/reach.hdf5") || !fs::exists(src / "models/reach/manifest.json"))
    GTEST_SKIP() << "needs data/reach.hdf5 and models/reach";
  const auto data = dataset_training_seeds(src / "data/reach.hdf5");
  ASSERT_TRUE(data.has_value());
  const std::string seed = std::to_string(data->seed);
  std::string err;
  EXPECT_EQ(run_cli("eval --env reach --model models/reach --episodes 2 --seed " + seed, &err), 2);
  EXPECT_NE(err.find("episode seed " + seed + " overlaps the training data's seed " + seed), std::string::npos) << err;
  EXPECT_NE(err.find("2 of the 2 episodes"), std::string::npos) << err;
  EXPECT_EQ(run_cli("compare --env reach --episodes 2 --methods stamo-open --seed " + seed, &err), 2);
  EXPECT_NE(err.find("overlaps the training data's seed " + seed), std::string::npos) << err;
  EXPECT_EQ(run_cli("eval --env reach --model models/reach --episodes 1 --mode open --seed " + seed +
                        " --allow-training-seeds",
                    &err),
            0)
      << err;
  EXPECT_NE(err.find("NOT held-out"), std::string::npos) << err;
}

}  // namespace
}  // namespace stamo
