// Soak of the DDS planning service (issue 19, "Proof"): many requests from
// several client processes against one `stamo serve`, a fraction of them
// malformed in every way the issue lists, every reply accounted for.
//
//   service_soak --stamo build/src/cli/stamo --models models --model reach
//                --requests 10000 --clients 8 --malformed 0.05    (one command line)
//
// The parent spawns `stamo serve --models DIR --workers W --domain D` (or
// attaches to a running service with --attach-pid) and C client processes
// (this program again, --role client). Each client is a hostile but careful
// peer written on the raw DDS API (not PlanClient, which refuses some of these
// requests): it sends one request at a time, waits for its reply, and re-sends
// an unanswered request only after --resend-ms (the service answers a repeated
// header once; replies to a re-sent header may come twice and are reported).
// Malformed kinds (each with the reply it must get: INVALID_REQUEST, a message
// naming the problem, at most 1024 bytes, no raw control characters):
//   png_bomb        a 30000x30000 1-bit PNG of ~110 KB (made here with zlib)
//   truncated_image the first half of a valid PNG
//   wrong_size      a valid 32x48 PNG for a 64x64 model
//   nan_latent      latents of the model's shape with NaN values
//   far_latent      latents 1e6 apart
//   huge_waypoints  max_waypoints = 100000
//   reused_header   a (guid, seq) already answered, other content
//   unknown_model   a model the service does not serve
//   long_string     a 1 MB model name (with control characters in front)
// Checks: every request answered exactly once (none lost, none duplicated),
// every good request OK, every malformed one INVALID with its message, the
// service's VmRSS grows less than --max-growth from the first thousand replies
// (or the first tenth of a shorter run) to the last, and the service exits 0
// on SIGTERM. Prints p50/p99 of the good requests' round trips and one final
// line "soak: PASS ..." or "soak: FAIL ..."; exit 0 only on PASS.
// DDS: loopback only, domain --domain (default 113); run it inside `unshare -n`
// when other DDS programs share the machine.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "codec.h"  // src/service: PlanRequestData -> the generated C type
#include "stamo/service/dds.h"
#include "stamo/service/messages.h"
#include "stamo/common/timing.h"

#include "../unit/service/test_dds_env.h"

namespace stamo::service::soak {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// ------------------------------------------------------------------ kinds

enum class Kind {
  kGood,
  kPngBomb,
  kTruncatedImage,
  kWrongSize,
  kNanLatent,
  kFarLatent,
  kHugeWaypoints,
  kReusedHeader,
  kUnknownModel,
  kLongString,
};
constexpr int kNumKinds = 10;
constexpr std::array<const char*, kNumKinds> kKindNames = {
    "good",          "png_bomb",       "truncated_image", "wrong_size",    "nan_latent",
    "far_latent",    "huge_waypoints", "reused_header",   "unknown_model", "long_string"};
/// Words one of which the INVALID message of each malformed kind must contain (case-insensitive).
const std::array<std::vector<std::string>, kNumKinds> kExpectWords = {{
    {},
    {"30000"},
    {"image"},
    {"32x48"},
    {"nan"},
    {"latent"},
    {"waypoint"},
    {"header", "content", "reused", "digest"},
    {"unknown model"},
    {"model"},
}};
constexpr size_t kMaxMessageBytes = 1024;

const char* kind_name(Kind k) { return kKindNames[static_cast<int>(k)]; }
Kind kind_from_name(const std::string& s) {
  for (int i = 0; i < kNumKinds; ++i)
    if (s == kKindNames[i]) return static_cast<Kind>(i);
  throw std::invalid_argument("unknown request kind '" + s + "'");
}

// ------------------------------------------------------------------ inputs

std::vector<uint8_t> read_file(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw std::invalid_argument("cannot read '" + p.string() + "'");
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

void write_file(const fs::path& p, const std::vector<uint8_t>& bytes) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!f) throw std::runtime_error("cannot write '" + p.string() + "'");
}

void put_be32(std::vector<uint8_t>& v, uint32_t x) {
  for (int s = 24; s >= 0; s -= 8) v.push_back(static_cast<uint8_t>(x >> s));
}

void png_chunk(std::vector<uint8_t>& png, const char type[4], const std::vector<uint8_t>& data) {
  put_be32(png, static_cast<uint32_t>(data.size()));
  const size_t at = png.size();
  png.insert(png.end(), type, type + 4);
  png.insert(png.end(), data.begin(), data.end());
  const uint32_t crc = static_cast<uint32_t>(
      crc32(0, png.data() + at, static_cast<uInt>(png.size() - at)));
  put_be32(png, crc);
}

/// A valid side x side 1-bit greyscale PNG, every pixel black: a few hundred
/// bytes of header and ~side^2/8/1000 bytes of deflate (~110 KB for 30000).
std::vector<uint8_t> png_bomb(uint32_t side) {
  const size_t row = 1 + (side + 7) / 8;  // filter byte + packed pixels, all zero
  z_stream z{};
  if (deflateInit(&z, 9) != Z_OK) throw std::runtime_error("deflateInit failed");
  std::vector<uint8_t> zeros(row * 256, 0), idat, buf(1 << 16);
  size_t rows_left = side;
  int flush = Z_NO_FLUSH;
  do {
    const size_t n = std::min<size_t>(rows_left, 256);
    rows_left -= n;
    flush = rows_left == 0 ? Z_FINISH : Z_NO_FLUSH;
    z.next_in = zeros.data();
    z.avail_in = static_cast<uInt>(n * row);
    do {
      z.next_out = buf.data();
      z.avail_out = static_cast<uInt>(buf.size());
      deflate(&z, flush);
      idat.insert(idat.end(), buf.data(), buf.data() + (buf.size() - z.avail_out));
    } while (z.avail_out == 0);
  } while (flush != Z_FINISH);
  deflateEnd(&z);
  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::vector<uint8_t> ihdr;
  put_be32(ihdr, side);
  put_be32(ihdr, side);
  ihdr.insert(ihdr.end(), {1, 0, 0, 0, 0});  // bit depth 1, greyscale, deflate, filter 0, no interlace
  png_chunk(png, "IHDR", ihdr);
  png_chunk(png, "IDAT", idat);
  png_chunk(png, "IEND", {});
  return png;
}

/// Everything a client sends, prepared once per process.
struct Inputs {
  std::string model;
  int width = 64, height = 64, tokens = 2, dim = 32;
  ImageData start, goal, bomb, truncated, wrong_size;
};

Inputs load_inputs(const std::string& model, const fs::path& models_dir, const fs::path& images_dir,
                   const fs::path& bomb_file) {
  Inputs in;
  in.model = model;
  const fs::path manifest = models_dir / model / "manifest.json";
  std::ifstream mf(manifest);
  if (!mf) throw std::invalid_argument("cannot read '" + manifest.string() + "'");
  const nlohmann::json j = nlohmann::json::parse(mf);
  in.width = j.at("image").at("width").get<int>();
  in.height = j.at("image").at("height").get<int>();
  in.tokens = j.at("encoder").at("tokens").get<int>();
  in.dim = j.at("encoder").at("dim").get<int>();
  in.start = ImageData::from_file((images_dir / (model + "_start.png")).string());
  in.goal = ImageData::from_file((images_dir / (model + "_goal.png")).string());
  if (!bomb_file.empty()) in.bomb = ImageData::encoded(read_file(bomb_file));
  std::vector<uint8_t> half(in.goal.bytes.begin(), in.goal.bytes.begin() + in.goal.bytes.size() / 2);
  in.truncated = ImageData::encoded(std::move(half));
  cv::Mat bgr = cv::imread((images_dir / (model + "_start.png")).string(), cv::IMREAD_COLOR);
  if (bgr.empty()) throw std::invalid_argument("cannot decode " + model + "_start.png");
  cv::Mat small, rgb;
  cv::resize(bgr, small, cv::Size(32, 48), 0, 0, cv::INTER_AREA);
  cv::cvtColor(small, rgb, cv::COLOR_BGR2RGB);
  in.wrong_size = ImageData::png(rgb);
  return in;
}

LatentState filled(int tokens, int dim, float v) {
  MatrixRowF m = MatrixRowF::Constant(tokens, dim, v);
  return LatentState(std::move(m));
}

/// The request of one kind (reused_header: the other content; its header is set by the caller).
PlanRequestData make_request(Kind k, const Inputs& in, uint64_t seed, bool swap) {
  PlanRequestData r;
  r.model = in.model;
  r.options.seed = seed;
  r.start = swap ? in.goal : in.start;
  r.goal = swap ? in.start : in.goal;
  switch (k) {
    case Kind::kGood: break;
    case Kind::kPngBomb: r.start = in.bomb; break;
    case Kind::kTruncatedImage: r.goal = in.truncated; break;
    case Kind::kWrongSize: r.start = in.wrong_size; break;
    case Kind::kNanLatent:
    case Kind::kFarLatent: {
      r.start = ImageData{};
      r.goal = ImageData{};
      r.start_latent = filled(in.tokens, in.dim, 0.f);
      r.goal_latent = filled(in.tokens, in.dim, 1e6f);
      if (k == Kind::kNanLatent) {
        r.goal_latent = filled(in.tokens, in.dim, 0.5f);
        r.goal_latent.matrix()(0, 0) = std::numeric_limits<float>::quiet_NaN();
      }
      break;
    }
    case Kind::kHugeWaypoints: r.options.max_waypoints = 100000; break;
    case Kind::kReusedHeader: r.options.seed = seed + 7777; break;  // with swap: other images
    case Kind::kUnknownModel: r.model = "no_such_model"; break;
    case Kind::kLongString: r.model = "\n\x1b[31m" + std::string(1 << 20, 'x'); break;
  }
  return r;
}

/// "" if the reply is what kind `k` must get, else why not.
std::string judge(Kind k, const PlanReplyData& d) {
  if (k == Kind::kGood) {
    if (d.status != ReplyStatus::kOk) return std::string("good request got ") + to_string(d.status) + ": " + d.message.substr(0, 200);
    if (d.result.actions.rows() == 0) return "good request got OK without actions";
    return "";
  }
  if (d.status != ReplyStatus::kInvalidRequest)
    return std::string("got ") + to_string(d.status) + " instead of invalid_request";
  if (d.message.empty()) return "invalid_request without a message";
  if (d.message.size() > kMaxMessageBytes)
    return "message of " + std::to_string(d.message.size()) + " bytes (limit " + std::to_string(kMaxMessageBytes) + ")";
  for (unsigned char c : d.message)
    if (c < 0x20 || c == 0x7f) return "message contains raw control character " + std::to_string(c);
  std::string lower = d.message;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  for (const std::string& w : kExpectWords[static_cast<int>(k)])
    if (lower.find(w) != std::string::npos) return "";
  std::string words;
  for (const std::string& w : kExpectWords[static_cast<int>(k)]) words += (words.empty() ? "'" : " / '") + w + "'";
  return "message names none of " + words + ": " + d.message.substr(0, 200);
}

/// Escapes a text for one line of the parent protocol (no spaces, no control characters).
std::string one_token(const std::string& s, size_t max = 300) {
  std::string out;
  for (unsigned char c : s.substr(0, max)) {
    if (c <= 0x20 || c == 0x7f || c == '%') {
      char b[4];
      std::snprintf(b, sizeof b, "%%%02x", c);
      out += b;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out.empty() ? "-" : out;
}

// ------------------------------------------------------------------ client

struct ClientArgs {
  int index = 0;
  int count = 0;
  int clients = 1;
  double malformed = 0.05;
  std::vector<Kind> kinds;
  int domain = 113;
  uint64_t seed = 1;
  int resend_ms = 2000;
  int reply_timeout_ms = 60000;
  int match_timeout_ms = 60000;
  std::string service_id = "soak";  ///< the service addressed (its request partition)
};

/// The kind of each of a client's requests: round(count * fraction) malformed at seeded
/// positions (never the first two), kinds in rotation across all clients.
std::vector<Kind> schedule(const ClientArgs& a) {
  std::vector<Kind> s(static_cast<size_t>(a.count), Kind::kGood);
  if (a.kinds.empty() || a.count < 3) return s;
  const int n_bad = std::min(a.count - 2, static_cast<int>(std::lround(a.count * a.malformed)));
  std::vector<int> pos(static_cast<size_t>(a.count - 2));
  for (size_t i = 0; i < pos.size(); ++i) pos[i] = static_cast<int>(i) + 2;
  std::mt19937_64 rng(a.seed * 1000003ull + static_cast<uint64_t>(a.index));
  std::shuffle(pos.begin(), pos.end(), rng);
  std::sort(pos.begin(), pos.begin() + n_bad);
  for (int j = 0; j < n_bad; ++j) {
    const size_t g = static_cast<size_t>(a.index) + static_cast<size_t>(a.clients) * static_cast<size_t>(j);
    s[static_cast<size_t>(pos[static_cast<size_t>(j)])] = a.kinds[g % a.kinds.size()];
  }
  return s;
}

class RawClient {
 public:
  /// Requests in the request partition of the service `service_id` (a replica ignores requests
  /// in the default partition for models it does not serve: another replica may serve them); the
  /// reply reader in this guid's reply partition (docs/service.md: "what a client on any vendor
  /// must do").
  RawClient(int domain, uint64_t guid, const std::string& service_id) {
    participant_ = dds::make_participant(domain);
    req_topic_ = dds::make_topic(participant_, &stamo_msg_PlanRequest_desc, kRequestTopic);
    rep_topic_ = dds::make_topic(participant_, &stamo_msg_PlanReply_desc, kReplyTopic);
    dds::Qos q;
    q.reliable(std::chrono::milliseconds(2000)).keep_last(kHistoryDepth).volatile_durability();
    dds::Qos pq;
    pq.partition(request_partition(service_id));
    publisher_ = dds::make_publisher(participant_, pq);
    writer_ = dds::make_writer(publisher_, req_topic_, q);
    dds::Qos sq;
    sq.partition(reply_partition(guid));
    subscriber_ = dds::make_subscriber(participant_, sq);
    reader_ = dds::make_reader(subscriber_, rep_topic_, q);
    readcond_ = dds::Entity(dds_create_readcondition(reader_.get(), DDS_ANY_STATE), "dds_create_readcondition");
    waitset_ = std::make_unique<dds::WaitSet>(participant_);
    waitset_->attach(readcond_, 1);
  }
  bool wait_matched(std::chrono::milliseconds timeout) const {
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      if (dds::matched_readers(writer_) > 0 && dds::matched_writers(reader_) > 0) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }
  void write(const stamo_msg_PlanRequest& m) {
    const dds_return_t rc = dds_write(writer_.get(), &m);
    if (rc < 0) ++write_errors;
  }
  /// Replies for `guid` that arrive within `timeout`, in arrival order.
  std::vector<PlanReplyData> take(uint64_t guid, std::chrono::milliseconds timeout) {
    std::vector<PlanReplyData> out;
    constexpr int kMax = 16;
    void* samples[kMax];
    dds_sample_info_t infos[kMax];
    auto drain = [&] {
      for (;;) {
        std::fill(std::begin(samples), std::end(samples), nullptr);
        const int n = dds_take(reader_.get(), samples, infos, kMax, kMax);
        if (n <= 0) return;
        for (int i = 0; i < n; ++i) {
          if (!infos[i].valid_data) continue;
          const auto& m = *static_cast<const stamo_msg_PlanReply*>(samples[i]);
          if (m.header.guid == guid) out.push_back(detail::reply_from_msg(m));
          else ++foreign_replies;
        }
        dds_return_loan(reader_.get(), samples, n);
        if (n < kMax) return;
      }
    };
    drain();
    if (out.empty() && timeout.count() > 0) {
      waitset_->wait(timeout);
      drain();
    }
    return out;
  }
  uint64_t write_errors = 0;
  uint64_t foreign_replies = 0;  ///< other clients' replies this reader received (0: routing works)

 private:
  dds::Entity participant_, req_topic_, rep_topic_, publisher_, writer_, subscriber_, reader_, readcond_;
  std::unique_ptr<dds::WaitSet> waitset_;
};

/// One logical request of a client: its header, what was sent, what came back.
struct Sent {
  Kind kind = Kind::kGood;
  int64_t seq = 0;
  int sends = 0;
  bool answered = false;
};

// Protocol to the parent, one line each on stdout:
//   R <kind> <status> <round_trip_ms> <ok 0|1> <why-or-message>
//   D <sent> <answered> <lost> <duplicates> <resend_echoes> <resends> <foreign> <write_errors>
int run_client(const ClientArgs& a, const Inputs& in) {
  std::random_device rd;
  uint64_t guid = 0;
  while (guid == 0) guid = (static_cast<uint64_t>(rd()) << 32) ^ rd() ^ (static_cast<uint64_t>(a.index) << 56);
  RawClient client(a.domain, guid, a.service_id);
  if (!client.wait_matched(std::chrono::milliseconds(a.match_timeout_ms))) {
    std::fprintf(stderr, "soak client %d: no service matched on domain %d within %d ms\n", a.index, a.domain,
                 a.match_timeout_ms);
    return 3;
  }
  const std::vector<Kind> plan = schedule(a);
  std::vector<Sent> log;
  log.reserve(plan.size());
  std::map<int64_t, std::vector<size_t>> by_seq;  // seq -> indices in log (two for a reused header)
  uint64_t duplicates = 0, resend_echoes = 0, resends = 0, lost = 0;
  int64_t next_seq = 0;
  std::mt19937_64 rng(a.seed * 7919ull + static_cast<uint64_t>(a.index));
  // A reply that answers no outstanding request: an echo of a re-sent request, or a duplicate.
  auto extra = [&](int64_t s) {
    bool resent = false;
    if (auto it = by_seq.find(s); it != by_seq.end())
      for (size_t idx : it->second) resent = resent || log[idx].sends > 1;
    ++(resent ? resend_echoes : duplicates);
  };
  for (size_t i = 0; i < plan.size(); ++i) {
    const Kind k = plan[i];
    Sent s;
    s.kind = k;
    int64_t seq = ++next_seq;
    if (k == Kind::kReusedHeader) {
      // The latest good request that was answered and sent only once.
      int64_t reuse = 0;
      for (size_t j = log.size(); j-- > 0;) {
        if (log[j].kind == Kind::kGood && log[j].answered && log[j].sends == 1 && by_seq[log[j].seq].size() == 1) {
          reuse = log[j].seq;
          break;
        }
      }
      if (reuse != 0) {
        --next_seq;
        seq = reuse;
      }
    }
    s.seq = seq;
    const bool swap = (rng() & 1) != 0;
    const PlanRequestData req = make_request(k, in, static_cast<uint64_t>(seq), k == Kind::kReusedHeader ? !swap : swap);
    stamo_msg_PlanRequest msg;
    detail::request_to_msg(req, guid, seq, msg);
    log.push_back(s);
    by_seq[seq].push_back(log.size() - 1);
    const size_t cur = log.size() - 1;
    const auto t0 = Clock::now();
    client.write(msg);
    log[cur].sends = 1;
    auto next_resend = t0 + std::chrono::milliseconds(a.resend_ms);
    auto interval = std::chrono::milliseconds(a.resend_ms);
    const auto deadline = t0 + std::chrono::milliseconds(a.reply_timeout_ms);
    PlanReplyData answer;
    bool got = false;
    while (!got) {
      const auto now = Clock::now();
      if (now >= deadline) break;
      const auto wake = std::min(next_resend, deadline);
      auto replies = client.take(guid, std::chrono::duration_cast<std::chrono::milliseconds>(wake - now) +
                                           std::chrono::milliseconds(1));
      for (auto& d : replies) {
        if (!got && d.seq == seq) {
          got = true;
          answer = std::move(d);
          log[cur].answered = true;
        } else {
          extra(d.seq);
        }
      }
      if (!got && Clock::now() >= next_resend && Clock::now() < deadline) {
        client.write(msg);
        ++log[cur].sends;
        ++resends;
        interval *= 2;
        next_resend = Clock::now() + interval;
      }
    }
    const double rt = ms_since(t0);
    if (!got) {
      ++lost;
      std::printf("R %s lost %.3f 0 no_reply_within_%d_ms\n", kind_name(k), rt, a.reply_timeout_ms);
    } else {
      const std::string why = judge(k, answer);
      std::printf("R %s %s %.3f %d %s\n", kind_name(k), to_string(answer.status), rt, why.empty() ? 1 : 0,
                  one_token(why.empty() ? answer.message : why).c_str());
    }
    std::fflush(stdout);
  }
  // Late replies (echoes of re-sends, duplicates) for a short while after the last request.
  const auto grace_end = Clock::now() + std::chrono::milliseconds(500);
  while (Clock::now() < grace_end) {
    for (auto& d : client.take(guid, std::chrono::milliseconds(100))) extra(d.seq);
  }
  uint64_t answered = 0;
  for (const Sent& s : log) answered += s.answered ? 1 : 0;
  std::printf("D %zu %llu %llu %llu %llu %llu %llu %llu\n", log.size(), static_cast<unsigned long long>(answered),
              static_cast<unsigned long long>(lost), static_cast<unsigned long long>(duplicates),
              static_cast<unsigned long long>(resend_echoes), static_cast<unsigned long long>(resends),
              static_cast<unsigned long long>(client.foreign_replies),
              static_cast<unsigned long long>(client.write_errors));
  std::fflush(stdout);
  return 0;
}

// ------------------------------------------------------------------ parent

/// VmRSS of `pid` in KiB (0 if unreadable).
long vm_rss_kib(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return 0;
}

struct Child {
  pid_t pid = -1;
  int out_fd = -1;  ///< read end of its stdout (clients), -1 for the server
  std::string buffer;
  bool done = false;
  int exit_code = -1;
};

/// fork + execv with stdout to a pipe (if `pipe_out`) or `out_file`, stderr to `err_file`.
Child spawn(const std::vector<std::string>& argv, bool pipe_out, const fs::path& out_file, const fs::path& err_file,
            long rlimit_as_mb) {
  int fds[2] = {-1, -1};
  if (pipe_out && pipe(fds) != 0) throw std::runtime_error("pipe failed");
  Child c;
  c.pid = fork();
  if (c.pid < 0) throw std::runtime_error("fork failed");
  if (c.pid == 0) {
    if (pipe_out) {
      dup2(fds[1], 1);
      close(fds[0]);
      close(fds[1]);
    } else {
      const int out = open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (out >= 0) dup2(out, 1);
    }
    const int err = open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (err >= 0) dup2(err, 2);
    if (rlimit_as_mb > 0) {
      rlimit rl{};
      rl.rlim_cur = rl.rlim_max = static_cast<rlim_t>(rlimit_as_mb) << 20;
      setrlimit(RLIMIT_AS, &rl);
    }
    std::vector<char*> args;
    for (const auto& s : argv) args.push_back(const_cast<char*>(s.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  if (pipe_out) {
    close(fds[1]);
    c.out_fd = fds[0];
  }
  return c;
}

int wait_exit(pid_t pid, std::chrono::milliseconds timeout) {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return -1000;
}

struct KindStats {
  uint64_t sent = 0, passed = 0, failed = 0;
  std::vector<double> ms;  ///< round trips (answered requests)
  std::map<std::string, uint64_t> statuses;
  std::vector<std::string> first_failures;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t rank = static_cast<size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size())));
  return v[std::min(v.size() - 1, rank == 0 ? 0 : rank - 1)];
}

std::string unescape(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size()) {
      out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

struct ParentArgs {
  std::string stamo;
  std::string models = "models";
  std::string model = "reach";
  std::string images = "examples/data";
  std::string out = "soak-out";
  std::string kinds = "all";
  std::string json_out;
  int requests = 10000;
  int clients = 8;
  double malformed = 0.05;
  int workers = 2;
  int domain = 113;
  int attach_pid = 0;
  std::string service_id = "soak";
  uint64_t seed = 1;
  int resend_ms = 2000;
  int reply_timeout_ms = 60000;
  int baseline_after = -1;
  double max_growth = 0.10;
  long server_rlimit_mb = 0;
};

std::vector<Kind> parse_kinds(const std::string& list) {
  std::vector<Kind> out;
  if (list == "all") {
    for (int i = 1; i < kNumKinds; ++i) out.push_back(static_cast<Kind>(i));
    return out;
  }
  if (list == "none") return out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const Kind k = kind_from_name(item);
    if (k == Kind::kGood) throw std::invalid_argument("--kinds lists malformed kinds; 'good' is not one");
    out.push_back(k);
  }
  if (out.empty()) throw std::invalid_argument("--kinds is empty (use 'none' for no malformed requests)");
  return out;
}

int run_parent(const ParentArgs& a, const std::string& self) {
  if (a.requests < 1) throw std::invalid_argument("--requests must be >= 1, got " + std::to_string(a.requests));
  if (a.clients < 1 || a.clients > 20) throw std::invalid_argument("--clients must be in 1..20, got " + std::to_string(a.clients));
  if (!(a.malformed >= 0 && a.malformed <= 1)) throw std::invalid_argument("--malformed must be in [0, 1]");
  if (a.attach_pid == 0 && a.stamo.empty()) throw std::invalid_argument("give --stamo PATH (or --attach-pid PID)");
  const std::vector<Kind> kinds = parse_kinds(a.kinds);
  fs::create_directories(a.out);
  const fs::path out = fs::absolute(a.out);
  setenv("CYCLONEDDS_URI", stamo::service::testing::loopback_config().c_str(), 1);

  fs::path bomb_file;
  if (std::find(kinds.begin(), kinds.end(), Kind::kPngBomb) != kinds.end()) {
    bomb_file = out / "png_bomb_30000.png";
    const auto t0 = Clock::now();
    write_file(bomb_file, png_bomb(30000));
    std::fprintf(stderr, "[soak] PNG bomb 30000x30000, %ju bytes (%.0f ms to make)\n",
                 static_cast<uintmax_t>(fs::file_size(bomb_file)), ms_since(t0));
  }
  // Fail early on bad inputs, in the parent.
  (void)load_inputs(a.model, a.models, a.images, bomb_file);

  Child server;
  if (a.attach_pid > 0) {
    server.pid = a.attach_pid;
  } else {
    server = spawn({a.stamo, "serve", "--models", a.models, "--workers", std::to_string(a.workers), "--domain",
                    std::to_string(a.domain), "--service-id", a.service_id},
                   false, out / "server.out", out / "server.log", a.server_rlimit_mb);
  }
  const auto t_start = Clock::now();
  std::vector<Child> clients;
  for (int i = 0; i < a.clients; ++i) {
    const int count = a.requests / a.clients + (i < a.requests % a.clients ? 1 : 0);
    std::string kind_list;
    for (Kind k : kinds) kind_list += (kind_list.empty() ? "" : ",") + std::string(kind_name(k));
    if (kind_list.empty()) kind_list = "none";
    clients.push_back(spawn({self, "--role", "client", "--index", std::to_string(i), "--count", std::to_string(count),
                             "--clients", std::to_string(a.clients), "--malformed", std::to_string(a.malformed),
                             "--kinds", kind_list, "--domain", std::to_string(a.domain), "--service-id", a.service_id, "--seed",
                             std::to_string(a.seed), "--resend-ms", std::to_string(a.resend_ms),
                             "--reply-timeout-ms", std::to_string(a.reply_timeout_ms), "--models", a.models,
                             "--model", a.model, "--images", a.images, "--bomb", bomb_file.string()},
                            true, {}, out / ("client" + std::to_string(i) + ".log"), 0));
  }
  const int baseline_after = a.baseline_after >= 0 ? a.baseline_after : std::min(1000, a.requests / 10);
  std::array<KindStats, kNumKinds> stats;
  std::vector<double> good_ms;
  uint64_t replies = 0, lost = 0, dups = 0, echoes = 0, resends = 0, foreign = 0, write_errors = 0, sent = 0;
  long rss_baseline = 0, rss_max = 0;
  int clients_reported = 0;
  double first_reply_s = -1;
  std::vector<std::string> problems;
  auto sample_rss = [&] {
    const long r = vm_rss_kib(server.pid);
    rss_max = std::max(rss_max, r);
    return r;
  };
  if (baseline_after == 0) rss_baseline = sample_rss();
  size_t open = clients.size();
  while (open > 0) {
    std::vector<pollfd> pfds;
    std::vector<size_t> which;
    for (size_t i = 0; i < clients.size(); ++i) {
      if (clients[i].out_fd >= 0) {
        pfds.push_back({clients[i].out_fd, POLLIN, 0});
        which.push_back(i);
      }
    }
    if (poll(pfds.data(), pfds.size(), 1000) < 0) continue;
    if (a.attach_pid == 0 && server.pid > 0 && kill(server.pid, 0) == 0) {
      int st = 0;
      if (waitpid(server.pid, &st, WNOHANG) == server.pid) {
        problems.push_back("the service exited during the soak (" +
                           (WIFEXITED(st) ? "exit " + std::to_string(WEXITSTATUS(st))
                                          : "signal " + std::to_string(WTERMSIG(st))) +
                           "); see " + (out / "server.log").string());
        server.pid = -1;
      }
    }
    for (size_t p = 0; p < pfds.size(); ++p) {
      if (!(pfds[p].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      Child& c = clients[which[p]];
      char buf[65536];
      const ssize_t n = read(c.out_fd, buf, sizeof buf);
      if (n <= 0) {
        close(c.out_fd);
        c.out_fd = -1;
        --open;
        continue;
      }
      c.buffer.append(buf, static_cast<size_t>(n));
      size_t nl;
      while ((nl = c.buffer.find('\n')) != std::string::npos) {
        const std::string line = c.buffer.substr(0, nl);
        c.buffer.erase(0, nl + 1);
        std::istringstream ls(line);
        std::string tag;
        ls >> tag;
        if (tag == "R") {
          if (first_reply_s < 0) first_reply_s = ms_since(t_start) / 1000;
          std::string kind, status, text;
          double ms = 0;
          int ok = 0;
          ls >> kind >> status >> ms >> ok >> text;
          const Kind k = kind_from_name(kind);
          KindStats& ks = stats[static_cast<int>(k)];
          ++ks.sent;
          ++ks.statuses[status];
          if (status != "lost") {
            ++replies;
            ks.ms.push_back(ms);
          }
          if (ok) {
            ++ks.passed;
            if (k == Kind::kGood) good_ms.push_back(ms);
          } else {
            ++ks.failed;
            if (ks.first_failures.size() < 3) ks.first_failures.push_back(status + ": " + unescape(text));
          }
          uint64_t total = 0;
          for (const auto& s : stats) total += s.sent;
          if (static_cast<int>(total) == baseline_after && baseline_after > 0) rss_baseline = sample_rss();
          if (total % 250 == 0) sample_rss();
          if (total % 1000 == 0) {
            std::fprintf(stderr, "[soak] %ju/%d requests done, %.1f s, service VmRSS %.1f MiB\n",
                         static_cast<uintmax_t>(total), a.requests, ms_since(t_start) / 1000, vm_rss_kib(server.pid) / 1024.0);
          }
        } else if (tag == "D") {
          uint64_t s = 0, ans = 0, l = 0, d = 0, e = 0, r = 0, f = 0, w = 0;
          ls >> s >> ans >> l >> d >> e >> r >> f >> w;
          sent += s;
          lost += l;
          dups += d;
          echoes += e;
          resends += r;
          foreign += f;
          write_errors += w;
          ++clients_reported;
        }
      }
    }
  }
  const long rss_final = sample_rss();
  const double wall_s = ms_since(t_start) / 1000;
  for (Child& c : clients) {
    c.exit_code = wait_exit(c.pid, std::chrono::milliseconds(10000));
    if (c.exit_code != 0) problems.push_back("client pid " + std::to_string(c.pid) + " exited " + std::to_string(c.exit_code));
  }
  int server_exit = 0;
  double stop_ms = 0;
  if (a.attach_pid == 0 && server.pid > 0) {
    const auto t0 = Clock::now();
    kill(server.pid, SIGTERM);
    server_exit = wait_exit(server.pid, std::chrono::milliseconds(30000));
    stop_ms = ms_since(t0);
    if (server_exit == -1000) {
      kill(server.pid, SIGKILL);
      waitpid(server.pid, nullptr, 0);
    }
    if (server_exit != 0)
      problems.push_back("the service exited " + std::to_string(server_exit) + " after SIGTERM (0 expected; -1000: not within 30 s)");
  }

  // ------------------------------------------------------------ report
  uint64_t total = 0;
  std::printf("%-16s %7s %7s %7s %9s %9s  statuses\n", "kind", "sent", "pass", "fail", "p50 ms", "max ms");
  for (int i = 0; i < kNumKinds; ++i) {
    const KindStats& ks = stats[i];
    if (ks.sent == 0) continue;
    total += ks.sent;
    std::string st;
    for (const auto& [name, n] : ks.statuses) st += (st.empty() ? "" : ", ") + name + " " + std::to_string(n);
    std::printf("%-16s %7ju %7ju %7ju %9.2f %9.2f  %s\n", kKindNames[i], static_cast<uintmax_t>(ks.sent),
                static_cast<uintmax_t>(ks.passed), static_cast<uintmax_t>(ks.failed), percentile(ks.ms, 50),
                percentile(ks.ms, 100), st.c_str());
    for (const auto& f : ks.first_failures) std::printf("    e.g. %s\n", f.substr(0, 240).c_str());
    if (ks.failed > 0) problems.push_back(std::to_string(ks.failed) + " " + kKindNames[i] + " request(s) not answered as required");
  }
  for (Kind k : kinds) {
    if (a.malformed > 0 && stats[static_cast<int>(k)].sent == 0 && a.requests * a.malformed >= kinds.size())
      problems.push_back(std::string("no ") + kind_name(k) + " request was sent");
  }
  if (clients_reported != a.clients) problems.push_back(std::to_string(a.clients - clients_reported) + " client(s) did not report");
  if (total != static_cast<uint64_t>(a.requests))
    problems.push_back(std::to_string(total) + " requests accounted for, " + std::to_string(a.requests) + " expected");
  if (lost > 0) problems.push_back(std::to_string(lost) + " request(s) lost (no reply within " + std::to_string(a.reply_timeout_ms) + " ms)");
  if (dups > 0) problems.push_back(std::to_string(dups) + " duplicate or unexpected repl(ies)");
  if (foreign > 0) problems.push_back(std::to_string(foreign) + " repl(ies) reached a client that did not send the request");
  const double growth = rss_baseline > 0 ? static_cast<double>(rss_final - rss_baseline) / rss_baseline : 0;
  if (rss_baseline > 0 && growth >= a.max_growth) {
    char b[200];
    std::snprintf(b, sizeof b, "service VmRSS grew %.1f%% (%.1f -> %.1f MiB), limit %.0f%%", 100 * growth,
                  rss_baseline / 1024.0, rss_final / 1024.0, 100 * a.max_growth);
    problems.push_back(b);
  }
  const double p50 = percentile(good_ms, 50), p99 = percentile(good_ms, 99);
  std::printf("replies %ju of %d requests (lost %ju, duplicates %ju, re-send echoes %ju, re-sends %ju), %d clients, "
              "%.1f s (first reply after %.1f s)\n",
              static_cast<uintmax_t>(replies), a.requests, static_cast<uintmax_t>(lost), static_cast<uintmax_t>(dups),
              static_cast<uintmax_t>(echoes), static_cast<uintmax_t>(resends), a.clients, wall_s, first_reply_s);
  std::printf("client side: %ju requests sent, %ju other clients' replies seen, %ju write errors\n",
              static_cast<uintmax_t>(sent), static_cast<uintmax_t>(foreign), static_cast<uintmax_t>(write_errors));
  std::printf("good requests: %zu OK, round trip p50 %.2f ms, p99 %.2f ms\n", good_ms.size(), p50, p99);
  std::printf("service VmRSS: %.1f MiB after %d requests, %.1f MiB at the end (%+.1f%%), max %.1f MiB\n",
              rss_baseline / 1024.0, baseline_after, rss_final / 1024.0, 100 * growth, rss_max / 1024.0);
  if (a.attach_pid == 0) std::printf("service stopped by SIGTERM in %.0f ms, exit %d\n", stop_ms, server_exit);
  if (!a.json_out.empty()) {
    nlohmann::json j;
    j["requests"] = a.requests;
    j["clients"] = a.clients;
    j["malformed_fraction"] = a.malformed;
    j["replies"] = replies;
    j["lost"] = lost;
    j["duplicates"] = dups;
    j["resend_echoes"] = echoes;
    j["good_p50_ms"] = p50;
    j["good_p99_ms"] = p99;
    j["rss_baseline_kib"] = rss_baseline;
    j["rss_final_kib"] = rss_final;
    j["rss_growth"] = growth;
    j["wall_s"] = wall_s;
    j["problems"] = problems;
    for (int i = 0; i < kNumKinds; ++i) {
      if (stats[i].sent == 0) continue;
      j["kinds"][kKindNames[i]] = {{"sent", stats[i].sent}, {"passed", stats[i].passed}, {"failed", stats[i].failed},
                                   {"statuses", stats[i].statuses}};
    }
    std::ofstream(a.json_out) << j.dump(2) << "\n";
  }
  if (problems.empty()) {
    std::printf("soak: PASS %d requests, %d clients, %.0f%% malformed, all answered once as required; "
                "good p50 %.2f ms p99 %.2f ms; VmRSS %+.1f%%\n",
                a.requests, a.clients, 100 * a.malformed, p50, p99, 100 * growth);
    return 0;
  }
  std::printf("soak: FAIL");
  for (size_t i = 0; i < problems.size(); ++i) std::printf("%s %s", i ? ";" : "", problems[i].c_str());
  std::printf("\n");
  return 1;
}

}  // namespace
}  // namespace stamo::service::soak

int main(int argc, char** argv) {
  using namespace stamo::service::soak;
  CLI::App app{
      "Soak of the DDS planning service: N requests from C client processes against `stamo serve`, a fraction\n"
      "malformed (PNG bombs, truncated images, wrong sizes, NaN and far latents, huge waypoints, reused headers,\n"
      "unknown models, 1 MB strings); checks every reply, memory growth and SIGTERM; prints p50/p99."};
  ParentArgs p;
  std::string role = "parent", bomb;
  ClientArgs c;
  app.add_option("--stamo", p.stamo, "The stamo binary to run `stamo serve` with");
  app.add_option("--models", p.models, "Bundle directory served (default: models)");
  app.add_option("--model", p.model, "Bundle the requests name (default: reach)");
  app.add_option("--images", p.images, "Folder with MODEL_start.png / MODEL_goal.png (default: examples/data)");
  app.add_option("--requests", p.requests, "Requests in all (default 10000)");
  app.add_option("--clients", p.clients, "Client processes (default 8)");
  app.add_option("--malformed", p.malformed, "Fraction of malformed requests (default 0.05)");
  app.add_option("--kinds", p.kinds, "Malformed kinds to send, comma-separated, or all / none (default all)");
  app.add_option("--workers", p.workers, "`stamo serve --workers` (default 2)");
  app.add_option("--domain", p.domain, "DDS domain id (default 113)");
  app.add_option("--attach-pid", p.attach_pid, "Use the running service with this pid (on --domain) instead of starting one");
  app.add_option("--service-id", p.service_id,
                 "Service id of the started service (or of --attach-pid's), whose request partition the clients "
                 "write in (default soak)");
  app.add_option("--seed", p.seed, "Seed of the request schedule (default 1)");
  app.add_option("--resend-ms", p.resend_ms, "Re-send an unanswered request after this long, then doubling (default 2000)");
  app.add_option("--reply-timeout-ms", p.reply_timeout_ms, "A request without a reply after this long is lost (default 60000)");
  app.add_option("--baseline-after", p.baseline_after, "Memory baseline after this many requests (default min(1000, N/10))");
  app.add_option("--max-growth", p.max_growth, "Largest allowed VmRSS growth from the baseline (default 0.10)");
  app.add_option("--server-rlimit-mb", p.server_rlimit_mb, "RLIMIT_AS of the started service in MiB (0: none)");
  app.add_option("--out", p.out, "Folder for the service and client logs (default soak-out)");
  app.add_option("--json", p.json_out, "Also write the summary as JSON to this file");
  // Internal: the client processes.
  app.add_option("--role", role)->group("");
  app.add_option("--index", c.index)->group("");
  app.add_option("--count", c.count)->group("");
  app.add_option("--bomb", bomb)->group("");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    if (role == "client") {
      c.clients = p.clients;
      c.malformed = p.malformed;
      c.kinds = parse_kinds(p.kinds);
      c.domain = p.domain;
      c.seed = p.seed;
      c.resend_ms = p.resend_ms;
      c.reply_timeout_ms = p.reply_timeout_ms;
      c.service_id = p.service_id;
      setenv("CYCLONEDDS_URI", stamo::service::testing::loopback_config().c_str(), 1);
      const Inputs in = load_inputs(p.model, p.models, p.images, bomb);
      return run_client(c, in);
    }
    if (role != "parent") throw std::invalid_argument("--role must be parent or client");
    return run_parent(p, fs::canonical("/proc/self/exe").string());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "service_soak: %s\n", e.what());
    return 2;
  }
}
