// Runs the built `stamo` binary: collect, dataset info/sheet, bad usage, Ctrl-C during collect.
#include <gtest/gtest.h>
#include <signal.h>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <thread>

#include "stamo/common/atomic_file.h"
#include "stamo/data/dataset.h"

#include "test_temp_dir.h"

namespace fs = std::filesystem;

namespace {

struct CmdResult {
  int code = -1;
  std::string out, err;
};

fs::path temp_dir() { return stamo::test_temp_dir(); }

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Runs `stamo <args>` through the shell, capturing stdout, stderr and the exit code.
CmdResult run_stamo(const std::string& args) {
  const fs::path dir = fs::temp_directory_path() / ("stamo_cli_run_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const std::string cmd = std::string("'") + STAMO_BIN + "' " + args + " >'" +
                          (dir / "out").string() + "' 2>'" + (dir / "err").string() + "'";
  const int status = std::system(cmd.c_str());
  CmdResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(dir / "out");
  r.err = slurp(dir / "err");
  return r;
}

int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace

TEST(CliCollect, CollectThenDatasetInfoJsonDescribesTheFile) {
  const fs::path out = temp_dir() / "push.hdf5";
  const CmdResult c = run_stamo("collect --env push_cube --episodes 4 --policy expert --noise 0.3 --seed 3 "
                      "--size 32 --max-steps 25 --out '" + out.string() + "'");
  ASSERT_EQ(c.code, 0) << c.err;
  ASSERT_TRUE(fs::exists(out));
  for (const auto& e : fs::directory_iterator(out.parent_path()))
    EXPECT_FALSE(stamo::is_atomic_temp_name(e.path().filename().string())) << e.path();

  const CmdResult i = run_stamo("dataset info --json '" + out.string() + "'");
  ASSERT_EQ(i.code, 0) << i.err;
  const nlohmann::json j = nlohmann::json::parse(i.out);
  EXPECT_EQ(j["env"], "push_cube");
  EXPECT_EQ(j["episodes"], 4);
  EXPECT_EQ(j["obs_key"], "top_image");
  EXPECT_EQ(j["image"]["width"], 32);
  EXPECT_EQ(j["image"]["height"], 32);
  EXPECT_GE(j["length"]["min"].get<int>(), 1);
  EXPECT_LE(j["length"]["max"].get<int>(), 25);
  EXPECT_EQ(j["split"]["train"].get<int>() + j["split"]["valid"].get<int>(), 4);
  const int A = j["actions"]["dim"];
  EXPECT_GT(A, 0);
  EXPECT_EQ(j["actions"]["meaning"].size(), static_cast<size_t>(A));
  for (int k = 0; k < A; ++k) {  // recorded actions are clipped to the bounds
    EXPECT_GE(j["actions"]["min"][k].get<double>(), j["actions"]["low"][k].get<double>() - 1e-6);
    EXPECT_LE(j["actions"]["max"][k].get<double>(), j["actions"]["high"][k].get<double>() + 1e-6);
  }
  EXPECT_EQ(j["meta"]["seed"], 3);
  EXPECT_EQ(j["meta"]["extra"]["episode_seed_rule"], "seed * 1000003 + i (uint64)");
  EXPECT_GT(j["states"]["dim"].get<int>(), 0);

  const fs::path png = out.parent_path() / "sheet.png";
  const CmdResult s = run_stamo("dataset sheet '" + out.string() + "' --out '" + png.string() +
                      "' --episodes 4 --frames 5 --cell 64");
  ASSERT_EQ(s.code, 0) << s.err;
  const cv::Mat img = cv::imread(png.string());
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.rows, 2 + 4 * (64 + 2));
  EXPECT_EQ(img.cols, 64 + 2 + 5 * (64 + 2));
}

TEST(CliTrainEncoder, PerEpisodeBackgroundOnAVariationDatasetTrainsAndIsRecorded) {
  const fs::path dir = temp_dir();
  const fs::path data = dir / "var.hdf5", model = dir / "enc";
  ASSERT_EQ(run_stamo("collect --env push_cube --episodes 12 --seed 5 --variation --max-steps 8 --out '" +
                      data.string() + "'").code, 0);
  const CmdResult t = run_stamo("train-encoder --data '" + data.string() + "' --out '" + model.string() +
                                "' --steps 12 --batch 4 --decoder-grid 8 --seed 0 --threads 1 --background episode");
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_TRUE(fs::exists(model / "encoder.pt"));
  EXPECT_TRUE(fs::exists(model / "background.png"));
  EXPECT_FALSE(fs::exists(model / "background_1.png")) << "one picture per episode background was written";
  EXPECT_NE(slurp(model / "train_encoder_command.txt").find("--background episode"), std::string::npos);
  const CmdResult bad = run_stamo("train-encoder --data '" + data.string() + "' --out '" + (dir / "x").string() +
                                  "' --background frame");
  EXPECT_EQ(bad.code, 2);
  EXPECT_EQ(count_lines(bad.err), 1) << bad.err;
  EXPECT_NE(bad.err.find("--background"), std::string::npos) << bad.err;
}

TEST(CliCollect, OutputDoesNotDependOnTheNumberOfThreads) {
  const fs::path dir = temp_dir();
  const std::string common = "collect --env push_cube --episodes 5 --seed 11 --size 24 --max-steps 15 ";
  ASSERT_EQ(run_stamo(common + "-j 1 --out '" + (dir / "a.hdf5").string() + "'").code, 0);
  ASSERT_EQ(run_stamo(common + "-j 2 --out '" + (dir / "b.hdf5").string() + "'").code, 0);
  const stamo::data::Dataset a(dir / "a.hdf5"), b(dir / "b.hdf5");
  ASSERT_EQ(a.num_episodes(), b.num_episodes());
  for (int i = 0; i < a.num_episodes(); ++i) {
    const auto ea = a.episode(i), eb = b.episode(i);
    ASSERT_EQ(ea.length(), eb.length()) << "episode " << i;
    EXPECT_EQ(ea.actions, eb.actions) << "episode " << i;
    EXPECT_EQ(ea.states, eb.states) << "episode " << i;
    EXPECT_EQ(ea.seed, 11u * 1000003u + static_cast<uint64_t>(i));
    for (int t = 0; t < ea.length(); ++t)
      EXPECT_EQ(cv::norm(ea.images[t], eb.images[t], cv::NORM_INF), 0) << "episode " << i << " t " << t;
  }
}

TEST(CliBadUsage, UnknownEnvironmentExitsTwoNamingIt) {
  const fs::path out = temp_dir() / "x.hdf5";
  const CmdResult r = run_stamo("collect --env no_such_env --episodes 2 --out '" + out.string() + "'");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("no_such_env"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(CliBadUsage, UnknownPolicyAndCameraExitTwo) {
  const fs::path out = temp_dir() / "x.hdf5";
  const CmdResult p = run_stamo("collect --env reach --episodes 1 --policy clever --out '" + out.string() + "'");
  EXPECT_EQ(p.code, 2);
  EXPECT_NE(p.err.find("clever"), std::string::npos) << p.err;
  const CmdResult c = run_stamo("collect --env reach --episodes 1 --camera nowhere --out '" + out.string() + "'");
  EXPECT_EQ(c.code, 2) << c.err;
  EXPECT_NE(c.err.find("nowhere"), std::string::npos) << c.err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
}

TEST(CliBadUsage, MissingOrNonHdf5DatasetExitsTwoNamingTheFile) {
  const fs::path dir = temp_dir();
  const fs::path missing = dir / "missing.hdf5";
  const CmdResult m = run_stamo("dataset info '" + missing.string() + "'");
  EXPECT_EQ(m.code, 2);
  EXPECT_EQ(count_lines(m.err), 1) << m.err;
  EXPECT_NE(m.err.find(missing.string()), std::string::npos) << m.err;

  const fs::path text = dir / "notes.hdf5";
  std::ofstream(text) << "hello\n";
  const CmdResult t = run_stamo("dataset sheet '" + text.string() + "' --out '" + (dir / "s.png").string() + "'");
  EXPECT_EQ(t.code, 2);
  EXPECT_NE(t.err.find("not an HDF5 file"), std::string::npos) << t.err;
  EXPECT_FALSE(fs::exists(dir / "s.png"));
}

TEST(CliCollect, AnExistingDatasetIsNotReplacedWithoutForce) {
  const fs::path out = temp_dir() / "d.hdf5";
  const std::string args = "collect --env reach --episodes 2 --size 16 --max-steps 5 --seed 3 --out '" + out.string() + "'";
  ASSERT_EQ(run_stamo(args).code, 0);
  std::ifstream in(out, std::ios::binary);
  const std::string before{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  const CmdResult again = run_stamo(args.substr(0, args.find("--seed")) + "--seed 4 --out '" + out.string() + "'");
  EXPECT_EQ(again.code, 2) << again.err;
  EXPECT_EQ(count_lines(again.err), 1) << again.err;
  EXPECT_NE(again.err.find(out.string()), std::string::npos) << again.err;
  EXPECT_NE(again.err.find("--force"), std::string::npos) << again.err;
  EXPECT_EQ(slurp(out), before) << "the dataset was replaced";
  const CmdResult forced = run_stamo(args.substr(0, args.find("--seed")) + "--seed 4 --force --out '" + out.string() + "'");
  ASSERT_EQ(forced.code, 0) << forced.err;
  EXPECT_NE(slurp(out), before);
  EXPECT_EQ(std::distance(fs::directory_iterator(out.parent_path()), fs::directory_iterator()), 1)
      << "a temporary file was left";
}

TEST(CliCollect, CtrlCStopsCleanlyAndLeavesNoFile) {
  const fs::path out = temp_dir() / "big.hdf5";
  // The file being written: a temporary file in the destination folder (AtomicFile).
  auto partial_exists = [&] {
    for (const auto& e : fs::directory_iterator(out.parent_path()))
      if (stamo::is_atomic_temp_name(e.path().filename().string())) return true;
    return false;
  };
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const int devnull = ::open("/dev/null", O_WRONLY);
    dup2(devnull, 1);
    dup2(devnull, 2);
    const std::string o = out.string();
    execl(STAMO_BIN, STAMO_BIN, "collect", "--env", "reach", "--episodes", "100000", "--size", "32",
          "--out", o.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until collection is under way (the partial file exists), then interrupt.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!partial_exists() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(partial_exists());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  kill(pid, SIGINT);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by a signal instead of stopping cleanly";
  EXPECT_EQ(WEXITSTATUS(status), 130);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(fs::is_empty(out.parent_path())) << "the temporary file was left";
}
