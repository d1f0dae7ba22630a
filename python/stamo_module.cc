// The Python module `stamo` (docs/python.md): the in-process Planner over a model
// bundle and the DDS PlanClient, with numpy arrays in and out. Bad input raises
// ValueError (std::invalid_argument) or RuntimeError (other std::exception) with the
// C++ message; planning outcomes are PlanResult.status values, as in C++. The GIL is
// released while planning, so several Python threads can plan at once.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "stamo/latent/encoder.h"
#include "stamo/models/plan.h"
#include "stamo/planner/planner.h"
#include "stamo/service/messages.h"
#include "stamo/service/plan_client.h"

namespace py = pybind11;

namespace stamo {
namespace {

/// An H x W x 3 uint8 numpy array as an owned RGB CV_8UC3 image; throws
/// std::invalid_argument naming `what` and the array's dtype/shape otherwise.
cv::Mat image_from_numpy(const py::array& a, const char* what) {
  if (!a.dtype().is(py::dtype::of<uint8_t>())) {
    throw std::invalid_argument(std::string(what) + ": expected a uint8 array (H x W x 3 RGB), got dtype " +
                                std::string(py::str(a.dtype())));
  }
  if (a.ndim() != 3 || a.shape(2) != 3 || a.shape(0) < 1 || a.shape(1) < 1) {
    std::string shape;
    for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += (i ? " x " : "") + std::to_string(a.shape(i));
    throw std::invalid_argument(std::string(what) + ": expected an H x W x 3 RGB array, got shape (" + shape + ")");
  }
  if (a.shape(0) > 16384 || a.shape(1) > 16384) {
    throw std::invalid_argument(std::string(what) + ": image of " + std::to_string(a.shape(0)) + " x " +
                                std::to_string(a.shape(1)) + " pixels is larger than 16384 x 16384");
  }
  auto c = py::array_t<uint8_t, py::array::c_style>::ensure(a);
  if (!c) throw std::invalid_argument(std::string(what) + ": cannot read the array as contiguous uint8");
  cv::Mat m(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC3);
  std::memcpy(m.data, c.data(), m.total() * m.elemSize());
  return m;
}

/// A T x D float array as a LatentState.
LatentState latent_from_numpy(const py::array& a, const char* what) {
  auto c = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!c || c.ndim() != 2 || c.shape(0) < 1 || c.shape(1) < 1) {
    throw std::invalid_argument(std::string(what) + ": expected a 2-d (tokens x dim) float array");
  }
  MatrixRowF m(c.shape(0), c.shape(1));
  std::memcpy(m.data(), c.data(), sizeof(float) * static_cast<size_t>(m.size()));
  return LatentState(std::move(m));
}

py::array_t<float> latent_to_numpy(const LatentState& z) {
  py::array_t<float> out({z.tokens(), z.dim()});
  if (z.size() > 0) std::memcpy(out.mutable_data(), z.matrix().data(), sizeof(float) * static_cast<size_t>(z.size()));
  return out;
}

/// (K+1) x T x D; (0 x 0 x 0) when there are none.
py::array_t<float> waypoints_to_numpy(const std::vector<LatentState>& w) {
  const py::ssize_t n = static_cast<py::ssize_t>(w.size());
  const py::ssize_t t = n ? w[0].tokens() : 0, d = n ? w[0].dim() : 0;
  py::array_t<float> out({n, t, d});
  float* p = out.mutable_data();
  for (const auto& z : w) {
    if (z.tokens() != t || z.dim() != d) throw std::runtime_error("waypoints of different shapes");
    std::memcpy(p, z.matrix().data(), sizeof(float) * static_cast<size_t>(z.size()));
    p += z.size();
  }
  return out;
}

/// Rows x cols float64 copy of the actions.
py::array_t<double> actions_to_numpy(const Eigen::MatrixXd& a) {
  py::array_t<double> out({static_cast<py::ssize_t>(a.rows()), static_cast<py::ssize_t>(a.cols())});
  auto m = out.mutable_unchecked<2>();
  for (Eigen::Index r = 0; r < a.rows(); ++r)
    for (Eigen::Index c = 0; c < a.cols(); ++c) m(r, c) = a(r, c);
  return out;
}

py::array_t<double> vector_to_numpy(const Eigen::VectorXd& v) {
  py::array_t<double> out(static_cast<py::ssize_t>(v.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) out.mutable_at(i) = v[i];
  return out;
}

py::dict timings_to_dict(const PlanTimings& t) {
  py::dict d;
  d["encode_ms"] = t.encode_ms;
  d["path_ms"] = t.path_ms;
  d["head_ms"] = t.head_ms;
  d["refine_ms"] = t.refine_ms;
  d["search_ms"] = t.search_ms;
  d["total_ms"] = t.total_ms;
  return d;
}

/// The PlanOptions keyword arguments every plan() takes (defaults from PlanOptions; path_planner and
/// search by name, search "" = the bundle's default). Throws std::invalid_argument (ValueError) for
/// an unknown name, with parse_path_planner's / parse_plan_search's message.
PlanOptions make_options(bool refine, const std::string& head, const std::string& path_planner,
                         const std::string& search, int max_waypoints, int min_waypoints, double deadline_ms,
                         unsigned long long seed) {
  PlanOptions o;
  o.refine = refine;
  o.head = head;
  o.path_planner = parse_path_planner(path_planner);
  if (!search.empty()) o.search = parse_plan_search(search);
  o.max_waypoints = max_waypoints;
  o.min_waypoints = min_waypoints;
  o.deadline_ms = deadline_ms;
  o.seed = seed;
  return o;
}

/// An in-process plan() whose option names do not parse: the kInvalidInput result the planner gives
/// for refused options (the parse message), not an exception.
PlanResult refused_options(const Planner& p, const std::invalid_argument& e) {
  PlanResult r;
  r.status = PlanStatus::kInvalidInput;
  r.chunk = p.chunk();
  r.message = e.what();
  return r;
}

/// `plan(options)` without the GIL for the keyword arguments of an in-process plan(), or
/// refused_options when a name does not parse.
template <class Plan>
PlanResult plan_with_options(const Planner& p, bool refine, const std::string& head, const std::string& path_planner,
                             const std::string& search, int max_waypoints, int min_waypoints, double deadline_ms,
                             unsigned long long seed, Plan&& plan) {
  PlanOptions o;
  try {
    o = make_options(refine, head, path_planner, search, max_waypoints, min_waypoints, deadline_ms, seed);
  } catch (const std::invalid_argument& e) {
    return refused_options(p, e);
  }
  py::gil_scoped_release nogil;
  return plan(o);
}

#define STAMO_PLAN_OPTION_ARGS                                                                      \
  py::kw_only(), py::arg("refine") = PlanOptions{}.refine, py::arg("head") = PlanOptions{}.head,   \
      py::arg("path_planner") = std::string(to_string(kDefaultPathPlanner)), py::arg("search") = std::string(), \
      py::arg("max_waypoints") = PlanOptions{}.max_waypoints,                                       \
      py::arg("min_waypoints") = PlanOptions{}.min_waypoints,                                       \
      py::arg("deadline_ms") = PlanOptions{}.deadline_ms, py::arg("seed") = PlanOptions{}.seed

/// The wire image for a client request: a numpy array (raw RGB8) or bytes (PNG/JPEG).
service::ImageData wire_image(const py::object& o, const char* what) {
  if (py::isinstance<py::bytes>(o)) {
    std::string s = o.cast<std::string>();
    return service::ImageData::encoded(std::vector<uint8_t>(s.begin(), s.end()));
  }
  if (py::isinstance<py::array>(o)) return service::ImageData::raw(image_from_numpy(o.cast<py::array>(), what));
  throw std::invalid_argument(std::string(what) + ": expected an H x W x 3 uint8 numpy array or PNG/JPEG bytes, got " +
                              std::string(py::str(py::type::of(o).attr("__name__"))));
}

}  // namespace
}  // namespace stamo

PYBIND11_MODULE(stamo, m) {
  using namespace stamo;
  m.doc() = "StaMo planner: plan robot actions from a start and a goal image (docs/python.md).";

  py::class_<PlanResult>(m, "PlanResult", "The result of one planning call (a value with a status).")
      .def_property_readonly("status", [](const PlanResult& r) { return std::string(to_string(r.status)); },
                             "'ok', 'invalid_input', 'no_path' or 'deadline_exceeded'")
      .def_property_readonly("ok", [](const PlanResult& r) { return r.status == PlanStatus::kOk; })
      .def_readonly("message", &PlanResult::message)
      .def_property_readonly("actions", [](const PlanResult& r) { return actions_to_numpy(r.actions); },
                             "(K*k) x action_dim float64 array, one row per environment step")
      .def_readonly("chunk", &PlanResult::chunk, "k: actions per waypoint segment")
      .def_property_readonly("waypoints", [](const PlanResult& r) { return waypoints_to_numpy(r.waypoints); },
                             "(K+1) x tokens x dim float32 array of latent waypoints, start and goal included")
      .def_property_readonly("mode", [](const PlanResult& r) { return std::string(to_string(r.mode)); })
      .def_readonly("confidence", &PlanResult::confidence, "in [0, 1]")
      .def_property_readonly("timings", [](const PlanResult& r) { return timings_to_dict(r.timings); },
                             "dict of encode_ms, path_ms, head_ms, refine_ms, search_ms, total_ms")
      .def("__bool__", [](const PlanResult& r) { return r.status == PlanStatus::kOk; })
      .def("__repr__", [](const PlanResult& r) {
        return "<stamo.PlanResult status=" + std::string(to_string(r.status)) + " steps=" +
               std::to_string(r.actions.rows()) + " confidence=" + std::to_string(r.confidence) + ">";
      });

  py::class_<Planner, std::shared_ptr<Planner>>(m, "Planner", "A model bundle loaded for in-process planning.")
      .def(py::init([](const std::string& bundle_dir) {
             py::gil_scoped_release nogil;
             return std::shared_ptr<Planner>(Planner::load(bundle_dir));
           }),
           py::arg("bundle_dir"), "Loads a bundle directory; ValueError/RuntimeError with the reason if it cannot.")
      .def(
          "plan",
          [](const Planner& p, const py::array& start, const py::array& goal, bool refine, const std::string& head,
             const std::string& path_planner, const std::string& search, int max_waypoints, int min_waypoints,
             double deadline_ms, unsigned long long seed) {
            cv::Mat s = image_from_numpy(start, "start"), g = image_from_numpy(goal, "goal");
            return plan_with_options(p, refine, head, path_planner, search, max_waypoints, min_waypoints, deadline_ms,
                                     seed, [&](const PlanOptions& o) { return p.plan(s, g, o); });
          },
          py::arg("start"), py::arg("goal"), STAMO_PLAN_OPTION_ARGS,
          "Plans from two H x W x 3 uint8 RGB images; returns a PlanResult.")
      .def(
          "plan_latent",
          [](const Planner& p, const py::array& z0, const py::array& zg, bool refine, const std::string& head,
             const std::string& path_planner, const std::string& search, int max_waypoints, int min_waypoints,
             double deadline_ms, unsigned long long seed) {
            LatentState a = latent_from_numpy(z0, "z0"), b = latent_from_numpy(zg, "zg");
            return plan_with_options(p, refine, head, path_planner, search, max_waypoints, min_waypoints, deadline_ms,
                                     seed, [&](const PlanOptions& o) { return p.plan_latent(a, b, o); });
          },
          py::arg("z0"), py::arg("zg"), STAMO_PLAN_OPTION_ARGS,
          "Plans between two tokens x dim latents; returns a PlanResult.")
      .def(
          "encode",
          [](const Planner& p, const py::array& image) {
            cv::Mat im = image_from_numpy(image, "image");
            LatentState z;
            {
              py::gil_scoped_release nogil;
              z = p.encoder()->encode(im);
            }
            return latent_to_numpy(z);
          },
          py::arg("image"), "The bundle encoder's tokens x dim float32 latent of an RGB image.")
      .def_property_readonly("chunk", &Planner::chunk)
      .def_property_readonly("action_dim", &Planner::action_dim)
      .def_property_readonly("tokens", &Planner::tokens)
      .def_property_readonly("dim", &Planner::dim)
      .def_property_readonly("heads", &Planner::heads)
      .def_property_readonly("default_head", &Planner::default_head)
      .def_property_readonly("image_size",
                             [](const Planner& p) {
                               auto i = p.encoder()->info();
                               return py::make_tuple(i.height, i.width);
                             },
                             "(height, width) the encoder takes; other sizes are resized")
      .def_property_readonly("action_low", [](const Planner& p) { return vector_to_numpy(p.action_low()); })
      .def_property_readonly("action_high", [](const Planner& p) { return vector_to_numpy(p.action_high()); })
      .def_property_readonly("bundle_dir", [](const Planner& p) { return p.bundle_dir().string(); });

  py::class_<service::PlanReplyData>(m, "PlanReply", "A reply of the DDS planning service.")
      .def_property_readonly("status", [](const service::PlanReplyData& r) { return std::string(to_string(r.status)); },
                             "'ok', 'busy', 'deadline_exceeded', 'invalid_request', 'no_path', 'internal_error', "
                             "'timeout'")
      .def_property_readonly("ok", [](const service::PlanReplyData& r) { return static_cast<bool>(r); })
      .def_readonly("message", &service::PlanReplyData::message)
      .def_readonly("result", &service::PlanReplyData::result, "the PlanResult (actions, waypoints, timings, ...)")
      .def_property_readonly("actions",
                             [](const service::PlanReplyData& r) { return actions_to_numpy(r.result.actions); })
      .def_property_readonly("confidence", [](const service::PlanReplyData& r) { return r.result.confidence; })
      .def_readonly("queue_ms", &service::PlanReplyData::queue_ms)
      .def_readonly("decode_ms", &service::PlanReplyData::decode_ms)
      .def_readonly("service_ms", &service::PlanReplyData::service_ms)
      .def_readonly("round_trip_ms", &service::PlanReplyData::round_trip_ms)
      .def_readonly("model_hash", &service::PlanReplyData::model_hash)
      .def_readonly("service_id", &service::PlanReplyData::service_id)
      .def("__bool__", [](const service::PlanReplyData& r) { return static_cast<bool>(r); })
      .def("__repr__", [](const service::PlanReplyData& r) {
        return "<stamo.PlanReply status=" + std::string(to_string(r.status)) + " steps=" +
               std::to_string(r.result.actions.rows()) + ">";
      });

  py::class_<service::PlanClient>(m, "PlanClient", "Client of a running `stamo serve` (DDS).")
      .def(py::init([](int domain, double timeout_ms) {
             if (!(timeout_ms > 0) || timeout_ms > 3.6e6)
               throw std::invalid_argument("timeout_ms must be in (0, 3600000], got " + std::to_string(timeout_ms));
             service::ClientOptions o;
             o.domain = domain;
             o.timeout = std::chrono::milliseconds(static_cast<long long>(timeout_ms));
             py::gil_scoped_release nogil;
             return std::make_unique<service::PlanClient>(o);
           }),
           py::kw_only(), py::arg("domain") = -1, py::arg("timeout_ms") = 10000.0,
           "domain -1: CYCLONEDDS_URI's default domain.")
      .def(
          "wait_for_service",
          [](const service::PlanClient& c, double timeout_ms) {
            py::gil_scoped_release nogil;
            return c.wait_for_service(std::chrono::milliseconds(static_cast<long long>(timeout_ms)));
          },
          py::arg("timeout_ms") = 10000.0, "True once a service is matched; False on timeout.")
      .def_property_readonly("service_matched", &service::PlanClient::service_matched)
      .def(
          "plan",
          [](service::PlanClient& c, const std::string& model, const py::object& start, const py::object& goal,
             bool refine, const std::string& head, const std::string& path_planner, const std::string& search,
             int max_waypoints, int min_waypoints, double deadline_ms, unsigned long long seed,
             bool return_waypoints, std::optional<double> timeout_ms) {
            service::PlanRequestData req;
            req.model = model;
            req.start = wire_image(start, "start");
            req.goal = wire_image(goal, "goal");
            req.return_waypoints = return_waypoints;
            std::optional<std::chrono::milliseconds> t;
            if (timeout_ms && (!(*timeout_ms > 0) || *timeout_ms > 3.6e6))
              throw std::invalid_argument("timeout_ms must be in (0, 3600000], got " + std::to_string(*timeout_ms));
            try {
              req.options = make_options(refine, head, path_planner, search, max_waypoints, min_waypoints,
                                         deadline_ms, seed);
            } catch (const std::invalid_argument& e) {
              // Names the service would refuse: the reply it would give (invalid_request, the same reason).
              service::PlanReplyData r;
              r.status = service::ReplyStatus::kInvalidRequest;
              r.message = e.what();
              r.result.status = PlanStatus::kInvalidInput;
              r.result.message = e.what();
              return r;
            }
            if (timeout_ms) t = std::chrono::milliseconds(static_cast<long long>(*timeout_ms));
            py::gil_scoped_release nogil;
            return c.plan(req, t);
          },
          py::arg("model"), py::arg("start"), py::arg("goal"), STAMO_PLAN_OPTION_ARGS,
          py::arg("return_waypoints") = true, py::arg("timeout_ms") = py::none(),
          "Sends one request (images: H x W x 3 uint8 arrays or PNG/JPEG bytes) and waits for the reply; "
          "a PlanReply with status 'timeout' if none arrives.")
      .def_property_readonly("guid", &service::PlanClient::guid);

  m.def(
      "read_image",
      [](const std::string& path) {
        std::ifstream f(path, std::ios::binary);
        if (!f) throw std::invalid_argument("read_image: cannot read an image from '" + path + "': cannot open it");
        f.seekg(0, std::ios::end);
        const std::streamoff n = f.tellg();
        if (n <= 0 || n > (std::streamoff(256) << 20))
          throw std::invalid_argument("read_image: '" + path + "' has " + std::to_string(n) +
                                      " bytes, expected 1 to 268435456");
        f.seekg(0);
        std::vector<uint8_t> bytes(static_cast<size_t>(n));
        f.read(reinterpret_cast<char*>(bytes.data()), n);
        cv::Mat bgr = cv::imdecode(bytes, cv::IMREAD_COLOR);
        if (bgr.empty()) throw std::invalid_argument("read_image: '" + path + "' is not a PNG/JPEG image");
        cv::Mat rgb;
        cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
        py::array_t<uint8_t> out({static_cast<py::ssize_t>(rgb.rows), static_cast<py::ssize_t>(rgb.cols),
                                  static_cast<py::ssize_t>(3)});
        std::memcpy(out.mutable_data(), rgb.data, rgb.total() * rgb.elemSize());
        return out;
      },
      py::arg("path"), "Reads a PNG/JPEG file as an H x W x 3 uint8 RGB array.");

  m.attr("__version__") = "0.1.0";
}
