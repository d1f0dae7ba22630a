// Writes the seed corpora of the fuzz targets (fuzz/corpus/<target>/), small valid inputs the
// fuzzer mutates. Deterministic; the committed corpora were made with
//   build-fuzz/fuzz/stamo_fuzz_seeds fuzz/corpus .
// Usage: stamo_fuzz_seeds CORPUS_DIR SOURCE_DIR
#include <zlib.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "cdr.h"
#include "codec.h"
#include "stamo/data/dataset.h"

namespace fs = std::filesystem;
using stamo::service::ImageData;
using stamo::service::PlanRequestData;

namespace {

std::vector<uint8_t> read_bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + p.string());
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

void write_bytes(const fs::path& p, const std::vector<uint8_t>& b) {
  fs::create_directories(p.parent_path());
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  if (!f) throw std::runtime_error("cannot write " + p.string());
  std::printf("%s (%zu bytes)\n", p.string().c_str(), b.size());
}

void write_text(const fs::path& p, const std::string& s) { write_bytes(p, std::vector<uint8_t>(s.begin(), s.end())); }

void request_seed(const fs::path& p, const PlanRequestData& r, uint64_t guid, int64_t seq) {
  stamo_msg_PlanRequest m{};
  stamo::service::detail::request_to_msg(r, guid, seq, m);
  write_bytes(p, stamo::fuzz::write_cdr(m));
}

cv::Mat small_rgb(int w, int h) {
  cv::Mat m(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) m.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(x * 30), static_cast<uint8_t>(y * 30), 90);
  return m;
}

std::vector<uint8_t> encode(const std::string& ext, const cv::Mat& bgr, std::vector<int> params = {}) {
  std::vector<uint8_t> out;
  if (!cv::imencode(ext, bgr, out, params)) throw std::runtime_error("imencode " + ext);
  return out;
}

/// A PNG that is only a signature, an IHDR of side x side 1-bit grey, and IEND: a bomb's header.
std::vector<uint8_t> png_header_only(uint32_t side) {
  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R'};
  for (uint32_t v : {side, side})
    for (int s = 24; s >= 0; s -= 8) png.push_back(static_cast<uint8_t>(v >> s));
  png.insert(png.end(), {1, 0, 0, 0, 0});  // bit depth 1, grey, deflate, filter 0, no interlace
  const uint32_t crc = static_cast<uint32_t>(crc32(0, png.data() + 12, 17));
  for (int s = 24; s >= 0; s -= 8) png.push_back(static_cast<uint8_t>(crc >> s));
  png.insert(png.end(), {0, 0, 0, 0, 'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82});
  return png;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: stamo_fuzz_seeds CORPUS_DIR SOURCE_DIR\n");
    return 2;
  }
  try {
    const fs::path out = argv[1], src = argv[2];
    const auto start = read_bytes(src / "examples/data/reach_start.png");
    const auto goal = read_bytes(src / "examples/data/reach_goal.png");

    // request: CDR samples of the request kinds a client sends.
    PlanRequestData r;
    r.model = "reach";
    r.start = ImageData::encoded(start);
    r.goal = ImageData::encoded(goal);
    request_seed(out / "request/png_images.cdr", r, 0x1234567890abcdefULL, 1);
    PlanRequestData raw;
    raw.model = "test";
    raw.start = ImageData::raw(small_rgb(4, 3));
    raw.goal = ImageData::raw(small_rgb(4, 3));
    raw.options.path_planner = PathPlanner::kRrtConnect;
    raw.options.search = PlanSearch::kCem;
    raw.options.head = "mlp";
    raw.options.deadline_ms = 250;
    raw.options.max_waypoints = 8;
    raw.options.min_waypoints = 2;
    request_seed(out / "request/raw_images.cdr", raw, 42, 7);
    PlanRequestData lat;
    lat.model = "reach";
    stamo::MatrixRowF a = stamo::MatrixRowF::Constant(2, 4, 0.25f), b = stamo::MatrixRowF::Constant(2, 4, -1.5f);
    lat.start_latent = stamo::LatentState(a);
    lat.goal_latent = stamo::LatentState(b);
    lat.return_waypoints = false;
    request_seed(out / "request/latents.cdr", lat, 9, 1000000);

    // image: PNG and JPEG files as clients send them, and a bomb's header.
    write_bytes(out / "image/reach_start.png", start);
    const cv::Mat bgr = cv::imdecode(start, cv::IMREAD_COLOR);
    write_bytes(out / "image/reach_start.jpg", encode(".jpg", bgr, {cv::IMWRITE_JPEG_QUALITY, 60}));
    write_bytes(out / "image/progressive.jpg",
                encode(".jpg", small_rgb(16, 8), {cv::IMWRITE_JPEG_PROGRESSIVE, 1, cv::IMWRITE_JPEG_QUALITY, 50}));
    cv::Mat grey;
    cv::cvtColor(small_rgb(5, 7), grey, cv::COLOR_BGR2GRAY);
    write_bytes(out / "image/grey_5x7.png", encode(".png", grey));
    write_bytes(out / "image/bomb_header_30000.png", png_header_only(30000));

    // manifest: the shipped bundles' manifests.
    for (const char* env : {"reach", "push_cube", "wall", "point_maze"}) {
      const fs::path m = src / "models" / env / "manifest.json";
      if (fs::exists(m)) write_bytes(out / "manifest" / (std::string(env) + ".json"), read_bytes(m));
    }

    // sidecar: a TorchScript encoder's sidecar, with and without dense features.
    write_text(out / "sidecar/plain.json",
               "{\"width\": 64, \"height\": 64, \"channel_order\": \"rgb\", \"scale\": 0.00392156862745098,\n"
               " \"mean\": [0.5, 0.5, 0.5], \"std\": [0.25, 0.25, 0.25], \"output_shape\": [1, 2, 16]}\n");
    write_text(out / "sidecar/dense.json",
               "{\"width\": 224, \"height\": 224, \"channel_order\": \"bgr\", \"mean\": [0.485, 0.456, 0.406],\n"
               " \"std\": [0.229, 0.224, 0.225], \"output_shape\": [1, 2, 1024],\n"
               " \"dense_method\": \"dense_features\", \"dense_shape\": [1, 256, 384]}\n");

    // hdf5_bytes: a two-episode dataset as `stamo collect` writes it, 4x4 images.
    const fs::path h5 = out / "hdf5_bytes/tiny.hdf5";
    fs::create_directories(h5.parent_path());
    fs::remove(h5);
    stamo::data::DatasetMeta meta;
    meta.env = "reach";
    meta.action_meaning = {"dx", "dy"};
    meta.state_names = {"x", "y"};
    meta.action_low = Eigen::VectorXf::Constant(2, -1.f);
    meta.action_high = Eigen::VectorXf::Constant(2, 1.f);
    meta.control_hz = 10;
    meta.width = 4;
    meta.height = 4;
    meta.policy = "seed";
    meta.seed = 1;
    {
      stamo::data::DatasetWriter w(h5, meta);
      for (int e = 0; e < 2; ++e) {
        stamo::data::Episode ep;
        const int T = 3;
        ep.actions = stamo::MatrixRowF::Constant(T, 2, 0.1f * static_cast<float>(e + 1));
        ep.states = stamo::MatrixRowF::Constant(T, 2, 0.5f);
        for (int t = 0; t < T; ++t) ep.images.push_back(small_rgb(4, 4));
        ep.goal = Eigen::VectorXf::Constant(2, 0.3f);
        ep.success = e == 0;
        ep.seed = static_cast<uint64_t>(e + 1);
        w.append(ep);
      }
      w.finish(2);
    }
    std::printf("%s (%ju bytes)\n", h5.string().c_str(), static_cast<uintmax_t>(fs::file_size(h5)));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stamo_fuzz_seeds: %s\n", e.what());
    return 1;
  }
}
