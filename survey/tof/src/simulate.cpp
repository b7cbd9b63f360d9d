// ToF simulator: primary rays in packets of 16 (Embree rtcIntersect16), the phasor model of
// simulate.h per pixel, one-bounce multipath with single rays.
#include "bimloc/survey/tof/simulate.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "bimloc/core/atomic_file.h"
#include "bimloc/core/text.h"
#include "bimloc/survey/common/embree_scene.h"

namespace bimloc::survey {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// splitmix64: a small, portable generator, so that a seed gives the same frames on every platform
// (std::normal_distribution is implementation-defined).
struct Rng {
  std::uint64_t state;
  explicit Rng(std::uint64_t s) : state(s) {}
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  // Box–Muller: two independent standard normals.
  void normal2(double& a, double& b) {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    a = r * std::cos(2.0 * M_PI * u2);
    b = r * std::sin(2.0 * M_PI * u2);
  }
};

std::uint64_t hash64(std::uint64_t x) { return Rng(x).next(); }

// Orthonormal basis around a unit normal (Frisvad-style, branch for the south pole).
void basis(const Eigen::Vector3f& n, Eigen::Vector3f& t, Eigen::Vector3f& b) {
  if (n.z() < -0.9999999f) {
    t = {0, -1, 0};
    b = {-1, 0, 0};
    return;
  }
  const float a = 1.0f / (1.0f + n.z());
  const float c = -n.x() * n.y() * a;
  t = {1.0f - n.x() * n.x() * a, c, -n.x()};
  b = {c, 1.0f - n.y() * n.y() * a, -n.y()};
}

}  // namespace

NoiseOptions NoiseOptions::none() {
  NoiseOptions o;
  o.supersampling = 1;
  o.shot_noise = false;
  o.multipath = false;
  o.wrapping = false;
  o.wiggling = false;
  o.fixed_pattern = false;
  return o;
}

void NoiseOptions::check() const {
  if (supersampling < 1 || supersampling > 16) throw std::invalid_argument("NoiseOptions: supersampling must be 1..16");
  if (multipath_samples < 1 || multipath_samples > 256)
    throw std::invalid_argument("NoiseOptions: multipath_samples must be 1..256");
  if (!(multipath_gain >= 0)) throw std::invalid_argument("NoiseOptions: multipath_gain must be >= 0");
}

NoiseOptions read_noise_options(const std::string& path) {
  const std::string text = core::read_file(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path + ": not valid JSON (" + core::json_error_text(e.what()) + ")");
  }
  if (!j.is_object()) throw std::runtime_error(path + ": expected a JSON object of noise options");
  NoiseOptions o;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const auto& v = it.value();
    auto boolean = [&](bool& f) {
      if (!v.is_boolean()) throw std::runtime_error(path + ": field '" + k + "' must be true or false");
      f = v.get<bool>();
    };
    auto number = [&]() {
      if (!v.is_number()) throw std::runtime_error(path + ": field '" + k + "' must be a number");
      return v.get<double>();
    };
    auto whole = [&]() {
      if (!v.is_number_integer() || v.get<double>() < 0 || v.get<double>() > 1e6)
        throw std::runtime_error(path + ": field '" + k + "' must be a whole number from 0 to 1000000");
      return static_cast<int>(v.get<std::int64_t>());
    };
    if (k == "supersampling")
      o.supersampling = whole();
    else if (k == "shot_noise")
      boolean(o.shot_noise);
    else if (k == "multipath")
      boolean(o.multipath);
    else if (k == "multipath_samples")
      o.multipath_samples = whole();
    else if (k == "multipath_gain")
      o.multipath_gain = number();
    else if (k == "wrapping")
      boolean(o.wrapping);
    else if (k == "wiggling")
      boolean(o.wiggling);
    else if (k == "fixed_pattern")
      boolean(o.fixed_pattern);
    else
      throw std::runtime_error(path + ": unknown field '" + k + "'");
  }
  try {
    o.check();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  return o;
}

std::string noise_options_to_json(const NoiseOptions& o) {
  return nlohmann::json{{"supersampling", o.supersampling},
                        {"shot_noise", o.shot_noise},
                        {"multipath", o.multipath},
                        {"multipath_samples", o.multipath_samples},
                        {"multipath_gain", o.multipath_gain},
                        {"wrapping", o.wrapping},
                        {"wiggling", o.wiggling},
                        {"fixed_pattern", o.fixed_pattern}}
      .dump(2);
}

SimulatedFrame simulate_frame(const Scene& scene, const SensorModel& sensor,
                              const Eigen::Isometry3d& building_from_sensor, const NoiseOptions& noise,
                              std::uint64_t seed, std::uint64_t frame_index) {
  noise.check();
  const Scene::Impl& sc = scene.impl();
  const int W = sensor.camera.width, H = sensor.camera.height;
  const int n = noise.supersampling;
  const int ns = n * n;
  // Rays per pixel: the n × n sub-samples, plus the centre ray (truth, multipath origin) when n > 1.
  const int m = n > 1 ? ns + 1 : 1;
  const Eigen::Matrix3f R = building_from_sensor.rotation().cast<float>();
  const Eigen::Vector3f o = building_from_sensor.translation().cast<float>();
  const core::PinholeCamera& K = sensor.camera;
  const SensorNoise& sn = sensor.noise;
  const double k_phase = 4.0 * M_PI * sensor.modulation_frequency / kSpeedOfLight;  // rad per m of range
  const double ambiguity = sensor.ambiguity_range();
  const double g = sn.electrons_per_count;

  SimulatedFrame frame;
  frame.image = RangeImage(W, H);
  RangeImage& img = frame.image;
  img.camera = K;
  frame.true_range.assign(static_cast<std::size_t>(W) * H, kNaN);
  frame.wraps.assign(static_cast<std::size_t>(W) * H, 0);

  Rng rng(hash64(seed * 0x100000001B3ull ^ hash64(frame_index + 1)));
  const std::size_t row_rays = static_cast<std::size_t>(W) * m;
  std::vector<Eigen::Vector3f> dir(row_rays);  // building frame, unit
  std::vector<float> dist(row_rays);
  std::vector<unsigned> prim(row_rays);
  std::vector<double> sub_amp(static_cast<std::size_t>(ns)), sub_d(static_cast<std::size_t>(ns));

  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  RTCIntersectContext ctx1;
  rtcInitIntersectContext(&ctx1);

  for (int v = 0; v < H; ++v) {
    // Directions of the row's rays: sub-sample (i, j) of pixel u sits at (u − ½ + (i + ½)/n, ...).
    for (int u = 0; u < W; ++u) {
      for (int s = 0; s < m; ++s) {
        double x = u, y = v;
        if (s < ns && n > 1) {
          x = u - 0.5 + ((s % n) + 0.5) / n;
          y = v - 0.5 + ((s / n) + 0.5) / n;
        }
        const Eigen::Vector3f d_sensor(static_cast<float>((x - K.cx) / K.fx), static_cast<float>((y - K.cy) / K.fy),
                                       1.0f);
        dir[static_cast<std::size_t>(u) * m + s] = (R * d_sensor).normalized();
      }
    }
    for (std::size_t first = 0; first < row_rays; first += 16) {
      alignas(64) RTCRayHit16 rh;
      alignas(64) int valid[16];
      for (int l = 0; l < 16; ++l) {
        const std::size_t r = first + l;
        valid[l] = r < row_rays ? -1 : 0;
        const Eigen::Vector3f& d = dir[std::min(r, row_rays - 1)];
        rh.ray.org_x[l] = o.x();
        rh.ray.org_y[l] = o.y();
        rh.ray.org_z[l] = o.z();
        rh.ray.dir_x[l] = d.x();
        rh.ray.dir_y[l] = d.y();
        rh.ray.dir_z[l] = d.z();
        rh.ray.tnear[l] = 0.0f;
        rh.ray.tfar[l] = kInf;
        rh.ray.mask[l] = 0xFFFFFFFFu;
        rh.ray.time[l] = 0.0f;
        rh.ray.flags[l] = 0;
        rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
      }
      rtcIntersect16(valid, sc.scene, &ctx, &rh);
      for (int l = 0; l < 16 && first + l < row_rays; ++l) {
        const bool hit = rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
        dist[first + l] = hit ? rh.ray.tfar[l] : kInf;
        prim[first + l] = rh.hit.primID[l];
      }
    }

    for (int u = 0; u < W; ++u) {
      const std::size_t pix = img.index(u, v);
      const std::size_t base = static_cast<std::size_t>(u) * m;
      const std::size_t centre = base + (m - 1);  // the centre ray (the only ray when n == 1)
      if (dist[centre] < kInf) frame.true_range[pix] = dist[centre];

      // Direct phasor: sum over sub-samples, each carrying 1/n² of the pixel's light.
      double re = 0, im = 0, amp_sum = 0, weighted_d = 0;
      float dmin = kInf, dmax = -kInf;
      for (int s = 0; s < ns; ++s) {
        const std::size_t r = (n > 1) ? base + s : centre;
        const float d = dist[r];
        if (!(d < kInf)) {
          sub_amp[s] = 0;
          continue;
        }
        const TriangleInfo& t = sc.triangles[prim[r]];
        const double cos_theta = std::abs(t.normal.dot(dir[r]));
        const double a = sn.amplitude_at_1m * sensor.reflectivity_of(t.cls) * cos_theta / (double(d) * d) / ns;
        sub_amp[s] = a;
        sub_d[s] = d;
        amp_sum += a;
        weighted_d += a * d;
        dmin = std::min(dmin, d);
        dmax = std::max(dmax, d);
      }
      if (!(dmin < kInf)) continue;  // no return at all (ray left the model)
      if (dmax - dmin < 0.01f) {
        // Sub-samples within 1 cm: the phasor sum equals one phasor at the amplitude-weighted mean
        // range to second order in k·Δd (< 0.1 mm here), at one sine/cosine instead of n².
        const double ph = k_phase * (weighted_d / amp_sum);
        re = amp_sum * std::cos(ph);
        im = amp_sum * std::sin(ph);
      } else {
        for (int s = 0; s < ns; ++s) {
          if (sub_amp[s] == 0) continue;
          const double ph = k_phase * sub_d[s];
          re += sub_amp[s] * std::cos(ph);
          im += sub_amp[s] * std::sin(ph);
        }
      }
      std::uint8_t flags = 0;
      if (dmax - dmin > 0.05f) flags |= kMixed;
      const double direct_amp = amp_sum;

      // One bounce: light from the camera lights q, q lights p (the pixel's centre hit), p is seen.
      // With cosine-weighted directions at p, E_p = π·mean(L_q) and L_q = ρ_q/π · cos θ_q / r_q²,
      // so the indirect amplitude is A1 · ρ_p · mean(ρ_q cos θ_q / r_q² · V_q), path r_q + s + r_p.
      if (noise.multipath && dist[centre] < kInf) {
        const float dp = dist[centre];
        const TriangleInfo& tp = sc.triangles[prim[centre]];
        const double rho_p = sensor.reflectivity_of(tp.cls);
        Eigen::Vector3f np = tp.normal;
        if (np.dot(dir[centre]) > 0) np = -np;  // face the camera
        const Eigen::Vector3f p = o + dp * dir[centre];
        Eigen::Vector3f ta, tb;
        basis(np, ta, tb);
        // The same directions (in the surface's tangent frame) for every pixel and frame: multipath
        // is a smooth, deterministic bias of the geometry, not pixel-to-pixel noise (which the
        // jump-edge filter would rightly take for mixed pixels).
        const double rot = 0.0;
        const int M = noise.multipath_samples;
        const int side = std::max(1, static_cast<int>(std::lround(std::sqrt(double(M)))));
        double ind_re = 0, ind_im = 0, ind_amp = 0;
        for (int k = 0; k < M; ++k) {
          // Stratified cosine-weighted hemisphere sample (Malley's method), rotated per pixel.
          const double su = ((k % side) + 0.5) / side, sv = (((k / side) % side) + 0.5) / side;
          const double rr = std::sqrt(su), phi = 2.0 * M_PI * sv + rot + k * 2.399963;
          const float lx = static_cast<float>(rr * std::cos(phi)), ly = static_cast<float>(rr * std::sin(phi));
          const float lz = static_cast<float>(std::sqrt(std::max(0.0, 1.0 - su)));
          const Eigen::Vector3f w = (lx * ta + ly * tb + lz * np).normalized();
          RTCRayHit q{};
          const Eigen::Vector3f org = p + 1e-4f * np;
          q.ray.org_x = org.x();
          q.ray.org_y = org.y();
          q.ray.org_z = org.z();
          q.ray.dir_x = w.x();
          q.ray.dir_y = w.y();
          q.ray.dir_z = w.z();
          q.ray.tnear = 1e-4f;
          q.ray.tfar = kInf;
          q.ray.mask = 0xFFFFFFFFu;
          q.hit.geomID = RTC_INVALID_GEOMETRY_ID;
          rtcIntersect1(sc.scene, &ctx1, &q);
          if (q.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
          const TriangleInfo& tq = sc.triangles[q.hit.primID];
          const float s_pq = q.ray.tfar;
          const Eigen::Vector3f qp = org + s_pq * w;
          const Eigen::Vector3f to_cam = o - qp;
          const float rq = to_cam.norm();
          if (!(rq > 1e-3f)) continue;
          const Eigen::Vector3f wq = to_cam / rq;
          // q must face both the camera (to be lit) and p (to light it): same side of q's plane.
          const float side_cam = tq.normal.dot(wq), side_p = -tq.normal.dot(w);
          if (side_cam * side_p <= 0) continue;
          const double cos_q = std::abs(side_cam);
          // Is q lit by (and visible from) the camera? Shadow ray towards the camera.
          RTCRay sh{};
          sh.org_x = qp.x() + 1e-4f * wq.x();
          sh.org_y = qp.y() + 1e-4f * wq.y();
          sh.org_z = qp.z() + 1e-4f * wq.z();
          sh.dir_x = wq.x();
          sh.dir_y = wq.y();
          sh.dir_z = wq.z();
          sh.tnear = 1e-4f;
          sh.tfar = rq - 2e-3f;
          sh.mask = 0xFFFFFFFFu;
          rtcOccluded1(sc.scene, &ctx1, &sh);
          if (sh.tfar < 0) continue;  // Embree marks an occluded ray with tfar = -inf
          const double a = noise.multipath_gain * sn.amplitude_at_1m * rho_p * sensor.reflectivity_of(tq.cls) * cos_q /
                           (double(rq) * rq) / M;
          const double ph = k_phase * 0.5 * (double(rq) + s_pq + dp);
          ind_re += a * std::cos(ph);
          ind_im += a * std::sin(ph);
          ind_amp += a;
        }
        re += ind_re;
        im += ind_im;
        amp_sum += ind_amp;
        if (ind_amp > 0.01 * direct_amp) flags |= kMultipath;
      }

      // Shot noise in electrons: σ per phasor component = √((A + B)·g) / k electrons.
      if (noise.shot_noise) {
        const double sigma_counts = std::sqrt((amp_sum + sn.background) * g) / (sn.contrast * g);
        double n1, n2;
        rng.normal2(n1, n2);
        re += sigma_counts * n1;
        im += sigma_counts * n2;
      }
      const double amplitude = std::hypot(re, im);
      img.amplitude[pix] = static_cast<float>(amplitude);
      img.flags[pix] = flags;
      if (amplitude < sn.min_amplitude || !(amplitude > 0)) continue;  // below the noise floor: invalid

      double phase = std::atan2(im, re);
      if (phase < 0) phase += 2.0 * M_PI;
      double range = phase / k_phase;                    // in [0, c/(2f)): the phase wraps
      const double reference = weighted_d / direct_amp;  // amplitude-weighted truth of the pixel
      const double wraps = std::round((reference - range) / ambiguity);
      if (!noise.wrapping) {
        range += wraps * ambiguity;  // restore the wrap count from the truth
      } else if (wraps >= 1) {
        img.flags[pix] |= kWrapped;
        frame.wraps[pix] = static_cast<std::int8_t>(std::min(wraps, 127.0));
      }
      if (noise.wiggling) range += sn.wiggling_amplitude * std::sin(4.0 * phase);
      if (noise.fixed_pattern) {
        // Fixed per pixel and sensor, independent of the frame seed.
        Rng fp(hash64(pix + 0xF1ED5EEDull));
        double f1, f2;
        fp.normal2(f1, f2);
        range += sn.fixed_pattern_sigma * f1;
      }
      img.confidence[pix] = static_cast<float>(sensor.confidence(amplitude));
      img.set_range(pix, static_cast<float>(range));
    }
  }
  return frame;
}

}  // namespace bimloc::survey
