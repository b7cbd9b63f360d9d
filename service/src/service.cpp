// The HTTP side of `bimloc serve`, on cpp-httplib (Debian's libcpp-httplib): routing, limits,
// authentication, tracking sessions, metrics. The positioning itself is the libraries' (registration,
// survey_upview, survey_images); answers are shaped by answers.h, as the CLI's are.
#include "bimloc/service/service.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <unordered_map>

#include "bimloc/core/angles.h"
#include "bimloc/core/camera.h"
#include "bimloc/core/exif.h"
#include "bimloc/core/text.h"
#include "bimloc/registration/frame.h"
#include "bimloc/service/answers.h"
#include "bimloc/survey/common/image_io.h"
#include "bimloc/survey/tof/poses.h"
#include "bimloc/survey/upview/upview.h"

#include "assets.h"

// After Eigen: glibc's <resolv.h>, which httplib includes, defines _res, a name in Eigen's headers.
#include <httplib.h>
#include <sys/socket.h>

namespace bimloc::service {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

void ServiceOptions::check() const {
  if (host.empty()) throw std::invalid_argument("ServiceOptions: host must not be empty");
  if (port < 0 || port > 65535) throw std::invalid_argument("ServiceOptions: port must be in [0, 65535]");
  if (threads < 0 || threads > 256) throw std::invalid_argument("ServiceOptions: threads must be in [0, 256]");
  if (max_body_bytes < 1024 || max_body_bytes > (std::size_t{1} << 31))
    throw std::invalid_argument("ServiceOptions: max_body_bytes must be in [1 KiB, 2 GiB]");
  if (!(request_timeout_s >= 0.1 && request_timeout_s <= 3600))
    throw std::invalid_argument("ServiceOptions: request_timeout_s must be in [0.1, 3600]");
  if (!(session_idle_s >= 1 && session_idle_s <= 86400))
    throw std::invalid_argument("ServiceOptions: session_idle_s must be in [1, 86400]");
  if (max_sessions < 1 || max_sessions > 100000)
    throw std::invalid_argument("ServiceOptions: max_sessions must be in [1, 100000]");
  if (max_positions < 1 || max_positions > 1000000)
    throw std::invalid_argument("ServiceOptions: max_positions must be in [1, 1000000]");
}

namespace {

// A request the client got wrong: its status code and what is wrong, in the request's own terms.
struct HttpError : std::runtime_error {
  int status;
  HttpError(int s, const std::string& what) : std::runtime_error(what), status(s) {}
};

// What `f` returns; what it throws (the request's own fault: bad options, an undecodable body) is a 400.
template <class F>
auto or_bad_request(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const HttpError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw;  // the service's fault, not the request's
  } catch (const std::exception& e) {
    throw HttpError(400, e.what());
  }
}

void send_json(httplib::Response& res, int status, const json& j) {
  res.status = status;
  res.set_content(j.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& message) {
  send_json(res, status, {{"error", message}, {"http_status", status}});
}

// Query parameter `name` as exactly n comma-separated finite numbers (n = 0: any count in [lo, hi]).
std::vector<double> param_numbers(const httplib::Request& req, const char* name, std::size_t lo, std::size_t hi,
                                  double max_abs = 1e6) {
  const std::string text = req.get_param_value(name);
  std::vector<double> v;
  for (const std::string_view item : core::split(text, ',')) {
    double x = 0;
    if (!core::parse_number(core::trim(item), x) || std::abs(x) > max_abs)
      throw HttpError(400, std::string(name) + "='" + text + "': not a list of finite numbers within ±" +
                               std::to_string(static_cast<long long>(max_abs)));
    v.push_back(x);
  }
  if (v.size() < lo || v.size() > hi)
    throw HttpError(400, std::string(name) + "='" + text + "': expected " +
                             (lo == hi ? std::to_string(lo) : std::to_string(lo) + " to " + std::to_string(hi)) +
                             " comma-separated numbers");
  return v;
}

bool valid_session_id(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_';
  });
}

// Constant time in the length of the expected token: the comparison does not tell how much matched.
bool same_token(const std::string& given, const std::string& expected) {
  unsigned char diff = given.size() == expected.size() ? 0 : 1;
  for (std::size_t i = 0; i < expected.size(); ++i)
    diff |= static_cast<unsigned char>(expected[i] ^ (i < given.size() ? given[i] : 0));
  return diff == 0;
}

// The route a path belongs to, as the metrics label it (a fixed set: no label from the request).
std::string route_of(const std::string& method, const std::string& path) {
  if (path == "/v1/health") return "health";
  if (path == "/v1/building") return "building";
  if (path == "/v1/positions") return "positions";
  if (path == "/metrics") return "metrics";
  if (path == "/v1/locate/tof") return "locate_tof";
  if (path == "/v1/locate/upview") return "locate_upview";
  if (path == "/v1/locate/image") return "locate_image";
  if (path.rfind("/v1/track/", 0) == 0) return method == "DELETE" ? "track_end" : "track";
  if (path == "/" || path.rfind("/assets/", 0) == 0) return "page";
  return "other";
}

// Request counts by route and status, latency histograms by route, sessions: Prometheus text format.
class Metrics {
 public:
  static constexpr std::array<double, 14> kBucketsS = {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1,
                                                       0.25,  0.5,    1,     2.5,  5,     10,   30};
  void record(const std::string& route, int status, double seconds) {
    std::lock_guard<std::mutex> lock(mutex_);
    counts_[{route, status}] += 1;
    Histogram& h = latency_[route];
    for (std::size_t i = 0; i < kBucketsS.size(); ++i)
      if (seconds <= kBucketsS[i]) h.buckets[i] += 1;
    h.count += 1;
    h.sum += seconds;
    if (status >= 400) errors_ += 1;
  }
  std::string text(std::size_t sessions, double uptime_s) const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::ostringstream o;
    o.precision(9);
    o << "# HELP bimloc_requests_total Requests answered, by route and HTTP status.\n"
         "# TYPE bimloc_requests_total counter\n";
    for (const auto& [k, n] : counts_)
      o << "bimloc_requests_total{route=\"" << k.first << "\",code=\"" << k.second << "\"} " << n << "\n";
    o << "# HELP bimloc_request_errors_total Requests answered with a 4xx or 5xx status.\n"
         "# TYPE bimloc_request_errors_total counter\nbimloc_request_errors_total "
      << errors_ << "\n";
    o << "# HELP bimloc_request_duration_seconds Time from the request's arrival to its answer, by route.\n"
         "# TYPE bimloc_request_duration_seconds histogram\n";
    for (const auto& [route, h] : latency_) {
      for (std::size_t i = 0; i < kBucketsS.size(); ++i)
        o << "bimloc_request_duration_seconds_bucket{route=\"" << route << "\",le=\"" << kBucketsS[i] << "\"} "
          << h.buckets[i] << "\n";
      o << "bimloc_request_duration_seconds_bucket{route=\"" << route << "\",le=\"+Inf\"} " << h.count << "\n";
      o << "bimloc_request_duration_seconds_sum{route=\"" << route << "\"} " << h.sum << "\n";
      o << "bimloc_request_duration_seconds_count{route=\"" << route << "\"} " << h.count << "\n";
    }
    o << "# HELP bimloc_tracking_sessions Tracking sessions open.\n# TYPE bimloc_tracking_sessions gauge\n"
         "bimloc_tracking_sessions "
      << sessions << "\n";
    o << "# HELP bimloc_uptime_seconds Seconds since the service started.\n# TYPE bimloc_uptime_seconds gauge\n"
         "bimloc_uptime_seconds "
      << uptime_s << "\n";
    return o.str();
  }

 private:
  struct Histogram {
    std::array<std::uint64_t, kBucketsS.size()> buckets{};
    std::uint64_t count = 0;
    double sum = 0;
  };
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, int>, std::uint64_t> counts_;
  std::map<std::string, Histogram> latency_;
  std::uint64_t errors_ = 0;
};

// One device's stream of frames: its tracker, used by one request at a time.
struct Session {
  Session(const registration::LocationMap& map, const registration::TrackerOptions& o) : tracker(map, o) {}
  std::mutex mutex;
  registration::Tracker tracker;
  Clock::time_point last_used = Clock::now();
  std::uint64_t frames = 0;
  std::string sensor;  // the preset it was opened with ("" = none)
};

// When the request being served arrived (set before routing, read when it is logged; one request at
// a time per worker thread).
thread_local Clock::time_point t_request_start;

}  // namespace

struct Service::Impl {
  ServiceData data;
  ServiceOptions options;
  survey::LightIndex light_index;
  std::string building_text;  // GET /v1/building, made once
  httplib::Server server;
  int port = 0;
  Clock::time_point started = Clock::now();
  Metrics metrics;

  std::mutex sessions_mutex;
  std::unordered_map<std::string, std::shared_ptr<Session>> sessions;

  std::mutex positions_mutex;
  std::deque<json> positions;  // the last max_positions answers with a position
  std::uint64_t next_position = 1;

  Impl(ServiceData d, ServiceOptions o) : data(std::move(d)), options(std::move(o)), light_index(data.lights) {}

  // The body of a POST, read within the request's deadline and the size limit.
  std::string read_body(const httplib::Request& req, const httplib::ContentReader& reader) const {
    if (req.is_multipart_form_data())
      throw HttpError(415, "multipart bodies are not taken: send the file itself as the body");
    const auto deadline = t_request_start + std::chrono::duration_cast<Clock::duration>(
                                                std::chrono::duration<double>(options.request_timeout_s));
    std::string body;
    bool too_big = false, too_slow = false;
    const bool complete = reader([&](const char* bytes, std::size_t n) {
      if (Clock::now() > deadline) {
        too_slow = true;
        return false;
      }
      if (body.size() + n > options.max_body_bytes) {
        too_big = true;
        return false;
      }
      body.append(bytes, n);
      return true;
    });
    if (too_big) throw HttpError(413, "the body is larger than " + std::to_string(options.max_body_bytes) + " bytes");
    if (too_slow)
      throw HttpError(408, "the body did not arrive within " + std::to_string(options.request_timeout_s) + " s");
    if (!complete) throw HttpError(400, "the body was cut short");
    if (body.empty()) throw HttpError(400, "the body is empty: send the frame or image as the request body");
    return body;
  }

  registration::RawFrame frame_from(const std::string& body) const {
    try {
      return registration::parse_frame_pcd(body, "the body");
    } catch (const std::exception& e) {
      throw HttpError(400, std::string(e.what()) + " (a PCD file with x y z is expected)");
    }
  }

  void remember(const std::string& kind, const std::string& session, const json& answer) {
    if (!answer.contains("position_local")) return;
    std::lock_guard<std::mutex> lock(positions_mutex);
    json p = {{"seq", next_position++},
              {"kind", kind},
              {"status", answer.value("status", "")},
              {"position_local", answer["position_local"]},
              {"t_s", std::chrono::duration<double>(Clock::now() - started).count()}};
    if (!session.empty()) p["session"] = session;
    if (answer.contains("room")) p["room"] = answer["room"];
    if (answer.contains("heading_deg")) p["heading_deg"] = answer["heading_deg"];
    positions.push_back(std::move(p));
    while (positions.size() > options.max_positions) positions.pop_front();
  }

  registration::LocateOptions locate_options(const httplib::Request& req) const {
    registration::LocateOptions o;
    if (req.has_param("room")) {
      o.room = req.get_param_value("room");
      const bool known = std::any_of(data.map.rooms.begin(), data.map.rooms.end(),
                                     [&](const registration::RoomPlanes& r) { return r.gml_id == o.room; });
      if (!known) throw HttpError(400, "room='" + o.room + "': no room with that gml:id");
    }
    if (req.has_param("prior")) {
      const std::vector<double> v = param_numbers(req, "prior", 4, 4, 1e5);
      registration::PosePrior p;
      p.position_in_building = {v[0], v[1], v[2]};
      p.yaw_rad = core::rad_from_deg(v[3]);
      o.prior = p;
    }
    if (req.has_param("gravity")) {  // towards the floor in the sensor frame, as locate --gravity
      const std::vector<double> v = param_numbers(req, "gravity", 3, 3, 1e3);
      const Eigen::Vector3d g(v[0], v[1], v[2]);
      if (!(g.norm() > 1e-6)) throw HttpError(400, "gravity='" + req.get_param_value("gravity") + "': not a direction");
      o.gravity_in_sensor = g;
    }
    apply_sensor(req, o);
    return o;
  }

  // ?sensor=NAME: a preset loaded at start (never a path: nothing from a request reaches the disk).
  void apply_sensor(const httplib::Request& req, registration::LocateOptions& o) const {
    if (!req.has_param("sensor")) return;
    const std::string name = req.get_param_value("sensor");
    const auto it = data.sensors.find(name);
    if (it == data.sensors.end()) {
      std::string known;
      for (const auto& [n, unused] : data.sensors) known += (known.empty() ? "" : ", ") + n;
      throw HttpError(400, "sensor='" + name + "': not a preset this service knows (" +
                               (known.empty() ? "none loaded" : known) + ")");
    }
    o.fine.ambiguity_range_m = it->second.ambiguity_range_m;
    o.multipath = it->second.multipath;
  }

  // A frame said to come from a sensor must be organized on its pixel grid.
  static void check_frame_for(const registration::RawFrame& frame, const registration::LocateOptions& o,
                              const std::string& sensor) {
    if (!o.multipath) return;
    if (const std::string why = o.multipath->frame_mismatch(frame.width, frame.height); !why.empty())
      throw HttpError(400, "sensor='" + sensor + "': " + why);
  }

  void locate_tof(const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
    const registration::LocateOptions o = locate_options(req);
    const registration::RawFrame frame = frame_from(read_body(req, reader));
    check_frame_for(frame, o, req.get_param_value("sensor"));
    const json answer = locate_answer(registration::locate(data.map, frame.points, o), data.frame);
    remember("tof", "", answer);
    send_json(res, 200, answer);
  }

  std::shared_ptr<Session> session_for(const std::string& id, const registration::TrackerOptions& tracker_options,
                                       const std::string& sensor) {
    std::lock_guard<std::mutex> lock(sessions_mutex);
    const auto now = Clock::now();
    const auto idle = std::chrono::duration<double>(options.session_idle_s);
    for (auto it = sessions.begin(); it != sessions.end();)
      it = now - it->second->last_used > idle ? sessions.erase(it) : std::next(it);
    auto it = sessions.find(id);
    if (it != sessions.end()) {
      if (!sensor.empty() && sensor != it->second->sensor)
        throw HttpError(400, "session '" + id + "' was opened with sensor='" + it->second->sensor +
                                 "': end it to change the sensor");
      return it->second;
    }
    if (sessions.size() >= static_cast<std::size_t>(options.max_sessions))
      throw HttpError(503, std::to_string(options.max_sessions) + " tracking sessions are open: end one first");
    auto s = std::make_shared<Session>(data.map, tracker_options);
    s->sensor = sensor;
    sessions.emplace(id, s);
    return s;
  }

  void track(const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
    const std::string id = req.matches[1];
    if (!valid_session_id(id)) throw HttpError(400, "a session id is 1 to 64 of A-Z a-z 0-9 - _");
    std::optional<Eigen::Isometry3d> start;
    if (req.has_param("start")) {
      const std::vector<double> v = param_numbers(req, "start", 4, 4, 1e5);
      // Level, the optical axis along yaw (counter-clockwise from building +x), as --prior.
      start = survey::pose_from_yaw_pitch_roll({v[0], v[1], v[2]}, core::rad_from_deg(v[3]), 0, 0);
    }
    registration::TrackerOptions tracker_options;  // a session keeps the sensor it was opened with
    apply_sensor(req, tracker_options.locate);
    const std::string sensor = req.get_param_value("sensor");
    const registration::RawFrame frame = frame_from(read_body(req, reader));
    check_frame_for(frame, tracker_options.locate, sensor);
    const std::shared_ptr<Session> s = session_for(id, tracker_options, sensor);
    json answer;
    {
      std::lock_guard<std::mutex> lock(s->mutex);
      if (start) s->tracker.start(*start);
      answer = locate_answer(s->tracker.step(frame.points), data.frame);
      s->frames += 1;
      s->last_used = Clock::now();
      answer["session"] = id;
      answer["frame_index"] = s->frames - 1;
    }
    remember("track", id, answer);
    send_json(res, 200, answer);
  }

  void end_track(const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    std::lock_guard<std::mutex> lock(sessions_mutex);
    auto it = sessions.find(id);
    if (it == sessions.end()) throw HttpError(404, "no tracking session '" + id + "'");
    const std::uint64_t frames = it->second->frames;
    sessions.erase(it);
    send_json(res, 200, {{"session", id}, {"frames", frames}, {"ended", true}});
  }

  // camera=w,h,fx,fy,cx,cy[,k1,k2,p1,p2,k3] from the query, checked before the body is read.
  static std::optional<core::PinholeCamera> camera_param(const httplib::Request& req) {
    if (!req.has_param("camera")) return std::nullopt;
    const std::vector<double> v = param_numbers(req, "camera", 6, 11, 1e6);
    core::PinholeCamera c;
    c.width = static_cast<int>(v[0]), c.height = static_cast<int>(v[1]);
    c.fx = v[2], c.fy = v[3], c.cx = v[4], c.cy = v[5];
    double* k[] = {&c.k1, &c.k2, &c.p1, &c.p2, &c.k3};
    for (std::size_t i = 6; i < v.size(); ++i) *k[i - 6] = v[i];
    try {
      c.check();
    } catch (const std::exception& e) {
      throw HttpError(400, std::string("camera: ") + e.what());
    }
    return c;
  }

  // The camera for a decoded image of width x height: the query's (scaled to the image), else the
  // JPEG's EXIF; std::nullopt when neither is there.
  static std::optional<core::PinholeCamera> fit_camera(const std::optional<core::PinholeCamera>& given,
                                                       const std::string& body, int width, int height) {
    if (given) {
      const core::PinholeCamera& c = *given;
      if (c.width == width && c.height == height) return c;
      const double s = static_cast<double>(width) / c.width;
      if (std::abs(c.height * s - height) > 1.0)
        throw HttpError(400, "camera: " + std::to_string(c.width) + "x" + std::to_string(c.height) +
                                 " does not fit the image (" + std::to_string(width) + "x" + std::to_string(height) +
                                 ", EXIF orientation applied)");
      return c.scaled(s);
    }
    const std::optional<core::ExifInfo> exif = core::parse_jpeg_exif(body);
    if (!exif || !(exif->focal_35mm > 0 || exif->focal_mm > 0)) return std::nullopt;
    try {
      return core::camera_from_exif(*exif, width, height);
    } catch (const std::exception&) {
      return std::nullopt;
    }
  }

  void check_image(const std::string& body) const {
    or_bad_request([&] { survey::check_image_bytes(body, "the body"); });
  }

  void locate_upview(const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
    if (data.lights.empty()) throw HttpError(404, data.source + " has no ceiling lights: no up-view positioning");
    survey::LocateOptions o;
    const std::string method = req.has_param("method") ? req.get_param_value("method") : "pnp";
    const std::optional<survey::UpviewMethod> m = survey::upview_method_from_string(method);
    if (!m) throw HttpError(400, "method='" + method + "': pnp, pinhole_multi, pinhole or similar_triangles");
    o.method = *m;
    if (req.has_param("gravity")) {
      const std::vector<double> g = param_numbers(req, "gravity", 3, 3, 1e3);
      const Eigen::Vector3d gv(g[0], g[1], g[2]);
      if (gv.norm() < 1e-6) throw HttpError(400, "gravity: not a direction");
      o.gravity_in_camera = gv.normalized();
    }
    if (req.has_param("prior")) {
      const std::vector<double> p = param_numbers(req, "prior", 2, 3, 1e5);
      o.prior_xy = Eigen::Vector2d(p[0], p[1]);
      if (p.size() == 3) o.prior_radius_m = p[2];
    }
    if (req.has_param("heading")) o.heading_deg = param_numbers(req, "heading", 1, 1, 360)[0];
    or_bad_request([&] { o.check(); });
    const std::optional<core::PinholeCamera> given = camera_param(req);
    const std::string body = read_body(req, reader);
    check_image(body);
    const core::GrayImage img = or_bad_request([&] { return survey::decode_gray_image(body, "the body"); });
    const std::optional<core::PinholeCamera> cam = fit_camera(given, body, img.width, img.height);
    if (!cam) throw HttpError(400, "no camera: give camera=w,h,fx,fy,cx,cy (the image has no EXIF focal length)");
    const survey::DetectResult d = survey::detect_lights(img);
    const survey::UpviewResult r = survey::locate_upview(d, *cam, light_index, o);
    json answer = upview_answer(r, data.lights, &data.frame, o.prior_xy.has_value());
    answer["detections"] = d.lights.size();
    remember("upview", "", answer);
    send_json(res, 200, answer);
  }

  void locate_image(const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
    if (!data.images) throw HttpError(404, data.source + " has no reference images (prepare it with --images DB)");
    survey::QueryOptions o;
    if (req.has_param("prior")) {
      const std::vector<double> p = param_numbers(req, "prior", 3, 3, 1e5);
      o.prior = survey::AreaPrior{Eigen::Vector2d(p[0], p[1]), p[2]};
    }
    or_bad_request([&] { o.check(); });
    const std::optional<core::PinholeCamera> given = camera_param(req);
    const std::string body = read_body(req, reader);
    const survey::WorkingImage wi = or_bad_request([&] {
      return survey::decode_working_image(body, "the body", data.images->options.features.working_max_pixels);
    });
    const std::optional<core::PinholeCamera> cam = fit_camera(given, body, wi.image.width, wi.image.height);
    const survey::QueryResult r = survey::query_image_database(*data.images, wi.image, cam, o);
    const json answer = image_query_answer(*data.images, r, &data.frame);
    remember("image", "", answer);
    send_json(res, 200, answer);
  }

  void health(httplib::Response& res) {
    std::size_t n = 0;
    {
      std::lock_guard<std::mutex> lock(sessions_mutex);
      n = sessions.size();
    }
    send_json(res, 200,
              {{"status", "ok"},
               {"source", data.source},
               {"rooms", data.map.rooms.size()},
               {"lights", data.lights.size()},
               {"images", data.images ? data.images->images.size() : 0},
               {"sessions", n},
               {"uptime_s", std::chrono::duration<double>(Clock::now() - started).count()}});
  }

  void positions_since(const httplib::Request& req, httplib::Response& res) {
    std::uint64_t since = 0;
    if (req.has_param("since") && !core::parse_number(req.get_param_value("since"), since))
      throw HttpError(400, "since='" + req.get_param_value("since") + "': a sequence number is expected");
    json list = json::array();
    std::uint64_t next = 0;
    {
      std::lock_guard<std::mutex> lock(positions_mutex);
      for (const json& p : positions)
        if (p["seq"].get<std::uint64_t>() > since) list.push_back(p);
      next = next_position - 1;
    }
    send_json(res, 200, {{"last", next}, {"positions", list}});
  }

  void asset(const std::string& name, httplib::Response& res) {
    const Asset* a = find_asset(name);
    if (!a) throw HttpError(404, "no such page asset");
    res.status = 200;
    res.set_content(reinterpret_cast<const char*>(a->data), a->size, a->mime_type);
    res.set_header("Cache-Control", "no-cache");
  }

  // Runs a route's handler: its HttpError becomes the status it names; anything else is a 500 naming
  // what failed (the service keeps answering).
  template <class F>
  static void guarded(httplib::Response& res, F&& f) {
    try {
      f();
    } catch (const HttpError& e) {
      send_error(res, e.status, e.what());
    } catch (const std::invalid_argument& e) {
      send_error(res, 400, e.what());
    } catch (const std::bad_alloc&) {
      send_error(res, 503, "out of memory for this request");
    } catch (const std::exception& e) {
      send_error(res, 500, e.what());
    }
  }

  void routes() {
    using R = const httplib::Request&;
    using S = httplib::Response&;
    using C = const httplib::ContentReader&;
    server.Get("/v1/health", [this](R, S res) { guarded(res, [&] { health(res); }); });
    server.Get("/v1/building", [this](R, S res) {
      res.status = 200;
      res.set_content(building_text, "application/json");
    });
    server.Get("/v1/positions", [this](R req, S res) { guarded(res, [&] { positions_since(req, res); }); });
    server.Get("/metrics", [this](R, S res) {
      std::size_t n = 0;
      {
        std::lock_guard<std::mutex> lock(sessions_mutex);
        n = sessions.size();
      }
      res.status = 200;
      res.set_content(metrics.text(n, std::chrono::duration<double>(Clock::now() - started).count()),
                      "text/plain; version=0.0.4");
    });
    server.Post("/v1/locate/tof",
                [this](R req, S res, C reader) { guarded(res, [&] { locate_tof(req, res, reader); }); });
    server.Post("/v1/locate/upview",
                [this](R req, S res, C reader) { guarded(res, [&] { locate_upview(req, res, reader); }); });
    server.Post("/v1/locate/image",
                [this](R req, S res, C reader) { guarded(res, [&] { locate_image(req, res, reader); }); });
    server.Post(R"(/v1/track/([^/]*))",
                [this](R req, S res, C reader) { guarded(res, [&] { track(req, res, reader); }); });
    server.Delete(R"(/v1/track/([^/]*))", [this](R req, S res) { guarded(res, [&] { end_track(req, res); }); });
    server.Get("/", [this](R, S res) { guarded(res, [&] { asset("index.html", res); }); });
    server.Get(R"(/assets/([A-Za-z0-9_.-]+))",
               [this](R req, S res) { guarded(res, [&] { asset(req.matches[1], res); }); });

    // Before routing: the request's start, the size limit from Content-Length (refused before the
    // body is read), and the token.
    server.set_pre_routing_handler([this](R req, S res) -> httplib::Server::HandlerResponse {
      t_request_start = Clock::now();
      if (req.has_header("Content-Length")) {
        std::uint64_t n = 0;
        if (!core::parse_number(req.get_header_value("Content-Length"), n)) {
          send_error(res, 400, "Content-Length is not a number");
          res.set_header("Connection", "close");
          return httplib::Server::HandlerResponse::Handled;
        }
        if (n > options.max_body_bytes) {
          send_error(res, 413,
                     "the body (" + std::to_string(n) + " bytes) is larger than " +
                         std::to_string(options.max_body_bytes) + " bytes");
          res.set_header("Connection", "close");
          return httplib::Server::HandlerResponse::Handled;
        }
      }
      if (!options.token.empty() && req.path != "/v1/health") {
        std::string given;
        const std::string auth = req.get_header_value("Authorization");
        if (auth.rfind("Bearer ", 0) == 0) given = auth.substr(7);
        // The page (a browser cannot add a header to its own address) passes ?token=.
        if (given.empty() && req.method == "GET") given = req.get_param_value("token");
        if (!same_token(given, options.token)) {
          send_error(res, 401, "a bearer token is needed (Authorization: Bearer TOKEN)");
          res.set_header("WWW-Authenticate", "Bearer");
          return httplib::Server::HandlerResponse::Handled;
        }
      }
      return httplib::Server::HandlerResponse::Unhandled;
    });
    // Statuses httplib sets itself (404 for an unknown route, 400 for a request it cannot parse,
    // 413, 405) get a JSON body too.
    server.set_error_handler(httplib::Server::HandlerWithResponse([](R req, S res) -> httplib::Server::HandlerResponse {
      if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
      std::string what = "error";
      if (res.status == 404) what = "no route " + req.method + " " + req.path;
      if (res.status == 400) what = "a request that is not HTTP/1.1 (or a body that does not match its headers)";
      if (res.status == 413) what = "the body is too large";
      if (res.status == 405) what = "method not allowed";
      send_error(res, res.status, what);
      return httplib::Server::HandlerResponse::Handled;
    }));
    server.set_exception_handler([](R, S res, std::exception_ptr) { send_error(res, 500, "internal error"); });
    server.set_logger([this](R req, const httplib::Response& res) {
      metrics.record(route_of(req.method, req.path), res.status,
                     std::chrono::duration<double>(Clock::now() - t_request_start).count());
    });
  }
};

Service::Service(ServiceData data, ServiceOptions options) {
  options.check();
  if (!data.building) throw std::invalid_argument("Service: no building");
  impl_ = std::make_unique<Impl>(std::move(data), std::move(options));
  impl_->building_text = building_json(impl_->data).dump(-1, ' ', false, json::error_handler_t::replace);
  const int threads = impl_->options.threads > 0 ? impl_->options.threads
                                                 : std::max(2, static_cast<int>(std::thread::hardware_concurrency()));
  impl_->server.new_task_queue = [threads] { return new httplib::ThreadPool(static_cast<std::size_t>(threads)); };
  const auto timeout = std::chrono::duration<double>(impl_->options.request_timeout_s);
  const auto sec = static_cast<time_t>(timeout.count());
  const auto usec = static_cast<time_t>((timeout.count() - static_cast<double>(sec)) * 1e6);
  impl_->server.set_read_timeout(sec, usec);
  impl_->server.set_write_timeout(sec, usec);
  impl_->server.set_keep_alive_timeout(std::max<time_t>(1, std::min<time_t>(5, sec)));
  impl_->server.set_payload_max_length(impl_->options.max_body_bytes);
  impl_->server.set_tcp_nodelay(true);
  // SO_REUSEADDR only: httplib's default also sets SO_REUSEPORT, with which a second service on the
  // same port binds too and the kernel shares the connections between them.
  impl_->server.set_socket_options([](socket_t sock) {
    const int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });  // answers are one write each: no wait for a delayed ACK
  impl_->routes();
}

Service::~Service() { stop(); }

int Service::bind() {
  const ServiceOptions& o = impl_->options;
  if (o.port == 0) {
    impl_->port = impl_->server.bind_to_any_port(o.host);
    if (impl_->port <= 0) throw std::runtime_error("cannot bind to " + o.host + " (any port)");
  } else {
    if (!impl_->server.bind_to_port(o.host, o.port))
      throw std::runtime_error("cannot bind to " + o.host + ":" + std::to_string(o.port) +
                               " (in use, or not an address of this machine)");
    impl_->port = o.port;
  }
  return impl_->port;
}

void Service::run() {
  if (impl_->port == 0) throw std::logic_error("Service::run: bind() first");
  impl_->server.listen_after_bind();
}

void Service::stop() {
  if (impl_) impl_->server.stop();
}

std::string Service::url() const {
  const std::string& h = impl_->options.host;
  const bool v6 = h.find(':') != std::string::npos;
  return "http://" + (v6 ? "[" + h + "]" : h) + ":" + std::to_string(impl_->port) + "/";
}

}  // namespace bimloc::service
