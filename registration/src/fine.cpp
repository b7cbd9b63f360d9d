#include "bimloc/registration/fine.h"

#include <Eigen/Dense>
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <unordered_set>

namespace bimloc::registration {

void FineOptions::check() const {
  if (first_level < 0) throw std::invalid_argument("FineOptions: first_level must be >= 0");
  if (last_level < -1) throw std::invalid_argument("FineOptions: last_level must be >= -1");
  if (max_iterations < 1) throw std::invalid_argument("FineOptions: max_iterations must be >= 1");
  if (!(rotation_tolerance > 0) || !(translation_tolerance > 0) || !(significance_tolerance >= 0))
    throw std::invalid_argument("FineOptions: tolerances must be > 0 (significance_tolerance >= 0)");
  if (!(kernel_scale > 0) || !(max_distance > 0))
    throw std::invalid_argument("FineOptions: kernel_scale, max_distance > 0");
  if (!(ambiguity_range_m >= 0 && ambiguity_range_m < 1e4) || max_wraps < 0 || max_wraps > 8)
    throw std::invalid_argument("FineOptions: ambiguity_range_m in [0, 1e4) m, max_wraps in [0, 8]");
  if (!(min_normal_cos >= -1 && min_normal_cos < 1))
    throw std::invalid_argument("FineOptions: min_normal_cos in [-1, 1)");
  if (!(inlier_distance > 0)) throw std::invalid_argument("FineOptions: inlier_distance must be > 0");
  if (!(error_correlation_m >= 0)) throw std::invalid_argument("FineOptions: error_correlation_m must be >= 0");
  if (min_correspondences < 6) throw std::invalid_argument("FineOptions: min_correspondences must be >= 6");
  if (!(noise_reference_range >= 0)) throw std::invalid_argument("FineOptions: noise_reference_range must be >= 0");
  if (!(min_translation_constraint >= 0 && min_translation_constraint < 1))
    throw std::invalid_argument("FineOptions: min_translation_constraint in [0, 1)");
  if (!(prior_rotation_sigma >= 0) || !(prior_translation_sigma >= 0))
    throw std::invalid_argument("FineOptions: prior sigmas must be >= 0");
  if ((prior_rotation_sigma > 0) != (prior_translation_sigma > 0))
    throw std::invalid_argument("FineOptions: give both prior sigmas or neither");
  if (threads < 0) throw std::invalid_argument("FineOptions: threads must be >= 0");
}

double point_to_plane_residual(const Eigen::Isometry3d& T, const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                               const Eigen::Vector3d& n, Eigen::Matrix<double, 1, 6>* J) {
  const Eigen::Vector3d pb = T * p;
  if (J) {
    J->head<3>() = pb.cross(n).transpose();  // d/dw of n · (exp([w]x) pb) at w = 0
    J->tail<3>() = n.transpose();
  }
  return n.dot(pb - q);
}

namespace {

struct Accumulator {
  Matrix6d H = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  double sum_sq_inliers = 0;
  int correspondences = 0;
  int inliers = 0;
  void add(const Accumulator& o) {
    H += o.H;
    b += o.b;
    sum_sq_inliers += o.sum_sq_inliers;
    correspondences += o.correspondences;
    inliers += o.inliers;
  }
};

// Best surfel for one point: smallest |r| among those whose normal agrees with the frame normal.
struct Match {
  const Surfel* surfel = nullptr;
  float r = 0;
};

// A surfel facing away from the sensor cannot have been seen (the far side of a wall); a point with
// a normal (nb non-zero) must also agree with the surfel's. Points without one (not planar, see
// PreprocessOptions::keep_all) are matched by the visibility test and the distance alone.
Match associate(const SurfelMap& map, int level, const Eigen::Vector3f& pb, const Eigen::Vector3f& nb,
                const Eigen::Vector3f& sensor_in_building, float min_cos, float gate) {
  Match m;
  float best = gate;
  const float half_voxel = static_cast<float>(0.5 * map.voxel_size(level));
  const bool has_normal = nb.squaredNorm() > 0.25f;
  map.for_each_near(level, pb, [&](const Surfel& s) {
    if (s.normal.dot(sensor_in_building - s.mean) <= 0.0f) return;
    if (has_normal && s.normal.dot(nb) < min_cos) return;
    const Eigen::Vector3f d = pb - s.mean;
    const float r = s.normal.dot(d);
    const float lateral2 = d.squaredNorm() - r * r;
    const float reach = 2.0f * s.radius + half_voxel;
    if (lateral2 > reach * reach) return;
    if (std::abs(r) < best) {
      best = std::abs(r);
      m.surfel = &s;
      m.r = r;
    }
  });
  return m;
}

Accumulator linearize(const SurfelMap& map, int level, const FramePoints& frame, const Eigen::Isometry3d& T,
                      const FineOptions& o, double c, double gate) {
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  const float c2 = static_cast<float>(c * c);
  const float inlier = static_cast<float>(o.inlier_distance);
  const double inv_ref2 = o.noise_reference_range > 0 ? 1.0 / (o.noise_reference_range * o.noise_reference_range) : 0.0;
  const float ambiguity = static_cast<float>(o.ambiguity_range_m);
  const int wraps = ambiguity > 0 ? o.max_wraps : 0;
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, frame.size(), 256), Accumulator{},
      [&](const tbb::blocked_range<std::size_t>& range, Accumulator acc) {
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
          Eigen::Vector3f pb = R * frame.points[i] + t;
          const Eigen::Vector3f nb = R * frame.normals[i];
          Match m = associate(map, level, pb, nb, t, static_cast<float>(o.min_normal_cos), static_cast<float>(gate));
          // Phase wrapping (FineOptions::ambiguity_range_m): the point may belong k ranges farther.
          const float range = wraps > 0 && !m.surfel ? frame.points[i].norm() : 0.0f;
          float unwrapped_range = 0;  // the range it was matched at, when farther than read
          for (int k = 1; !m.surfel && k <= wraps && range > 0; ++k) {
            const Eigen::Vector3f pb_k = R * (frame.points[i] * ((range + k * ambiguity) / range)) + t;
            m = associate(map, level, pb_k, nb, t, static_cast<float>(o.min_normal_cos), static_cast<float>(gate));
            if (m.surfel) pb = pb_k, unwrapped_range = range + k * ambiguity;
          }
          if (!m.surfel) continue;
          const Eigen::Vector3d n = m.surfel->normal.cast<double>();
          Eigen::Matrix<double, 1, 6> J;
          J.head<3>() = pb.cast<double>().cross(n).transpose();
          J.tail<3>() = n.transpose();
          const double r = m.r;
          double w = std::pow(c2 / (c2 + r * r), 2.0);  // Geman-McClure IRLS weight
          if (inv_ref2 > 0) {
            const double d2 =
                unwrapped_range > 0 ? double(unwrapped_range) * unwrapped_range : frame.points[i].squaredNorm();
            const double q = d2 * inv_ref2;  // the noise of the range the point lies at, not the one read
            w /= 1.0 + q * q;                // range-dependent noise (FineOptions::noise_reference_range)
          }
          acc.H.noalias() += w * J.transpose() * J;
          acc.b.noalias() += w * J.transpose() * r;
          acc.correspondences += 1;
          if (std::abs(m.r) < inlier) {
            acc.inliers += 1;
            acc.sum_sq_inliers += r * r;
          }
        }
        return acc;
      },
      [](Accumulator a, const Accumulator& b) {
        a.add(b);
        return a;
      });
}

// The prior's normal-equation terms at T, in data units (× sigma_data²). Errors: e_w = log(R R_p^T)
// (rotation vector), e_t = t - t_p (camera position). Under the left update (omega, v) to first
// order: de_w = omega, de_t = v - [t]x omega.
void add_prior(const Eigen::Isometry3d& T, const Eigen::Isometry3d& prior, const FineOptions& o, double sigma_data,
               Matrix6d* H, Vector6d* b) {
  const Eigen::AngleAxisd aa(T.linear() * prior.linear().transpose());
  const Eigen::Vector3d e_w = aa.angle() * aa.axis();
  const Eigen::Vector3d e_t = T.translation() - prior.translation();
  const double lw = sigma_data * sigma_data / (o.prior_rotation_sigma * o.prior_rotation_sigma);
  const double lt = sigma_data * sigma_data / (o.prior_translation_sigma * o.prior_translation_sigma);
  Eigen::Matrix<double, 3, 6> Jw = Eigen::Matrix<double, 3, 6>::Zero(), Jt = Eigen::Matrix<double, 3, 6>::Zero();
  Jw.leftCols<3>().setIdentity();
  const Eigen::Vector3d t = T.translation();
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  Jt.leftCols<3>() = -tx;
  Jt.rightCols<3>().setIdentity();
  *H += lw * Jw.transpose() * Jw + lt * Jt.transpose() * Jt;
  *b += lw * Jw.transpose() * e_w + lt * Jt.transpose() * e_t;
}

}  // namespace

FineResult align_fine(const SurfelMap& map, const FramePoints& frame, const Eigen::Isometry3d& initial,
                      const FineOptions& o) {
  o.check();
  FineResult res;
  res.building_from_sensor = initial;
  if (map.empty()) {
    res.reason = "the model map is empty";
    return res;
  }
  if (frame.size() < static_cast<std::size_t>(o.min_correspondences)) {
    res.reason = "too few frame points (" + std::to_string(frame.size()) + ")";
    return res;
  }
  const int last = o.last_level < 0 ? map.levels() - 1 : std::min(o.last_level, map.levels() - 1);
  const int first = std::min(o.first_level, last);
  const bool have_prior = o.prior_translation_sigma > 0;
  auto run = [&] {
    Eigen::Isometry3d T = initial;
    bool converged = false;
    Accumulator acc;
    for (int level = first; level <= last; ++level) {
      const double size = map.voxel_size(level);
      const double c = o.kernel_scale * size;
      const double gate = o.max_distance * size;
      converged = false;
      for (int it = 0; it < o.max_iterations; ++it) {
        acc = linearize(map, level, frame, T, o, c, gate);
        res.iterations += 1;
        if (acc.correspondences < o.min_correspondences) {
          res.reason = "only " + std::to_string(acc.correspondences) + " correspondences at voxel size " +
                       std::to_string(size) + " m";
          res.building_from_sensor = T;
          return;
        }
        // Small Levenberg damping keeps unobservable directions (one wall and the floor) in place
        // instead of letting them drift; it does not bias observable ones noticeably.
        Matrix6d H = acc.H;
        Vector6d b = acc.b;
        if (have_prior) add_prior(T, initial, o, c, &H, &b);
        H.diagonal().array() += 1e-6 * (H.trace() / 6.0 + 1e-9);
        const Vector6d delta = -H.ldlt().solve(b);
        if (!delta.allFinite()) {
          res.reason = "singular normal equations";
          res.building_from_sensor = T;
          return;
        }
        T = left_update(delta, T);
        const double significance = delta.dot(acc.H * delta) / (c * c);
        if ((delta.head<3>().norm() < o.rotation_tolerance && delta.tail<3>().norm() < o.translation_tolerance) ||
            significance < o.significance_tolerance) {
          converged = true;
          break;
        }
      }
    }
    // Final statistics at the finest level, at the final pose.
    acc =
        linearize(map, last, frame, T, o, o.kernel_scale * map.voxel_size(last), o.max_distance * map.voxel_size(last));
    res.building_from_sensor = T;
    res.inliers = acc.inliers;
    res.rmse = acc.inliers > 0 ? std::sqrt(acc.sum_sq_inliers / acc.inliers) : 0.0;
    // Covariance of the estimate from the Gauss-Newton Hessian: sigma² (J^T W J)^-1 with sigma the
    // inlier rmse.
    const double sigma2 = std::max(res.rmse * res.rmse, 1e-8);
    // Neighbouring points share their range error (multipath and wiggling are smooth over a wall,
    // the model's own error too): the data hold about one independent error per occupied cell of
    // that size, not one per point, so their information is divided by the points per cell. The
    // prior's is not.
    double points_per_cell = 1;
    if (o.error_correlation_m > 0 && acc.inliers > 0) {
      std::unordered_set<std::uint64_t> cells;
      const double inv = 1.0 / o.error_correlation_m;
      const auto cell = [&](float v) { return static_cast<int>(std::floor(v * inv)); };
      cells.reserve(frame.size());
      for (const Eigen::Vector3f& p : frame.points) cells.insert(SurfelMap::key(cell(p.x()), cell(p.y()), cell(p.z())));
      points_per_cell = std::max(1.0, static_cast<double>(acc.inliers) / static_cast<double>(cells.size()));
    }
    Matrix6d H_total = acc.H / points_per_cell;
    if (have_prior) {
      // In units of the data weighed by the rmse: prior terms scaled by rmse² / σ_prior².
      Vector6d unused = Vector6d::Zero();
      add_prior(T, initial, o, std::sqrt(sigma2), &H_total, &unused);
    }
    Eigen::JacobiSVD<Matrix6d> svd(H_total, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Vector6d inv_s = Vector6d::Zero();
    for (int i = 0; i < 6; ++i) {
      const double s = svd.singularValues()(i);
      inv_s(i) = s > 1e-9 * svd.singularValues()(0) ? 1.0 / s : 1e6;
    }
    res.covariance = sigma2 * svd.matrixV() * inv_s.asDiagonal() * svd.matrixU().transpose();
    {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(acc.H.bottomRightCorner<3, 3>());
      res.translation_constraint = es.eigenvalues()(0) / std::max(1, acc.correspondences);
      res.weakest_direction = es.eigenvectors().col(0);
    }
    if (res.translation_constraint < o.min_translation_constraint && have_prior && converged) {
      res.status = Status::ok;  // the prior holds the weakest direction; the covariance says how loosely
      res.held_by_prior = true;
      std::ostringstream os;
      os.precision(2);
      os << "the frame does not constrain the translation along (" << res.weakest_direction.x() << ", "
         << res.weakest_direction.y() << ", " << res.weakest_direction.z() << "): held by the prior";
      res.reason = os.str();
    } else if (res.translation_constraint < o.min_translation_constraint) {
      res.status = Status::failed;
      std::ostringstream os;
      os.precision(2);
      os << "degenerate: the frame does not constrain the translation along (" << res.weakest_direction.x() << ", "
         << res.weakest_direction.y() << ", " << res.weakest_direction.z() << ") (constraint "
         << res.translation_constraint << " < " << o.min_translation_constraint << ")";
      res.reason = os.str();
    } else if (!converged) {
      res.status = Status::failed;
      res.reason = "not converged after " + std::to_string(o.max_iterations) + " iterations at the finest level";
    } else {
      res.status = Status::ok;
    }
  };
  if (o.threads > 0) {
    tbb::task_arena arena(o.threads);
    arena.execute(run);
  } else {
    run();
  }
  return res;
}

}  // namespace bimloc::registration
