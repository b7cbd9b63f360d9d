// bench_serve: `bimloc serve` under load on loopback, bounded (a fixed request count per phase; it
// stops by itself). Parallel clients post ToF frames to tracking sessions, frames for global
// localisation, and up-view images; each phase reports throughput, p50/p95/p99 latency and errors.
// The baseline in the same run is the library called directly (no HTTP) on one thread, the service's
// floor. The process's resident memory is sampled along the tracking phase (the service is in this
// process; the clients' frames are made before it starts).
//
// bench_serve [--clients N] [--threads N] [--tracking N] [--global N] [--upview N] [--json] [--check]
// --check: exit 1 when a request got an HTTP error or no answer, or a tracking answer after a
// session's first frame was neither ok nor ambiguous for a direction held by the motion prediction
// (the bounded load test ctest runs).
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "bimloc/core/pcd.h"
#include "bimloc/registration/evaluation/synthetic_frames.h"
#include "bimloc/service/service.h"
#include "bimloc/survey/common/image_io.h"
#include "bimloc/survey/lights/lights.h"
#include "bimloc/survey/upview/upview_synth.h"

// After Eigen: glibc's <resolv.h>, which httplib includes, defines _res, a name in Eigen's headers.
#include <httplib.h>

using namespace bimloc;
namespace synthetic = registration::synthetic;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

namespace {

const std::string kData = BIMLOC_DATA_DIR;

double rss_mib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(p * v.size())) - 1);
  return v[i];
}

struct Phase {
  std::string name;
  // held: ambiguous because a direction the frames do not fix was held by the motion prediction
  // longer than its recent errors vouch for (TrackerOptions::max_held_drift_m), or by the start
  // pose alone (a session's first frame): the answer's held_by_prior.
  int requests = 0, http_errors = 0, transport_errors = 0, located = 0, ambiguous = 0, held = 0;
  double seconds = 0;
  std::vector<double> latency_ms;
  json to_json() const {
    return {{"phase", name},
            {"requests", requests},
            {"http_errors", http_errors},
            {"transport_errors", transport_errors},
            {"located_ok", located},
            {"ambiguous", ambiguous},
            {"held_by_motion", held},
            {"seconds", seconds},
            {"per_second", requests / seconds},
            {"p50_ms", percentile(latency_ms, 0.50)},
            {"p95_ms", percentile(latency_ms, 0.95)},
            {"p99_ms", percentile(latency_ms, 0.99)}};
  }
};

// `total` requests by `clients` threads in parallel; next(http_client, client, n) makes that client's
// n-th request.
template <class Next>
Phase run_phase(const std::string& name, int port, int clients, int total, Next next) {
  Phase ph;
  ph.name = name;
  std::atomic<int> issued{0};
  std::mutex m;
  const auto t0 = Clock::now();
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c)
    threads.emplace_back([&, c] {
      httplib::Client cli("127.0.0.1", port);
      cli.set_read_timeout(60, 0);
      cli.set_keep_alive(true);
      cli.set_tcp_nodelay(true);
      std::vector<double> lat;
      int http_err = 0, transport_err = 0, ok = 0, ambiguous = 0, held = 0;
      for (int k = issued++, own = 0; k < total; k = issued++, ++own) {
        const auto s = Clock::now();
        const httplib::Result r = next(cli, c, own);
        lat.push_back(std::chrono::duration<double, std::milli>(Clock::now() - s).count());
        if (!r) {
          transport_err += 1;
          continue;
        }
        if (r->status != 200) {
          http_err += 1;
          continue;
        }
        const json a = json::parse(r->body, nullptr, false);
        const std::string status = a.is_object() ? a.value("status", "") : "";
        ok += status == "ok";
        ambiguous += status == "ambiguous";
        held += status == "ambiguous" && a.value("held_by_prior", false);
      }
      std::lock_guard<std::mutex> lock(m);
      ph.latency_ms.insert(ph.latency_ms.end(), lat.begin(), lat.end());
      ph.http_errors += http_err, ph.transport_errors += transport_err, ph.located += ok;
      ph.ambiguous += ambiguous;
      ph.held += held;
    });
  for (auto& t : threads) t.join();
  ph.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  ph.requests = total;
  return ph;
}

}  // namespace

int main(int argc, char** argv) {
  int clients = 2, threads = 2, tracking = 2000, global = 100, upview = 200;
  bool as_json = false, check = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&] { return i + 1 < argc ? std::atoi(argv[++i]) : 0; };
    if (a == "--clients")
      clients = value();
    else if (a == "--threads")
      threads = value();
    else if (a == "--tracking")
      tracking = value();
    else if (a == "--global")
      global = value();
    else if (a == "--upview")
      upview = value();
    else if (a == "--json")
      as_json = true;
    else if (a == "--check")
      check = true;
    else {
      std::cerr << "usage: bench_serve [--clients N] [--threads N] [--tracking N] [--global N] [--upview N] [--json] "
                   "[--check]\n";
      return 2;
    }
  }
  if (clients < 1 || threads < 1 || tracking < 0 || global < 0 || upview < 0) {
    std::cerr << "bench_serve: counts must be positive\n";
    return 2;
  }
  const model::Building& b = synthetic::office(kData);
  const synthetic::Simulator sim(b, kData);

  // The clients' inputs. Tracking: a 2 m walk in the meeting room (5 cm and 1.1° a frame, 5 mm range
  // noise), started again from its first pose every 40 frames (a new session).
  const int walk_frames = 40;
  std::vector<std::string> walk;
  std::vector<Eigen::Isometry3d> walk_truth;
  for (int k = 0; k < walk_frames; ++k) {
    walk_truth.push_back(synthetic::pose_in(b, 13.5 - 0.05 * k, 2.5, 1.4, -M_PI / 4 - 0.02 * k, -0.35));
    walk.push_back(registration::frame_pcd_bytes(sim.frame(walk_truth.back(), 900 + static_cast<std::uint64_t>(k))));
  }
  const Eigen::Vector3d p0 = walk_truth[0].translation();
  char start[128];
  std::snprintf(start, sizeof start, "?start=%.4f,%.4f,%.4f,%.4f", p0.x(), p0.y(), p0.z(), -45.0);
  std::vector<std::string> global_frames;
  std::vector<std::vector<Eigen::Vector3f>> global_points;
  for (const synthetic::Case& c : synthetic::random_cases(b, sim, 8, 11)) {
    global_frames.push_back(registration::frame_pcd_bytes(c.points));
    global_points.push_back(c.points);
  }
  service::ServiceData d;
  d.source = "office_floor.gml";
  d.source_kind = "model";
  auto building = std::make_shared<model::Building>(b);
  d.frame = building->frame;
  d.lights = survey::extract_lights(*building).lights;
  d.building = building;
  d.map = registration::build_location_map(*d.building);
  core::PinholeCamera cam;
  cam.width = 1152, cam.height = 864, cam.fx = cam.fy = 900, cam.cx = 575.5, cam.cy = 431.5;
  std::vector<std::string> upview_images, upview_queries;
  // Beside four lights of the south rooms, 1.2 m above the floor, tilted 1.5°, the compass heading known.
  for (const char* id : {"Light_OfficeA_1", "Light_OfficeB_2", "Light_Meeting_2", "Light_Kitchen_1"}) {
    const auto it =
        std::find_if(d.lights.begin(), d.lights.end(), [&](const survey::Light& x) { return x.id.value == id; });
    if (it == d.lights.end()) {
      std::cerr << "bench_serve: the sample floor has no " << id << "\n";
      return 1;
    }
    const survey::Light& l = *it;
    const Eigen::Vector3d at(l.center_in_building.x() + 0.3, l.center_in_building.y() + 0.2, l.floor_z + 1.2);
    const survey::SynthUpview v = survey::render_upview(d.lights, cam, survey::upview_pose(at, 30, 1.5, 70));
    upview_images.push_back(survey::encode_png(v.image.pixels.data(), v.image.width, v.image.height, 1, "u.png"));
    const Eigen::Vector3d& g = v.gravity_in_camera;
    char q[256];
    std::snprintf(
        q, sizeof q,
        "/v1/locate/upview?camera=1152,864,900,900,575.5,431.5&gravity=%.6f,%.6f,%.6f&prior=%.2f,%.2f&heading=30",
        g.x(), g.y(), g.z(), at.x(), at.y());
    upview_queries.push_back(q);
  }

  // Baseline: the library on one thread, no HTTP.
  std::vector<double> direct_track_ms, direct_global_ms;
  {
    registration::Tracker t(d.map, registration::TrackerOptions{});
    for (int k = 0; k < walk_frames; ++k) {
      if (k == 0) t.start(walk_truth[0]);
      const auto pts = core::parse_pcd(walk[static_cast<std::size_t>(k)], "walk");
      std::vector<Eigen::Vector3f> p(reinterpret_cast<const Eigen::Vector3f*>(pts.records.data()),
                                     reinterpret_cast<const Eigen::Vector3f*>(pts.records.data()) + pts.size());
      const auto s = Clock::now();
      t.step(p);
      direct_track_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - s).count());
    }
    for (const auto& p : global_points) {
      const auto s = Clock::now();
      registration::locate(d.map, p, {});
      direct_global_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - s).count());
    }
  }

  service::ServiceOptions o;
  o.port = 0;
  o.threads = threads;
  o.session_idle_s = 60;
  o.max_sessions = 100000;
  service::Service svc(std::move(d), o);
  const int port = svc.bind();
  std::thread server([&] { svc.run(); });

  std::vector<Phase> phases;
  std::vector<std::pair<int, double>> rss;  // (requests done, MiB)
  rss.push_back({0, rss_mib()});
  std::atomic<int> done{0};
  // A session's first frame is located from its start pose (level, known to a metre): in the corridor
  // the axis is then held by that pose alone, an ambiguous answer held by the prior; every frame must
  // be ok or so held.
  std::atomic<int> first_frames{0};
  std::mutex rss_mutex;
  phases.push_back(run_phase("tracking", port, clients, tracking, [&](httplib::Client& c, int client, int k) {
    // Each client walks its own sessions: its i-th request is frame i % 40 of its session i / 40.
    const int i = k;
    const int f = i % walk_frames;
    const std::string session = "c" + std::to_string(client) + "-" + std::to_string(i / walk_frames);
    const std::string path = "/v1/track/" + session + (f == 0 ? std::string(start) : std::string());
    if (f == 0) ++first_frames;
    auto r = c.Post(path, walk[static_cast<std::size_t>(f)], "application/octet-stream");
    if (f == walk_frames - 1) c.Delete("/v1/track/" + session);
    const int n = ++done;
    if (n % 1000 == 0) {
      std::lock_guard<std::mutex> lock(rss_mutex);
      rss.push_back({n, rss_mib()});
    }
    return r;
  }));
  rss.push_back({tracking, rss_mib()});
  phases.push_back(run_phase("global", port, clients, global, [&](httplib::Client& c, int, int k) {
    return c.Post("/v1/locate/tof", global_frames[static_cast<std::size_t>(k) % global_frames.size()],
                  "application/octet-stream");
  }));
  phases.push_back(run_phase("upview", port, clients, upview, [&](httplib::Client& c, int, int k) {
    const std::size_t i = static_cast<std::size_t>(k) % upview_images.size();
    return c.Post(upview_queries[i], upview_images[i], "image/png");
  }));
  svc.stop();
  server.join();

  json out = {
      {"clients", clients},
      {"threads", threads},
      {"baseline_direct_ms",
       {{"tracking_median", percentile(direct_track_ms, 0.5)}, {"global_median", percentile(direct_global_ms, 0.5)}}},
      {"phases", json::array()},
      {"rss_mib", json::array()}};
  for (const Phase& p : phases) out["phases"].push_back(p.to_json());
  for (const auto& [n, mib] : rss) out["rss_mib"].push_back({{"requests", n}, {"mib", mib}});
  int errors = 0;
  for (const Phase& p : phases) errors += p.http_errors + p.transport_errors;
  const bool failed = check && (errors > 0 || phases[0].located + phases[0].held < phases[0].requests);
  if (as_json) {
    std::cout << out.dump(2) << "\n";
    return failed ? 1 : 0;
  }
  std::cout << std::fixed << std::setprecision(1) << "bench_serve: sample floor, " << clients << " clients, " << threads
            << " service threads, loopback\n";
  std::cout << "  direct library, one thread: tracking median " << percentile(direct_track_ms, 0.5)
            << " ms, global median " << percentile(direct_global_ms, 0.5) << " ms\n";
  for (const Phase& p : phases) {
    std::cout << "  " << std::left << std::setw(9) << p.name << std::right << std::setw(6) << p.requests << " requests "
              << std::setw(7) << p.requests / p.seconds << "/s  p50 " << std::setw(6) << percentile(p.latency_ms, 0.5)
              << " ms  p95 " << std::setw(6) << percentile(p.latency_ms, 0.95) << " ms  p99 " << std::setw(6)
              << percentile(p.latency_ms, 0.99) << " ms  errors " << p.http_errors + p.transport_errors
              << "  answers ok " << p.located << ", ambiguous " << p.ambiguous << " (held by the motion prior "
              << p.held << ")\n";
  }
  std::cout << "  tracking vs direct (per request, median): "
            << percentile(phases[0].latency_ms, 0.5) / percentile(direct_track_ms, 0.5) << "x\n";
  std::cout << "  resident memory (MiB) after N tracking requests:";
  for (const auto& [n, mib] : rss) std::cout << " " << n << ":" << mib;
  std::cout << "\n";
  if (failed)
    std::cout << "bench_serve: FAILED: " << errors << " errors, " << phases[0].located << " of " << phases[0].requests
              << " tracking answers ok, " << phases[0].held << " ambiguous held by the motion prior or the start pose ("
              << first_frames << " first frames of a session)\n";
  return failed ? 1 : 0;
}
