// ToF simulator: primary rays in packets of 16 (Embree rtcIntersect16), the phasor model of
// simulate.h per pixel, then one-bounce multipath between the patches the camera sees.
#include "bimloc/survey/tof/simulate.h"

#include <nlohmann/json.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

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

// cos and sin of x (the phases here, under 100 rad) to 1e-5, with no branch and no call, so that a loop of them
// vectorises: x reduced to θ in [−π, π], then cos θ = 1 − 2 sin²(θ/2), sin θ = 2 sin(θ/2) cos(θ/2)
// from the Taylor series of θ/2 in [−π/2, π/2] (terms to the 11th and 12th power).
inline void fast_cos_sin(float x, float* c, float* s) {
  constexpr float kInvTwoPi = 0.159154943f, kRound = 12582912.0f;  // 1.5 · 2^23: adding it rounds to an integer
  const float turns = x * kInvTwoPi;
  const float nearest = (turns + kRound) - kRound;
  const float h = (turns - nearest) * static_cast<float>(M_PI);  // θ/2
  const float h2 = h * h;
  const float sh =
      h * (1.0f +
           h2 * (-1.0f / 6 + h2 * (1.0f / 120 + h2 * (-1.0f / 5040 + h2 * (1.0f / 362880 + h2 * (-1.0f / 39916800))))));
  const float ch =
      1.0f +
      h2 * (-0.5f + h2 * (1.0f / 24 +
                          h2 * (-1.0f / 720 + h2 * (1.0f / 40320 + h2 * (-1.0f / 3628800 + h2 * (1.0f / 479001600))))));
  *c = 1.0f - 2.0f * sh * sh;
  *s = 2.0f * sh * ch;
}

// A pixel between the two passes: its direct phasor and its centre hit.
struct PixelState {
  double re = 0, im = 0, amp = 0, direct_amp = 0, reference = 0;
  std::uint8_t flags = 0;
  bool hit = false;                        // some sub-sample returned: the pixel gets a reading
  float centre = kInf;                     // centre-ray range (kInf: that ray missed, so no bounce ends here)
  Eigen::Vector3f x{0, 0, 0}, n{0, 0, 1};  // centre hit and its normal towards the camera, building frame
  float rho = 0, cos_cam = 0;              // reflectivity; cosine of incidence of the camera's light
};

// The lit patches as arrays, so that the sum over them runs in vector registers.
struct PatchArrays {
  std::vector<float> x, y, z, nx, ny, nz, weight, area, re, im;  // place, normal, ρ·Ω, ΔA, exp(i·k·r_q/2)
};

// Each patch's indirect phasor at the point x (normal n), before the factor of the point's own leg:
// a hidden patch (seen 0) or one facing away contributes zero. Branch-free and on plain arrays, so
// that it vectorises.
void one_bounce_terms(const PatchArrays& pa, std::size_t np, const Eigen::Vector3f& x, const Eigen::Vector3f& n,
                      const std::uint8_t* __restrict seen, float k_half, float* __restrict out_re,
                      float* __restrict out_im, float* __restrict out_amp) {
  const float* __restrict qx = pa.x.data();
  const float* __restrict qy = pa.y.data();
  const float* __restrict qz = pa.z.data();
  const float* __restrict qnx = pa.nx.data();
  const float* __restrict qny = pa.ny.data();
  const float* __restrict qnz = pa.nz.data();
  const float* __restrict weight = pa.weight.data();
  const float* __restrict area = pa.area.data();
  const float* __restrict qre = pa.re.data();
  const float* __restrict qim = pa.im.data();
  const float px = x.x(), py = x.y(), pz = x.z(), pnx = n.x(), pny = n.y(), pnz = n.z();
  constexpr float kPi = static_cast<float>(M_PI);
  for (std::size_t j = 0; j < np; ++j) {
    const float dx = qx[j] - px, dy = qy[j] - py, dz = qz[j] - pz;
    const float s2 = std::max(dx * dx + dy * dy + dz * dz, 1e-6f);
    const float s = std::sqrt(s2);
    const float cp = std::max(0.0f, (pnx * dx + pny * dy + pnz * dz) / s);
    const float cq = std::max(0.0f, -(qnx[j] * dx + qny[j] * dy + qnz[j] * dz) / s);
    const float a = static_cast<float>(seen[j]) * weight[j] * cp * cq / (kPi * s2 + area[j]);
    float cs, sn;
    fast_cos_sin(k_half * s, &cs, &sn);
    out_re[j] = a * (qre[j] * cs - qim[j] * sn);
    out_im[j] = a * (qre[j] * sn + qim[j] * cs);
    out_amp[j] = a;
  }
}

// One-bounce multipath over the camera's own view. The illumination shares the camera's centre and
// field of view, so the surfaces the camera lights are exactly the ones it sees, and a patch of them
// is a block of pixels. A patch q of solid angle Ω_q (from the camera) and reflectivity ρ_q returns
// the radiance L_q·ΔA_q = ρ_q · I · Ω_q / π whatever its range, so the camera's light reflected once
// by q and then by p reaches p's pixel with the amplitude
//   a_pq = A1 · ρ_p · ρ_q · Ω_q · cos θ_p · cos θ_q / (π s² + ΔA_q)
// (A1 = C·I/π, the direct return of ρ = 1 at 1 m; θ_p, θ_q the angles of the segment p–q, length s,
// to the two normals; π s² + ΔA_q is the point-to-disc form factor's denominator, which keeps a patch
// beside p finite) along the path r_q + s + r_p. Summed over patches that face each other and see
// each other, Σ ΔA_q cos θ_p cos θ_q / (π s² + ΔA_q) is p's view factor of the lit surfaces (≤ 1),
// so the indirect amplitude never exceeds ρ_p times the brightest direct return of a patch.
// Light leaving the field of view (and everything it lights) is not simulated.
void add_one_bounce(const Scene::Impl& sc, const SensorModel& sensor, const NoiseOptions& noise,
                    std::vector<PixelState>& state) {
  const core::PinholeCamera& K = sensor.camera;
  const int W = K.width, H = K.height;
  const double k_half = 2.0 * M_PI * sensor.modulation_frequency / kSpeedOfLight;  // rad per m of path
  const double a1 = sensor.noise.amplitude_at_1m * noise.multipath_gain;
  const int stride = std::max(1, static_cast<int>(std::lround(std::sqrt(double(W) * H / noise.multipath_samples))));
  const int bw = (W + stride - 1) / stride, bh = (H + stride - 1) / stride;
  auto pixel_solid_angle = [&](int u, int v) {
    const double x = (u - K.cx) / K.fx, y = (v - K.cy) / K.fy, l2 = x * x + y * y + 1.0;
    return 1.0 / (K.fx * K.fy * l2 * std::sqrt(l2));
  };

  struct Patch {
    Eigen::Vector3f x, n;
    double weight;  // ρ_q · Ω_q
    double area;    // ΔA_q, m²
    double re, im;  // exp(i·k·r_q/2), the leg camera → q
  };
  std::vector<Patch> patches;
  // Each block's centre pixel, where it has a hit: the patch's place and the block's visibility origin.
  std::vector<const PixelState*> block_centre(static_cast<std::size_t>(bw) * bh, nullptr);
  for (int bv = 0; bv < bh; ++bv) {
    for (int bu = 0; bu < bw; ++bu) {
      const int u0 = bu * stride, v0 = bv * stride;
      const int u1 = std::min(W, u0 + stride), v1 = std::min(H, v0 + stride);
      const PixelState& c = state[static_cast<std::size_t>((v0 + v1 - 1) / 2) * W + (u0 + u1 - 1) / 2];
      if (!(c.centre < kInf)) continue;
      block_centre[static_cast<std::size_t>(bv) * bw + bu] = &c;
      if (!(c.rho > 0)) continue;
      double omega = 0;  // the block's returning pixels, all taken to lie where its centre does
      for (int v = v0; v < v1; ++v)
        for (int u = u0; u < u1; ++u)
          if (state[static_cast<std::size_t>(v) * W + u].centre < kInf) omega += pixel_solid_angle(u, v);
      const double r = c.centre;
      patches.push_back({c.x, c.n, c.rho * omega, omega * r * r / std::max(0.05f, c.cos_cam), std::cos(k_half * r),
                         std::sin(k_half * r)});
    }
  }
  if (patches.empty()) return;

  // Visibility between p and each patch: one occlusion ray per pair from a block's centre pixel, shared by
  // the block's pixels on the same plane; the others (edges, small objects) cast their own.
  const std::size_t np = patches.size();
  auto visibility = [&](const Eigen::Vector3f& x, const Eigen::Vector3f& n, std::vector<std::uint8_t>& out) {
    RTCIntersectContext ctx;  // one per call: the calls run in parallel
    rtcInitIntersectContext(&ctx);
    out.assign(np, 0);
    for (std::size_t j = 0; j < np; ++j) {
      const Eigen::Vector3f d = patches[j].x - x;
      const float s = d.norm();
      if (!(s > 1e-3f) || n.dot(d) <= 0 || patches[j].n.dot(d) >= 0) continue;
      RTCRay ray{};
      const Eigen::Vector3f org = x + 1e-4f * n;
      const Eigen::Vector3f w = d / s;
      ray.org_x = org.x();
      ray.org_y = org.y();
      ray.org_z = org.z();
      ray.dir_x = w.x();
      ray.dir_y = w.y();
      ray.dir_z = w.z();
      ray.tnear = 1e-4f;
      ray.tfar = s - 2e-3f;
      ray.mask = 0xFFFFFFFFu;
      rtcOccluded1(sc.scene, &ctx, &ray);
      out[j] = ray.tfar >= 0 ? 1 : 0;  // Embree marks an occluded ray with tfar = -inf
    }
  };
  // Blocks, then rows, in parallel: each pixel's sum reads only the patches and writes only its own state.
  std::vector<std::vector<std::uint8_t>> block_vis(block_centre.size());
  tbb::parallel_for(std::size_t{0}, block_centre.size(), [&](std::size_t b) {
    if (block_centre[b]) visibility(block_centre[b]->x, block_centre[b]->n, block_vis[b]);
  });

  PatchArrays pa;
  for (std::vector<float>* v : {&pa.x, &pa.y, &pa.z, &pa.nx, &pa.ny, &pa.nz, &pa.weight, &pa.area, &pa.re, &pa.im})
    v->resize(np);
  for (std::size_t j = 0; j < np; ++j) {
    const Patch& q = patches[j];
    pa.x[j] = q.x.x(), pa.y[j] = q.x.y(), pa.z[j] = q.x.z();
    pa.nx[j] = q.n.x(), pa.ny[j] = q.n.y(), pa.nz[j] = q.n.z();
    pa.weight[j] = static_cast<float>(q.weight), pa.area[j] = static_cast<float>(q.area);
    pa.re[j] = static_cast<float>(q.re), pa.im[j] = static_cast<float>(q.im);
  }
  const float k_half_f = static_cast<float>(k_half);

  tbb::parallel_for(0, H, [&](int v) {
    std::vector<std::uint8_t> own;
    std::vector<float> t_re(np), t_im(np), t_amp(np);
    for (int u = 0; u < W; ++u) {
      PixelState& p = state[static_cast<std::size_t>(v) * W + u];
      if (!(p.centre < kInf) || !(p.rho > 0)) continue;
      const std::size_t b = static_cast<std::size_t>(v / stride) * bw + u / stride;
      const PixelState* c = block_centre[b];
      const std::vector<std::uint8_t>* vis = &own;
      if (c != nullptr && c->n.dot(p.n) > 0.999f && std::abs(c->n.dot(p.x - c->x)) < 0.01f)
        vis = &block_vis[b];
      else
        visibility(p.x, p.n, own);
      one_bounce_terms(pa, np, p.x, p.n, vis->data(), k_half_f, t_re.data(), t_im.data(), t_amp.data());
      double sum_re = 0, sum_im = 0, sum_amp = 0;
      for (std::size_t j = 0; j < np; ++j) sum_re += t_re[j], sum_im += t_im[j], sum_amp += t_amp[j];
      if (sum_amp <= 0) continue;
      const double scale = a1 * p.rho;
      const double cr = std::cos(k_half * p.centre), sr = std::sin(k_half * p.centre);
      p.re += scale * (sum_re * cr - sum_im * sr);
      p.im += scale * (sum_re * sr + sum_im * cr);
      p.amp += scale * sum_amp;
      if (scale * sum_amp > 0.01 * p.direct_amp) p.flags |= kMultipath;
    }
  });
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
  if (multipath_samples < 1 || multipath_samples > 4096)
    throw std::invalid_argument("NoiseOptions: multipath_samples must be 1..4096");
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

  // The pixel's phasor to its reading: shot noise, amplitude floor, phase wrapping, cyclic error,
  // fixed pattern. `reference` is the amplitude-weighted truth of the pixel (for the wrap count).
  auto finish = [&](std::size_t pix, double re, double im, double amp_sum, double reference, std::uint8_t flags) {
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
    if (amplitude < sn.min_amplitude || !(amplitude > 0)) return;  // below the noise floor: invalid

    double phase = std::atan2(im, re);
    if (phase < 0) phase += 2.0 * M_PI;
    double range = phase / k_phase;  // in [0, c/(2f)): the phase wraps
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
  };
  // Each pixel's direct phasor and centre hit, rows in parallel (rays and shading only); the noise
  // (one random sequence in pixel order) and the one bounce follow once every pixel is known, so a
  // seed gives the same frame whatever the number of threads.
  std::vector<PixelState> state(static_cast<std::size_t>(W) * H);
  tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rows) {
    std::vector<Eigen::Vector3f> dir(row_rays);  // building frame, unit
    std::vector<float> dist(row_rays);
    std::vector<unsigned> prim(row_rays);
    std::vector<double> sub_amp(static_cast<std::size_t>(ns)), sub_d(static_cast<std::size_t>(ns));
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    for (int v = rows.begin(); v != rows.end(); ++v) {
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

        // The one bounce is added below, once every pixel's hit is known.
        {
          PixelState& st = state[pix];
          st.re = re;
          st.im = im;
          st.amp = amp_sum;
          st.reference = weighted_d / direct_amp;
          st.flags = flags;
          st.hit = true;
          st.direct_amp = direct_amp;
          if (dist[centre] < kInf) {
            const TriangleInfo& tp = sc.triangles[prim[centre]];
            Eigen::Vector3f np = tp.normal;
            if (np.dot(dir[centre]) > 0) np = -np;  // face the camera
            st.centre = dist[centre];
            st.x = o + dist[centre] * dir[centre];
            st.n = np;
            st.rho = static_cast<float>(sensor.reflectivity_of(tp.cls));
            st.cos_cam = static_cast<float>(std::abs(tp.normal.dot(dir[centre])));
          }
        }
      }
    }
  });
  if (noise.multipath) add_one_bounce(sc, sensor, noise, state);
  for (std::size_t pix = 0; pix < state.size(); ++pix) {
    const PixelState& st = state[pix];
    if (st.hit) finish(pix, st.re, st.im, st.amp, st.reference, st.flags);
  }
  return frame;
}

}  // namespace bimloc::survey
