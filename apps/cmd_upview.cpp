// bimloc upview locate IMAGE --lights lights.geojson [--camera CAM.json] [--gravity gx,gy,gz] [--prior x,y]
//                     [--heading DEG] [--method pnp|pinhole_multi|pinhole|similar_triangles] [--overlay OUT.png] [--json]
// bimloc upview detect IMAGE [--camera CAM.json] [--overlay OUT.png] [--json]
// bimloc upview render --lights lights.geojson --camera CAM.json --position x,y,z [--heading DEG] [--tilt DEG]
//                      [--tilt-azimuth DEG] [--exposure E] [--seed N] -o OUT.png [--json]
//
// The light list's positions are in the building frame of the model it came from (center_local);
// outputs give position_local, and position_crs / wgs84 when the list carries its frame.
#include <Eigen/Geometry>

#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bimloc/survey/lights_io.h"
#include "bimloc/survey/upview.h"
#include "bimloc/survey/upview_synth.h"
#include "cli_util.h"
#include "commands.h"

namespace bimloc::apps {
namespace {

using nlohmann::json;

std::vector<double> numbers(const std::string& text, std::size_t n, const char* option) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t used = 0;
      out.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw std::invalid_argument(std::string(option) + ": '" + text + "' is not a list of numbers");
    }
  }
  if (out.size() != n) throw std::invalid_argument(std::string(option) + ": expected " + std::to_string(n) + " comma-separated numbers");
  return out;
}

// The frame the GeoJSON was written in (bimloc_frame), so that position_crs can be given.
struct ListFrame {
  model::LocalFrame frame;
  bool known = false;
};

ListFrame frame_of_list(const std::string& path) {
  ListFrame f;
  std::ifstream in(path);
  if (!in) return f;
  try {
    const json j = json::parse(in);
    if (!j.contains("bimloc_frame")) return f;
    const json& fr = j["bimloc_frame"];
    const std::string crs = fr.value("crs", "");
    const auto& o = fr["origin_crs"];
    const Eigen::Vector3d origin(o[0].get<double>(), o[1].get<double>(), o[2].get<double>());
    f.frame = model::LocalFrame::create(model::parse_srs_name(crs.empty() ? std::string("none") : crs), origin);
    f.known = true;
  } catch (const std::exception&) {
    f.known = false;
  }
  return f;
}

survey::CameraModel camera_for(const std::string& camera_path, const std::string& image_path, const survey::GrayImage& img) {
  if (!camera_path.empty()) {
    survey::CameraModel c = survey::read_camera_json(camera_path);
    if (c.width != img.width || c.height != img.height) {
      if (c.width == img.height && c.height == img.width)
        throw std::runtime_error(camera_path + ": the camera is " + std::to_string(c.width) + "x" + std::to_string(c.height) +
                                 " but the image (EXIF orientation applied) is " + std::to_string(img.width) + "x" +
                                 std::to_string(img.height) + ": calibrate in the displayed orientation");
      // Same aspect, other resolution: scale the intrinsics.
      const double s = static_cast<double>(img.width) / c.width;
      if (std::abs(c.height * s - img.height) > 1.0)
        throw std::runtime_error(camera_path + ": camera size does not match the image " + image_path);
      c = c.scaled(s);
    }
    return c;
  }
  const auto exif = survey::read_jpeg_exif(image_path);
  if (!exif) throw std::runtime_error(image_path + ": no EXIF to derive intrinsics from: pass --camera CAM.json");
  return survey::camera_from_exif(*exif, img.width, img.height);
}

json detections_json(const survey::DetectResult& d) {
  json arr = json::array();
  for (const survey::LightDetection& x : d.lights)
    arr.push_back({{"shape", survey::to_string(x.shape)},
                   {"centroid_px", {x.centroid_px.x(), x.centroid_px.y()}},
                   {"length_px", x.length_px},
                   {"width_px", x.width_px},
                   {"angle_deg", x.angle_deg},
                   {"area_px", x.area_px}});
  return arr;
}

int run_upview_detect(int argc, char** argv) {
  CLI::App app{"Detect the ceiling lights in an up-view image", "upview detect"};
  std::string image, overlay;
  bool as_json = false;
  survey::DetectOptions options;
  app.add_option("IMAGE", image, "image (EXIF orientation applied)")->required();
  app.add_option("--overlay", overlay, "write a PNG with the detections outlined");
  app.add_option("--linear-aspect", options.linear_min_aspect, "length/width from which a light is linear")->capture_default_str();
  app.add_flag("--json", as_json, "print JSON on stdout");
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    options.check();
    const survey::GrayImage img = survey::read_gray_image(image);
    const survey::DetectResult d = survey::detect_lights(img, options);
    if (!overlay.empty()) survey::write_overlay_png(overlay, img, d, nullptr, nullptr);
    if (as_json) {
      std::cout << json{{"image", image}, {"width", img.width}, {"height", img.height}, {"lights", detections_json(d)}}.dump(2)
                << "\n";
    } else {
      std::cout << image << ": " << d.lights.size() << " lights\n";
      for (const auto& x : d.lights)
        std::cout << "  " << survey::to_string(x.shape) << " at " << x.centroid_px.x() << " " << x.centroid_px.y() << " px, "
                  << x.length_px << " x " << x.width_px << " px\n";
    }
    if (d.status == survey::DetectStatus::NoLight) {
      error(image + ": no light in the image");
      return kExitData;
    }
    return kExitOk;
  });
}

int run_upview_locate(int argc, char** argv) {
  CLI::App app{"Position a camera from the ceiling lights in one up-view image", "upview locate"};
  std::string image, lights_path, camera_path, gravity, prior, overlay, method = "pnp";
  double heading = std::numeric_limits<double>::quiet_NaN();
  bool as_json = false;
  app.add_option("IMAGE", image, "up-view image (EXIF orientation applied)")->required();
  app.add_option("--lights", lights_path, "light database (GeoJSON from `bimloc lights`, or CSV)")->required();
  app.add_option("--camera", camera_path, "CAM.json (width height fx fy cx cy [k1 k2 p1 p2 k3]); default: from EXIF");
  app.add_option("--gravity", gravity, "gx,gy,gz: unit vector towards the floor in the camera frame");
  app.add_option("--prior", prior, "x,y: coarse position in the building frame (identities)");
  app.add_option("--heading", heading, "deg: camera x axis, counter-clockwise from building +x (compass)");
  app.add_option("--method", method, "pnp | pinhole_multi | pinhole | similar_triangles (the paper's baseline)")->capture_default_str();
  app.add_option("--overlay", overlay, "write a PNG with detections and identities");
  app.add_flag("--json", as_json, "print JSON on stdout");
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    survey::LocateOptions o;
    if (method == "pnp") o.method = survey::UpviewMethod::Pnp;
    else if (method == "pinhole_multi") o.method = survey::UpviewMethod::PinholeMulti;
    else if (method == "pinhole") o.method = survey::UpviewMethod::Pinhole;
    else if (method == "similar_triangles") o.method = survey::UpviewMethod::SimilarTriangles;
    else throw std::invalid_argument("--method: unknown method '" + method + "'");
    if (!gravity.empty()) {
      const auto g = numbers(gravity, 3, "--gravity");
      o.gravity_in_camera = Eigen::Vector3d(g[0], g[1], g[2]).normalized();
    }
    if (!prior.empty()) {
      const auto p = numbers(prior, 2, "--prior");
      o.prior_xy = Eigen::Vector2d(p[0], p[1]);
    }
    if (!std::isnan(heading)) o.heading_deg = heading;
    o.check();
    const ListFrame lf = frame_of_list(lights_path);
    const std::vector<survey::Light> lights = survey::read_lights(lights_path, lf.frame);
    const survey::GrayImage img = survey::read_gray_image(image);
    const survey::CameraModel cam = camera_for(camera_path, image, img);
    const survey::DetectResult d = survey::detect_lights(img);
    const survey::LightIndex index(lights);
    const survey::UpviewResult r = survey::locate_upview(d, cam, index, o);
    if (!overlay.empty()) survey::write_overlay_png(overlay, img, d, &r, &index);
    if (r.status == survey::LocateStatus::NoLight) {
      if (as_json) std::cout << json{{"image", image}, {"status", "no_light"}}.dump(2) << "\n";
      error(image + ": no light in the image");
      return kExitData;
    }
    if (r.status == survey::LocateStatus::NoMatch || r.used.empty()) {
      if (as_json) std::cout << json{{"image", image}, {"status", survey::to_string(r.status)}, {"message", r.message}}.dump(2) << "\n";
      error(image + ": " + r.message);
      return kExitData;
    }
    const Eigen::Vector3d& p = r.position_in_building;
    json ids = json::array();
    for (const survey::UsedLight& u : r.used) ids.push_back(lights[static_cast<std::size_t>(u.light)].id.value);
    json j = {{"image", image},
              {"status", survey::to_string(r.status)},
              {"method", survey::to_string(r.method)},
              {"position_local", {p.x(), p.y(), p.z()}},
              {"heading_deg", r.heading_deg},
              {"distance_to_ceiling_m", r.distance_to_ceiling_m},
              {"lights", ids},
              {"error_estimate_m", r.error_estimate_m}};
    j["position_crs"] = nullptr;
    j["wgs84"] = nullptr;
    if (lf.known) {
      const Eigen::Vector3d c = lf.frame.crs_from_building(p);
      j["position_crs"] = {c.x(), c.y(), c.z()};
      if (lf.frame.has_geodetic()) {
        const Eigen::Vector3d w = lf.frame.wgs84_from_building(p);
        j["wgs84"] = {{"lat", w.x()}, {"lon", w.y()}, {"h", w.z()}};
      }
    }
    if (!r.message.empty()) j["message"] = r.message;
    if (as_json) {
      std::cout << j.dump(2) << "\n";
    } else {
      std::cout << image << ": " << survey::to_string(r.method) << " (" << survey::to_string(r.status) << ") position_local "
                << p.x() << " " << p.y() << " " << p.z() << " ± " << r.error_estimate_m << " m, heading " << r.heading_deg
                << " deg, lights " << ids.dump() << "\n";
    }
    if (r.status == survey::LocateStatus::Ambiguous) warning(image + ": " + r.message);
    return kExitOk;
  });
}

int run_upview_render(int argc, char** argv) {
  CLI::App app{"Render a synthetic up-view image of the light database, with ground truth", "upview render"};
  std::string lights_path, camera_path, position, out;
  double heading = 0, tilt = 0, tilt_azimuth = 0;
  survey::SynthOptions so;
  bool as_json = false, no_distractor = false;
  app.add_option("--lights", lights_path, "light database (GeoJSON or CSV)")->required();
  app.add_option("--camera", camera_path, "CAM.json")->required();
  app.add_option("--position", position, "x,y,z: camera centre, building frame")->required();
  app.add_option("--heading", heading, "deg")->capture_default_str();
  app.add_option("--tilt", tilt, "deg from vertical")->capture_default_str();
  app.add_option("--tilt-azimuth", tilt_azimuth, "deg")->capture_default_str();
  app.add_option("--exposure", so.exposure, "> 1.1 over-exposes the lights")->capture_default_str();
  app.add_option("--blur", so.blur_sigma_px, "px")->capture_default_str();
  app.add_option("--noise", so.noise_sigma, "grey levels")->capture_default_str();
  app.add_option("--seed", so.seed, "noise seed")->capture_default_str();
  app.add_flag("--no-distractor", no_distractor, "no window / reflection");
  app.add_option("-o,--output", out, "PNG")->required();
  app.add_flag("--json", as_json, "print the ground truth as JSON on stdout");
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    const auto pv = numbers(position, 3, "--position");
    so.distractor = !no_distractor;
    const ListFrame lf = frame_of_list(lights_path);
    const std::vector<survey::Light> lights = survey::read_lights(lights_path, lf.frame);
    const survey::CameraModel cam = survey::read_camera_json(camera_path);
    const Eigen::Matrix3d R = survey::upview_rotation(heading, tilt, tilt_azimuth);
    const survey::SynthUpview v = survey::render_upview(lights, cam, R, Eigen::Vector3d(pv[0], pv[1], pv[2]), so);
    survey::write_png(out, v.image);
    const Eigen::Vector3d g = v.gravity_in_camera;
    json truth = json::array();
    for (const survey::SynthLight& t : v.truth)
      truth.push_back({{"id", lights[static_cast<std::size_t>(t.light)].id.value},
                       {"center_px", {t.center_px.x(), t.center_px.y()}},
                       {"fully_in_view", t.fully_in_view}});
    const json j = {{"image", out}, {"position_local", pv}, {"heading_deg", heading}, {"gravity", {g.x(), g.y(), g.z()}},
                    {"lights", truth}};
    if (as_json) std::cout << j.dump(2) << "\n";
    else std::cout << out << ": " << v.truth.size() << " lights in view; gravity " << g.x() << "," << g.y() << "," << g.z() << "\n";
    return kExitOk;
  });
}

}  // namespace

int run_upview(int argc, char** argv) {
  const std::string usage =
      "Usage: bimloc upview <locate|detect|render> ...  (bimloc upview <sub> --help)\n"
      "  locate  position from one up-view image and a light database\n"
      "  detect  detect the lights in an image (and write an overlay)\n"
      "  render  synthetic up-view image of a light database, with ground truth\n";
  if (argc < 2) {
    std::cerr << usage;
    return kExitUsage;
  }
  const std::string sub = argv[1];
  if (sub == "--help" || sub == "-h") {
    std::cout << usage;
    return kExitOk;
  }
  if (sub == "locate") return run_upview_locate(argc - 1, argv + 1);
  if (sub == "detect") return run_upview_detect(argc - 1, argv + 1);
  if (sub == "render") return run_upview_render(argc - 1, argv + 1);
  std::cerr << "bimloc upview: unknown subcommand '" << sub << "'\n" << usage;
  return kExitUsage;
}

}  // namespace bimloc::apps
