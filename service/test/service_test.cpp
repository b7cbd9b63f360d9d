// bimloc serve through a real HTTP client on loopback: every route, its errors, concurrent tracking
// sessions, and the faults a service meets (a client gone mid-upload, a slow body, a burst beyond
// the pool). Answers are compared with the library called directly on the same input, and with the
// simulator's true poses.
#include "bimloc/service/service.h"

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "bimloc/core/atomic_file.h"
#include "bimloc/core/camera.h"
#include "bimloc/core/pcd.h"
#include "bimloc/registration/evaluation/synthetic_frames.h"
#include "bimloc/registration/multipath.h"
#include "bimloc/service/answers.h"
#include "bimloc/survey/common/image_io.h"
#include "bimloc/survey/images/images.h"
#include "bimloc/survey/upview/upview_synth.h"

// After Eigen: glibc's <resolv.h>, which httplib includes, defines _res, a name in Eigen's headers.
#include <httplib.h>

using namespace bimloc;
using nlohmann::json;
namespace synthetic = registration::synthetic;

namespace {

const std::string kData = BIMLOC_DATA_DIR;

const model::Building& office() { return synthetic::office(kData); }
const synthetic::Simulator& sim() {
  static const synthetic::Simulator s(office(), kData);
  return s;
}

service::ServiceData office_data() {
  service::ServiceData d;
  d.source = "office_floor.gml";
  d.source_kind = "model";
  auto b = std::make_shared<model::Building>(office());
  d.frame = b->frame;
  d.lights = survey::extract_lights(*b).lights;
  d.building = b;
  d.map = registration::build_location_map(*d.building);
  const survey::SensorModel& sr4000 = sim().sensor;
  d.sensors["sr4000"] = {sr4000.ambiguity_range(),
                         registration::MultipathModel::build(*b, sr4000.camera, sr4000.modulation_frequency)};
  return d;
}

// The sample floor's data, made once: the map takes most of a second.
const service::ServiceData& shared_data() {
  static const service::ServiceData d = office_data();
  return d;
}

// A service on a free loopback port, served by a thread for the test's lifetime.
struct Running {
  service::Service service;
  int port = 0;
  std::thread thread;
  explicit Running(service::ServiceOptions o = {}) : service(shared_data(), with_free_port(std::move(o))) {
    port = service.bind();
    thread = std::thread([this] { service.run(); });
  }
  ~Running() {
    service.stop();
    thread.join();
  }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(60, 0);
    return c;
  }
  static service::ServiceOptions with_free_port(service::ServiceOptions o) {
    o.port = 0;
    if (o.threads == 0) o.threads = 4;
    return o;
  }
};

json body_json(const httplib::Result& r) {
  EXPECT_TRUE(r) << "no answer";
  if (!r) return json();
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json") << r->body;
  return json::parse(r->body);
}

double position_error(const json& answer, const Eigen::Isometry3d& truth) {
  const Eigen::Vector3d p(answer["position_local"][0], answer["position_local"][1], answer["position_local"][2]);
  return (p - truth.translation()).norm();
}

// The truth is the answer, or, when the frame cannot tell rooms apart (ambiguous), one of the
// alternatives listed.
bool truth_is_answered(const json& a, const Eigen::Isometry3d& truth) {
  if (a["status"] == "ok") return position_error(a, truth) < 0.05;
  if (a["status"] != "ambiguous") return false;
  for (const json& alt : a["alternatives"])
    if (position_error(alt, truth) < 0.05) return true;
  return false;
}

// A frame in the open-plan office, towards its NE corner with furniture in view (a room with no
// twin on the sample floor: data/office_floor.md §3), 5 mm range noise.
const synthetic::Case& open_plan_frame() {
  static const synthetic::Case c = [] {
    const Eigen::Isometry3d truth = synthetic::pose_in(office(), 7.0, 9.0, 1.5, M_PI / 4, -0.3);
    return synthetic::Case{"Room_OpenPlan", truth, sim().frame(truth, 3)};
  }();
  return c;
}

// A raw socket to the service, for what an HTTP client library will not do.
int connect_raw(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  timeval tv{3, 0};  // a read waits 3 s at most
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}
void send_all(int fd, const std::string& s) {
  std::size_t off = 0;
  while (off < s.size()) {
    const ssize_t n = ::send(fd, s.data() + off, s.size() - off, MSG_NOSIGNAL);
    if (n <= 0) return;
    off += static_cast<std::size_t>(n);
  }
}
std::string read_all(int fd) {
  std::string out;
  char buf[4096];
  for (;;) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;  // closed, or nothing more within the timeout
    out.append(buf, static_cast<std::size_t>(n));
  }
  return out;
}

}  // namespace

TEST(Service, HealthBuildingAndPage) {
  Running s;
  auto c = s.client();
  const json h = body_json(c.Get("/v1/health"));
  EXPECT_EQ(h["status"], "ok");
  EXPECT_EQ(h["rooms"], 10);   // data/office_floor.md §4
  EXPECT_EQ(h["lights"], 26);  // the file's 26 luminaires (mapping/building_db counts them too)

  const json b = body_json(c.Get("/v1/building"));
  int rooms = 0, doors = 0, lights = 0;
  for (const json& f : b["local"]["features"]) {
    const std::string kind = f["properties"]["kind"];
    rooms += kind == "room";
    doors += kind == "door";
    lights += kind == "light";
  }
  EXPECT_EQ(rooms, 10);
  EXPECT_EQ(lights, 26);
  EXPECT_GT(doors, 0);
  EXPECT_EQ(b["frame"]["epsg"], 2056);
  ASSERT_TRUE(b["wgs84"].is_object());
  // WGS84 positions of the sample floor: Zurich, about 47.4 N 8.5 E (office_floor.md §1).
  const json& p = b["wgs84"]["features"][0]["geometry"]["coordinates"][0][0][0];
  EXPECT_NEAR(p[0].get<double>(), 8.5, 0.2);
  EXPECT_NEAR(p[1].get<double>(), 47.4, 0.2);

  const auto page = c.Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("assets/leaflet.js"), std::string::npos);
  const auto leaflet = c.Get("/assets/leaflet.js");
  ASSERT_TRUE(leaflet);
  EXPECT_EQ(leaflet->status, 200);
  EXPECT_GT(leaflet->body.size(), 100000u);  // Leaflet 1.7, unminified
  // Nothing from a request's path reaches the disk.
  for (const char* path : {"/assets/../CMakeLists.txt", "/assets/%2e%2e/%2e%2e/etc/passwd", "/etc/passwd",
                           "/assets/nothing.js", "/../../etc/passwd"}) {
    const auto r = c.Get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 404) << path;
    EXPECT_EQ(r->body.find("root:"), std::string::npos) << path;
  }
}

TEST(Service, LocateTofEqualsTheLibraryAndTheTruth) {
  Running s;
  auto c = s.client();
  const synthetic::Case& f = open_plan_frame();
  const json a =
      body_json(c.Post("/v1/locate/tof", registration::frame_pcd_bytes(f.points), "application/octet-stream"));
  ASSERT_NE(a["status"], "failed") << a.dump();
  EXPECT_TRUE(truth_is_answered(a, f.building_from_sensor)) << a.dump();
  // The same document as the library's answer on the same points (the CLI prints this too).
  const json direct =
      service::locate_answer(registration::locate(shared_data().map, f.points, {}), shared_data().frame);
  for (const char* k :
       {"status", "room", "position_local", "quat_wxyz", "position_crs", "wgs84", "heading_deg", "alternatives"})
    EXPECT_EQ(a[k], direct[k]) << k;
  // A room restriction that excludes the truth cannot answer ok there.
  const json other = body_json(
      c.Post("/v1/locate/tof?room=Room_Stair", registration::frame_pcd_bytes(f.points), "application/octet-stream"));
  EXPECT_NE(other["status"], "ok");
}

// ?gravity=: a device's gravity levels a frame of two walls without a floor, as in the library (the
// height then named unobservable); a zero vector is the request's fault.
TEST(Service, GravityLevelsAFrameWithoutAFloor) {
  Running s;
  auto c = s.client();
  const synthetic::Case f = synthetic::no_floor_cases(office(), sim(), 1, 404).at(0);
  const Eigen::Vector3d g = f.building_from_sensor.linear().transpose() * -Eigen::Vector3d::UnitZ();
  std::ostringstream q;
  q.precision(17);
  q << "/v1/locate/tof?gravity=" << g.x() << "," << g.y() << "," << g.z();
  const json a = body_json(c.Post(q.str(), registration::frame_pcd_bytes(f.points), "application/octet-stream"));
  registration::LocateOptions o;
  o.gravity_in_sensor = g;
  const json direct = service::locate_answer(registration::locate(shared_data().map, f.points, o), shared_data().frame);
  EXPECT_EQ(a["status"], "ambiguous") << a.dump();
  EXPECT_EQ(a["status"], direct["status"]);
  EXPECT_EQ(a["position_local"], direct["position_local"]);
  ASSERT_TRUE(a.contains("unobservable_direction")) << a.dump();
  EXPECT_GT(std::abs(a["unobservable_direction"][2].get<double>()), 0.99);
  const auto bad =
      c.Post("/v1/locate/tof?gravity=0,0,0", registration::frame_pcd_bytes(f.points), "application/octet-stream");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400) << bad->body;
}

// ?sensor=: the frame as the SR4000 reads it (the simulator's full default noise: multipath, phase
// wrapping): the preset's wrap range and multipath prediction are used, as `locate --sensor` does.
TEST(Service, ASensorPresetTakesMultipathOffTheFrame) {
  Running s;
  auto c = s.client();
  const synthetic::Simulator full(office(), kData, synthetic::FrameNoise::full);
  const Eigen::Isometry3d truth = open_plan_frame().building_from_sensor;
  const std::vector<Eigen::Vector3f> points = full.frame(truth, 11);
  const int w = full.sensor.camera.width, h = full.sensor.camera.height;
  const json a = body_json(
      c.Post("/v1/locate/tof?sensor=sr4000", registration::frame_pcd_bytes(points, w, h), "application/octet-stream"));
  ASSERT_NE(a["status"], "failed") << a.dump();
  EXPECT_TRUE(truth_is_answered(a, truth)) << a.dump();
  registration::LocateOptions o;
  o.fine.ambiguity_range_m = shared_data().sensors.at("sr4000").ambiguity_range_m;
  o.multipath = shared_data().sensors.at("sr4000").multipath;
  const json direct = service::locate_answer(registration::locate(shared_data().map, points, o), shared_data().frame);
  EXPECT_EQ(a["status"], direct["status"]);
  EXPECT_EQ(a["position_local"], direct["position_local"]);
  const auto bad = c.Post("/v1/locate/tof?sensor=..%2Fsr4000", registration::frame_pcd_bytes(points, w, h),
                          "application/octet-stream");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  EXPECT_NE(bad->body.find("sr4000"), std::string::npos) << bad->body;  // the presets it knows
  // Not on the sensor's pixel grid (an unorganized frame): refused, not silently uncompensated.
  const auto flat =
      c.Post("/v1/locate/tof?sensor=sr4000", registration::frame_pcd_bytes(points), "application/octet-stream");
  ASSERT_TRUE(flat);
  EXPECT_EQ(flat->status, 400) << flat->body;
  // A tracking session keeps the sensor it was opened with: one opened without a sensor refuses one.
  const std::string organized = registration::frame_pcd_bytes(points, w, h);
  ASSERT_EQ(c.Post("/v1/track/cam1?sensor=sr4000", organized, "application/octet-stream")->status, 200);
  ASSERT_EQ(c.Post("/v1/track/cam1", organized, "application/octet-stream")->status, 200);  // as opened
  ASSERT_EQ(c.Post("/v1/track/cam2", organized, "application/octet-stream")->status, 200);
  const auto changed = c.Post("/v1/track/cam2?sensor=sr4000", organized, "application/octet-stream");
  EXPECT_EQ(changed->status, 400);
  EXPECT_NE(changed->body.find("opened with"), std::string::npos) << changed->body;
}

TEST(Service, BadRequestsGetTheirStatusAndTheServiceGoesOn) {
  service::ServiceOptions o;
  o.max_body_bytes = 1 << 20;
  Running s(o);
  auto c = s.client();
  struct Bad {
    const char* path;
    std::string body;
    int status;
    const char* says;
  };
  const std::string good = registration::frame_pcd_bytes(open_plan_frame().points);
  const std::vector<Bad> cases = {
      {"/v1/locate/tof", "", 400, "empty"},
      {"/v1/locate/tof", "not a point cloud", 400, "PCD"},
      {"/v1/locate/tof", good.substr(0, good.size() / 3), 400, "PCD"},  // truncated records
      {"/v1/locate/tof?room=Nowhere", good.substr(0, 1000), 400, "Nowhere"},
      {"/v1/locate/tof?prior=1,2,3", good.substr(0, 1000), 400, "prior"},
      {"/v1/locate/tof?prior=1,2,nan,4", good.substr(0, 1000), 400, "prior"},
      {"/v1/locate/upview", "\x89PNG\r\n\x1a\n garbage", 400, "image"},
      {"/v1/locate/upview?method=magic", "x", 400, "method"},
      {"/v1/locate/upview?camera=1,2,3", "x", 400, "camera"},
      {"/v1/locate/image", "x", 404, "reference images"},
      {"/v1/track/bad%20id", good.substr(0, 1000), 400, "session id"},
      {"/v1/nothing", "x", 404, "no route"},
  };
  for (const Bad& b : cases) {
    const auto r = c.Post(b.path, b.body, "application/octet-stream");
    ASSERT_TRUE(r) << b.path;
    EXPECT_EQ(r->status, b.status) << b.path << ": " << r->body;
    const json j = json::parse(r->body, nullptr, false);
    ASSERT_TRUE(j.is_object()) << b.path << ": " << r->body;
    EXPECT_EQ(j.value("http_status", 0), b.status) << b.path;
    EXPECT_NE(j.value("error", std::string()).find(b.says), std::string::npos) << b.path << ": " << r->body;
  }
  // A body beyond the limit: 413, or the connection closed under a client that keeps sending.
  const auto big = c.Post("/v1/locate/tof", std::string(3 << 20, 'x'), "application/octet-stream");
  if (big) {
    EXPECT_EQ(big->status, 413) << big->body;
  }
  // A JPEG cut short is refused (libjpeg would fill it with grey and answer).
  std::string jpeg = "\xFF\xD8\xFF\xE0";
  jpeg += std::string(2000, '\x11');
  const auto cut = c.Post("/v1/locate/upview?camera=640,480,500,500,320,240", jpeg, "image/jpeg");
  ASSERT_TRUE(cut);
  EXPECT_EQ(cut->status, 400) << cut->body;
  // Wrong method on a route.
  const auto get_tof = c.Get("/v1/locate/tof");
  ASSERT_TRUE(get_tof);
  EXPECT_EQ(get_tof->status, 404);
  // Multipart uploads are named as such.
  httplib::MultipartFormDataItems items = {{"file", good, "f.pcd", "application/octet-stream"}};
  const auto multi = c.Post("/v1/locate/tof", items);
  ASSERT_TRUE(multi);
  EXPECT_EQ(multi->status, 415) << multi->body;
  // And afterwards it still answers.
  EXPECT_EQ(body_json(c.Get("/v1/health"))["status"], "ok");
  EXPECT_TRUE(truth_is_answered(body_json(c.Post("/v1/locate/tof", good, "application/octet-stream")),
                                open_plan_frame().building_from_sensor));
  // The metrics counted the errors by route and status.
  const auto m = c.Get("/metrics");
  ASSERT_TRUE(m);
  EXPECT_NE(m->body.find("bimloc_requests_total{route=\"locate_tof\",code=\"415\"} 1"), std::string::npos) << m->body;
  EXPECT_NE(m->body.find("bimloc_request_duration_seconds_bucket{route=\"locate_tof\",le=\"+Inf\"}"),
            std::string::npos);
}

TEST(Service, UpviewEqualsTheLibraryAndTheTruth) {
  Running s;
  auto c = s.client();
  core::PinholeCamera cam;
  cam.width = 1152, cam.height = 864, cam.fx = cam.fy = 900, cam.cx = 575.5, cam.cy = 431.5;
  const Eigen::Isometry3d truth = survey::upview_pose({1.5, 2.1, 2.25}, 30, 1.5, 70);
  const survey::SynthUpview v = survey::render_upview(shared_data().lights, cam, truth);
  const std::string png = survey::encode_png(v.image.pixels.data(), v.image.width, v.image.height, 1, "upview.png");
  const Eigen::Vector3d& g = v.gravity_in_camera;
  const std::string query = "/v1/locate/upview?camera=1152,864,900,900,575.5,431.5&gravity=" + std::to_string(g.x()) +
                            "," + std::to_string(g.y()) + "," + std::to_string(g.z()) + "&prior=1.7,2.0";
  const json a = body_json(c.Post(query, png, "image/png"));
  ASSERT_NE(a["status"], "failed") << a.dump();
  EXPECT_LT(position_error(a, truth), 0.03) << a.dump();
  EXPECT_EQ(a["lights"], json::array({"Light_OfficeA_1"}));
  EXPECT_GT(a["wgs84"]["lat"].get<double>(), 47);
  // Without a camera and without EXIF there is nothing to position with.
  const auto no_cam = c.Post("/v1/locate/upview", png, "image/png");
  ASSERT_TRUE(no_cam);
  EXPECT_EQ(no_cam->status, 400);
}

// Two devices stream frames at once, each on its own session: each session's answers are those of a
// tracker of its own, and follow its own walk.
TEST(Service, ConcurrentTrackingSessionsAreIsolated) {
  Running s;
  const model::Building& b = office();
  auto walk_a = [&](int k) { return synthetic::pose_in(b, 11.5 - 0.05 * k, 2.5, 1.4, -M_PI / 4 - 0.02 * k, -0.35); };
  auto walk_b = [&](int k) { return synthetic::pose_in(b, 9.0 + 0.04 * k, 3.0, 1.5, -0.6 + 0.015 * k, -0.5); };
  const int frames = 6;
  std::vector<double> worst(2, 0);
  std::vector<int> ok(2, 0);
  auto device = [&](int which, const std::string& session) {
    auto c = s.client();
    for (int k = 0; k < frames; ++k) {
      const Eigen::Isometry3d truth = which == 0 ? walk_a(k) : walk_b(k);
      std::string path = "/v1/track/" + session;
      if (k == 0) {
        const Eigen::Vector3d p = truth.translation();
        const Eigen::Vector3d z = truth.linear().col(2);
        const double yaw = std::atan2(z.y(), z.x()) * 180 / M_PI;
        path += "?start=" + std::to_string(p.x()) + "," + std::to_string(p.y()) + "," + std::to_string(p.z()) + "," +
                std::to_string(yaw);
      }
      const auto r = c.Post(path, registration::frame_pcd_bytes(sim().frame(truth, 500 + 10 * which + k)),
                            "application/octet-stream");
      ASSERT_TRUE(r);
      ASSERT_EQ(r->status, 200) << r->body;
      const json a = json::parse(r->body);
      EXPECT_EQ(a["session"], session);
      EXPECT_EQ(a["frame_index"], k);
      if (a["status"] == "ok") {
        ok[static_cast<std::size_t>(which)] += 1;
        worst[static_cast<std::size_t>(which)] =
            std::max(worst[static_cast<std::size_t>(which)], position_error(a, truth));
      }
    }
  };
  std::thread ta(device, 0, "device-a"), tb(device, 1, "device_b");
  ta.join();
  tb.join();
  for (int w = 0; w < 2; ++w) {
    EXPECT_GE(ok[static_cast<std::size_t>(w)], frames - 1) << "device " << w;
    EXPECT_LT(worst[static_cast<std::size_t>(w)], 0.05) << "device " << w;
  }
  auto c = s.client();
  EXPECT_EQ(body_json(c.Get("/v1/health"))["sessions"], 2);
  // The page's feed holds both tracks.
  const json pos = body_json(c.Get("/v1/positions"));
  std::set<std::string> sessions;
  for (const json& p : pos["positions"])
    if (p.contains("session")) sessions.insert(p["session"].get<std::string>());
  EXPECT_EQ(sessions, (std::set<std::string>{"device-a", "device_b"}));
  const json later = body_json(c.Get("/v1/positions?since=" + std::to_string(pos["last"].get<int>())));
  EXPECT_TRUE(later["positions"].empty());
  // Ending a session.
  const auto end = c.Delete("/v1/track/device-a");
  ASSERT_TRUE(end);
  EXPECT_EQ(end->status, 200);
  EXPECT_EQ(json::parse(end->body)["frames"], frames);
  const auto again = c.Delete("/v1/track/device-a");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 404);
  EXPECT_EQ(body_json(c.Get("/v1/health"))["sessions"], 1);
}

TEST(Service, SessionsExpireAndAreBounded) {
  service::ServiceOptions o;
  o.max_sessions = 2;
  o.session_idle_s = 1;
  Running s(o);
  auto c = s.client();
  const std::string frame = registration::frame_pcd_bytes(open_plan_frame().points);
  EXPECT_EQ(c.Post("/v1/track/one", frame, "application/octet-stream")->status, 200);
  EXPECT_EQ(c.Post("/v1/track/two", frame, "application/octet-stream")->status, 200);
  const auto third = c.Post("/v1/track/three", frame, "application/octet-stream");
  ASSERT_TRUE(third);
  EXPECT_EQ(third->status, 503) << third->body;
  std::this_thread::sleep_for(std::chrono::milliseconds(1300));
  EXPECT_EQ(c.Post("/v1/track/three", frame, "application/octet-stream")->status, 200);
  EXPECT_EQ(body_json(c.Get("/v1/health"))["sessions"], 1);
}

TEST(Service, TokenGuardsEveryRouteButHealth) {
  service::ServiceOptions o;
  o.token = "0123456789abcdef-secret";
  Running s(o);
  auto c = s.client();
  EXPECT_EQ(c.Get("/v1/health")->status, 200);
  for (const char* path : {"/v1/building", "/metrics", "/", "/v1/positions"})
    EXPECT_EQ(c.Get(path)->status, 401) << path;
  EXPECT_EQ(c.Post("/v1/locate/tof", "x", "application/octet-stream")->status, 401);
  httplib::Headers wrong = {{"Authorization", "Bearer 0123456789abcdef-secreT"}};
  EXPECT_EQ(c.Get("/v1/building", wrong)->status, 401);
  httplib::Headers right = {{"Authorization", "Bearer 0123456789abcdef-secret"}};
  EXPECT_EQ(c.Get("/v1/building", right)->status, 200);
  EXPECT_EQ(c.Get("/?token=0123456789abcdef-secret")->status, 200);  // the page in a browser
  // A POST does not take the token from the query (it would land in logs with the frame).
  EXPECT_EQ(c.Post("/v1/locate/tof?token=0123456789abcdef-secret", "x", "application/octet-stream")->status, 401);
}

TEST(Service, FaultsDoNotStopTheService) {
  service::ServiceOptions o;
  o.threads = 2;
  o.request_timeout_s = 1.0;
  Running s(o);
  const std::string frame = registration::frame_pcd_bytes(open_plan_frame().points);
  // A client that announces a body and goes away halfway through it.
  for (int i = 0; i < 3; ++i) {
    const int fd = connect_raw(s.port);
    ASSERT_GE(fd, 0);
    send_all(fd, "POST /v1/locate/tof HTTP/1.1\r\nHost: x\r\nContent-Length: " + std::to_string(frame.size()) +
                     "\r\n\r\n" + frame.substr(0, frame.size() / 2));
    ::close(fd);
  }
  // A slow body (slowloris): a byte every 0.3 s is cut off at the request's deadline (1 s) with 408,
  // and holds a worker no longer than that.
  {
    const auto t0 = std::chrono::steady_clock::now();
    const int fd = connect_raw(s.port);
    ASSERT_GE(fd, 0);
    send_all(fd, "POST /v1/locate/tof HTTP/1.1\r\nHost: x\r\nContent-Length: 1000\r\n\r\n");
    for (int i = 0; i < 10; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      if (::send(fd, "x", 1, MSG_NOSIGNAL) <= 0) break;
    }
    const std::string answer = read_all(fd);
    ::close(fd);
    EXPECT_NE(answer.find("HTTP/1.1 408"), std::string::npos) << answer;
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(8));
  }
  // Headers announcing a body beyond the limit are refused before the body is read.
  {
    const int fd = connect_raw(s.port);
    send_all(fd, "POST /v1/locate/tof HTTP/1.1\r\nHost: x\r\nContent-Length: 99999999999\r\n\r\n");
    const std::string answer = read_all(fd);  // the service closes after its answer
    ::close(fd);
    EXPECT_NE(answer.find("413"), std::string::npos) << answer;
  }
  // A burst beyond the pool: 12 clients at once on 2 workers all get their answer.
  std::atomic<int> answered{0}, ok{0};
  std::vector<std::thread> clients;
  for (int i = 0; i < 12; ++i)
    clients.emplace_back([&] {
      httplib::Client c("127.0.0.1", s.port);
      c.set_read_timeout(120, 0);
      c.set_keep_alive(false);
      const auto r = c.Post("/v1/locate/tof", frame, "application/octet-stream");
      if (r) answered += 1;
      if (r && r->status == 200 && truth_is_answered(json::parse(r->body), open_plan_frame().building_from_sensor))
        ok += 1;
    });
  for (auto& t : clients) t.join();
  EXPECT_EQ(answered.load(), 12);
  EXPECT_EQ(ok.load(), 12);
  auto c = s.client();
  EXPECT_EQ(body_json(c.Get("/v1/health"))["status"], "ok");
}

// The image route on a reference-image database of real photos (Redwood living room 1: two posed
// images with depth), against the library's own query of the same photo.
TEST(Service, ImageQueryEqualsTheLibrary) {
  const std::string rw = std::string(BIMLOC_PUBLIC_DATA_DIR) + "/open3d-redwood-livingroom1-rgbd";
  const std::string dir = ::testing::TempDir() + "/service_images";
  std::filesystem::create_directories(dir);
  { std::ofstream(dir + "/labels.csv") << "image,room\n00000.jpg,living\n00004.jpg,living\n"; }
  {  // the PrimeSense intrinsics of the data set (its SOURCE.md)
    std::ofstream(dir + "/cam.json")
        << R"({"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5})";
  }
  const auto refs = survey::read_reference_images(rw + "/color", dir + "/labels.csv", rw + "/trajectory.log",
                                                  dir + "/cam.json", rw + "/depth");
  auto images = std::make_shared<const survey::ImageDatabase>(
      survey::build_image_database(refs, nullptr, survey::ImageDbOptions{}));
  service::ServiceData d = shared_data();
  d.images = images;
  service::ServiceOptions o;
  o.port = 0;
  o.threads = 2;
  service::Service svc(std::move(d), o);
  const int port = svc.bind();
  std::thread server([&] { svc.run(); });
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(60, 0);
  const std::string photo = core::read_file(rw + "/color/00002.jpg");
  const auto r = c.Post("/v1/locate/image?camera=640,480,525,525,319.5,239.5", photo, "image/jpeg");
  svc.stop();
  server.join();
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json a = json::parse(r->body);
  EXPECT_EQ(a["status"], "ok") << a.dump();
  EXPECT_EQ(a["room"], "living");
  core::PinholeCamera cam;
  cam.width = 640, cam.height = 480, cam.fx = cam.fy = 525, cam.cx = 319.5, cam.cy = 239.5;
  const survey::WorkingImage wi =
      survey::read_working_image(rw + "/color/00002.jpg", images->options.features.working_max_pixels);
  const survey::QueryResult direct = survey::query_image_database(*images, wi.image, cam, {});
  EXPECT_EQ(a["room"], direct.room);
  EXPECT_EQ(a["top"][0]["image"], images->images[static_cast<std::size_t>(direct.top[0].image)].name);
  ASSERT_EQ(a.contains("position_local"), direct.has_pose);
  if (direct.has_pose) {
    // The library's pose (the images tests hold it to the photo's Redwood pose), within 1 cm: the PnP
    // step samples at random, and two runs differ by about half a millimetre.
    const Eigen::Vector3d p(a["position_local"][0], a["position_local"][1], a["position_local"][2]);
    EXPECT_LT((p - direct.building_from_camera.translation()).norm(), 0.01);
  }
}
