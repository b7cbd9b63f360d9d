// Up-view positioning timings: detection + position per image at about 1 MP
// and at 12 MP, the paper's similar-triangle step beside ours, and the nearest-light lookup for
// 10,000 lights (grid index against a linear scan). Prints `bench upview ...` lines.
#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "bimloc/core/camera.h"
#include "bimloc/survey/common/image_io.h"
#include "bimloc/survey/upview/upview.h"
#include "bimloc/survey/upview/upview_synth.h"

using namespace bimloc::survey;
namespace core = bimloc::core;
using Clock = std::chrono::steady_clock;

namespace {

template <class F>
double median_ms(int runs, F&& f) {
  std::vector<double> t;
  for (int i = 0; i < runs; ++i) {
    const auto a = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

std::vector<Light> panels(int n, double spacing, double z) {
  std::vector<Light> out;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      Light l;
      l.id.value = "P" + std::to_string(i) + "_" + std::to_string(j);
      l.shape = LightShape::Square;
      l.size_m = l.length_m = l.width_m = 0.6;
      l.thickness_m = 0.04;
      l.center_in_building = Eigen::Vector3d(i * spacing, j * spacing, z);
      out.push_back(l);
    }
  return out;
}

void image_bench(const char* label, const core::PinholeCamera& cam, int runs, const DetectOptions& det_options) {
  const std::vector<Light> lights = panels(9, 1.2, 3.2);  // scenario B: 3.22 m ceiling
  const LightIndex index(lights);
  const Eigen::Vector3d pos(4.2, 4.8, 1.25);  // between two panels: both in view (PnP)
  const SynthUpview v = render_upview(lights, cam, upview_pose(pos, 25, 1.5, 60));
  LocateOptions ours;
  ours.gravity_in_camera = v.gravity_in_camera;
  ours.prior_xy = pos.head<2>() + Eigen::Vector2d(0.2, 0.1);
  LocateOptions paper = ours;
  paper.method = UpviewMethod::SimilarTriangles;
  paper.heading_deg = 25;
  UpviewResult r;
  const double t_det = median_ms(runs, [&] { (void)detect_lights(v.image, det_options); });
  const DetectResult d = detect_lights(v.image, det_options);
  const double t_ours =
      median_ms(runs, [&] { r = locate_upview(detect_lights(v.image, det_options), cam, index, ours); });
  const double t_loc = median_ms(runs * 5, [&] { (void)locate_upview(d, cam, index, ours); });
  const double t_paper = median_ms(runs * 5, [&] { (void)locate_upview(d, cam, index, paper); });
  std::printf("bench upview detect %s median %.1f ms (%zu lights)\n", label, t_det, d.lights.size());
  std::printf("bench upview detect+locate %s median %.1f ms (%s, error %.1f mm)\n", label, t_ours, to_string(r.method),
              1000 * (r.building_from_camera.translation() - pos).head<2>().norm());
  std::printf(
      "bench upview locate-only %s ours (%s) median %.3f ms, paper similar-triangles median %.3f ms, ratio %.1f\n",
      label, to_string(r.method), t_loc, t_paper, t_loc / std::max(1e-6, t_paper));
}

}  // namespace

int main() {
  core::PinholeCamera c1;
  c1.width = 1152, c1.height = 864, c1.fx = c1.fy = 900, c1.cx = 575.5, c1.cy = 431.5;
  core::PinholeCamera c12 = c1.scaled(4000.0 / 1152.0);
  c12.width = 4000, c12.height = 3000;
  image_bench("1MP", c1, 21, {});
  image_bench("12MP (reduced to ~1.3MP working)", c12, 7, {});
  DetectOptions full;
  full.working_max_pixels = 0;
  image_bench("12MP (full resolution)", c12, 3, full);

  const std::string photo = std::string(BIMLOC_PUBLIC_DATA_DIR) + "/tud-ceiling-images-fixture/user/470_user_photo.jpg";
  if (std::filesystem::exists(photo)) {
    const core::GrayImage img = read_gray_image(photo);
    std::size_t n = 0;
    const double t = median_ms(5, [&] { n = detect_lights(img).lights.size(); });
    std::printf("bench upview detect real 12MP photo median %.1f ms (%zu lights; JPEG decode not included)\n", t, n);
  }

  // Nearest light among 10,000 (a 100 × 100 grid at 2.5 m with jitter).
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3), where(-5, 255);
  std::vector<Light> many(10000);
  for (int i = 0; i < 10000; ++i)
    many[static_cast<std::size_t>(i)].center_in_building =
        Eigen::Vector3d((i % 100) * 2.5 + jitter(rng), (i / 100) * 2.5 + jitter(rng), 3);
  const LightIndex index(many);
  std::vector<Eigen::Vector2d> queries(20000);
  for (auto& q : queries) q = Eigen::Vector2d(where(rng), where(rng));
  long sink = 0;
  const double t_grid = median_ms(5,
                                  [&] {
                                    for (const auto& q : queries) sink += index.nearest(q, 5.0);
                                  }) /
                        static_cast<double>(queries.size());
  const double t_scan = median_ms(3,
                                  [&] {
                                    for (std::size_t k = 0; k < 2000; ++k) {
                                      int best = -1;
                                      double bd = 1e300;
                                      for (std::size_t i = 0; i < many.size(); ++i) {
                                        const double d =
                                            (many[i].center_in_building.head<2>() - queries[k]).squaredNorm();
                                        if (d < bd) bd = d, best = static_cast<int>(i);
                                      }
                                      sink += best;
                                    }
                                  }) /
                        2000.0;
  std::printf(
      "bench upview nearest-light 10000 lights median %.4f ms per query (grid), linear scan %.4f ms, ratio %.0fx "
      "(%ld)\n",
      t_grid, t_scan, t_scan / t_grid, sink % 7);
  return 0;
}
