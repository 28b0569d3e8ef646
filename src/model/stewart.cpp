/// @file stewart.cpp
/// Kinematics of the 6-UPS Stewart platform. Everything here works on fixed-size Eigen objects so
/// that every per-tick method is allocation-free (checked by test_stewart's allocation test).

#include "dockhil/model/stewart.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/QR>
#include <Eigen/SVD>

namespace dockhil::model {

namespace {

/// Largest Newton step accepted per iteration; keeps a poor initial guess from jumping into the
/// mirrored (top-below-base) assembly mode. Never active near convergence.
constexpr double kMaxStepTranslationM = 0.25;
constexpr double kMaxStepRotationRad = 0.25;

/// FkTracker: chord steps allowed before Newton takes over, the contraction a chord step must
/// reach to go on (else Newton), and the chord steps after which the Jacobian is refreshed.
constexpr int kMaxChordSteps = 6;
constexpr double kChordContraction = 0.3;
constexpr int kRefreshAfterChordSteps = 2;

/// Unit quaternion as a rotation matrix; a non-unit (but finite, non-zero) quaternion is
/// normalised first so that callers' rounding drift never scales leg lengths.
Mat3 rotationOf(const Quat& q) { return q.normalized().toRotationMatrix(); }

/// Leg lengths and, optionally, the Jacobian in one pass (shares R b_i and the leg vectors).
void legLengthsAndJacobian(const StewartGeometry& g, const Vec3& p, const Mat3& R, LegVector& lengths,
                           Mat6* jacobian) {
  for (int i = 0; i < kNumLegs; ++i) {
    const LegGeometry& leg = g.legs[static_cast<std::size_t>(i)];
    const Vec3 rb = R * leg.top_anchor_m;
    const Vec3 d = p + rb - leg.base_anchor_m;
    const double len = d.norm();
    lengths(i) = len;
    if (jacobian != nullptr) {
      const Vec3 n = d / len;
      jacobian->block<1, 3>(i, 0) = n.transpose();
      jacobian->block<1, 3>(i, 3) = rb.cross(n).transpose();
    }
  }
}

/// The Newton/chord update of a pose by delta = [dp; dw] (w in the base frame, from the left),
/// with the step limits that keep a poor guess out of the mirrored assembly mode.
void applyStep(Vec6 delta, Vec3& p, Quat& q) {
  const double scale = std::min({1.0, kMaxStepTranslationM / std::max(delta.head<3>().norm(), 1e-300),
                                 kMaxStepRotationRad / std::max(delta.tail<3>().norm(), 1e-300)});
  delta *= scale;
  p += delta.head<3>();
  q = (quatFromRotationVector(delta.tail<3>()) * q).normalized();
}

/// ||J^-1||_F by Gauss-Jordan elimination with partial pivoting on [J | I], held row-major so
/// that every row operation runs over contiguous doubles (Eigen's LU inverse goes through its
/// dynamic-size kernels here, and row operations on a column-major Mat6 are strided); +inf when
/// a pivot vanishes. The left half's columns before c are already eliminated at step c and are
/// not touched again.
double inverseFrobeniusNorm(const Mat6& J) {
  constexpr int n = kNumLegs, w = 2 * kNumLegs;
  alignas(16) double m[n][w];
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      m[r][c] = J(r, c);
      m[r][n + c] = r == c ? 1.0 : 0.0;
    }
  }
  for (int c = 0; c < n; ++c) {
    int pivot = c;
    double best = std::abs(m[c][c]);
    for (int r = c + 1; r < n; ++r) {
      const double v = std::abs(m[r][c]);
      if (v > best) {
        best = v;
        pivot = r;
      }
    }
    if (!(best > 0.0)) return std::numeric_limits<double>::infinity();
    if (pivot != c) {
      for (int k = 0; k < w; ++k) std::swap(m[c][k], m[pivot][k]);
    }
    const double d = 1.0 / m[c][c];
    for (int k = c; k < w; ++k) m[c][k] *= d;
    for (int r = 0; r < n; ++r) {
      if (r == c) continue;
      const double f = m[r][c];
      for (int k = c; k < w; ++k) m[r][k] -= f * m[c][k];
    }
  }
  double sum = 0.0;
  for (int r = 0; r < n; ++r) {
    for (int k = n; k < w; ++k) sum += m[r][k] * m[r][k];
  }
  return std::sqrt(sum);
}

}  // namespace

const char* toString(LimitKind kind) {
  switch (kind) {
    case LimitKind::kNone:
      return "none";
    case LimitKind::kMinLength:
      return "min_length";
    case LimitKind::kMaxLength:
      return "max_length";
    case LimitKind::kVelocity:
      return "velocity";
    case LimitKind::kSingular:
      return "singular";
    case LimitKind::kNonFinite:
      return "non_finite";
  }
  return "unknown";
}

StewartKinematics::StewartKinematics(StewartGeometry geometry) : geometry_(std::move(geometry)) {}

LegVector StewartKinematics::inverse(const Pose& top_in_base) const {
  LegVector lengths;
  legLengthsAndJacobian(geometry_, top_in_base.position_m, rotationOf(top_in_base.orientation), lengths,
                        nullptr);
  return lengths;
}

LegVector StewartKinematics::inverseRates(const Pose& top_in_base, const Twist& top_twist_in_base) const {
  const Mat3 R = rotationOf(top_in_base.orientation);
  LegVector rates;
  for (int i = 0; i < kNumLegs; ++i) {
    const LegGeometry& leg = geometry_.legs[static_cast<std::size_t>(i)];
    const Vec3 rb = R * leg.top_anchor_m;
    const Vec3 d = top_in_base.position_m + rb - leg.base_anchor_m;
    const Vec3 n = d / d.norm();
    // Velocity of the spherical-joint centre projected on the leg axis.
    rates(i) = n.dot(top_twist_in_base.linear_mps + top_twist_in_base.angular_radps.cross(rb));
  }
  return rates;
}

Mat6 StewartKinematics::jacobian(const Pose& top_in_base) const {
  LegVector lengths;
  Mat6 J;
  legLengthsAndJacobian(geometry_, top_in_base.position_m, rotationOf(top_in_base.orientation), lengths, &J);
  return J;
}

double StewartKinematics::conditionNumber(const Pose& top_in_base) const {
  const Mat6 J = jacobian(top_in_base);
  if (!J.allFinite()) return std::numeric_limits<double>::infinity();
  // Singular values only; JacobiSVD on a fixed 6x6 keeps all its workspace on the stack and
  // needs no QR preconditioner for a square matrix.
  const Eigen::JacobiSVD<Mat6> svd(J);
  const Vec6& s = svd.singularValues();  // sorted decreasing
  if (!(s(kNumLegs - 1) > 0.0)) return std::numeric_limits<double>::infinity();
  return s(0) / s(kNumLegs - 1);
}

FkResult StewartKinematics::forward(const LegVector& lengths_m, const Pose& initial_guess,
                                    const FkOptions& options) const {
  FkResult result;
  result.top_in_base = initial_guess;
  result.residual_m = std::numeric_limits<double>::infinity();
  if (!lengths_m.allFinite() || !allFinite(initial_guess) || initial_guess.orientation.norm() == 0.0) {
    return result;  // not converged: nothing meaningful to iterate on
  }

  Vec3 p = initial_guess.position_m;
  Quat q = initial_guess.orientation.normalized();
  LegVector lengths;
  Mat6 J;
  for (int iteration = 0;; ++iteration) {
    legLengthsAndJacobian(geometry_, p, q.toRotationMatrix(), lengths, &J);
    const LegVector r = lengths - lengths_m;
    const double residual = r.cwiseAbs().maxCoeff();
    result.top_in_base = Pose{p, q};
    result.iterations = iteration;
    result.residual_m = residual;
    if (!std::isfinite(residual)) {
      result.residual_m = std::numeric_limits<double>::infinity();
      return result;
    }
    if (residual < options.tolerance_m) {
      result.converged = true;
      return result;
    }
    if (iteration >= options.max_iterations) return result;

    // Fixed-size rank-revealing QR: no allocation, and a singular J is reported as rank < 6
    // instead of producing a huge step.
    const Eigen::ColPivHouseholderQR<Mat6> qr(J);
    if (qr.rank() < kNumLegs) return result;
    const Vec6 delta = qr.solve(-r);
    if (!delta.allFinite()) return result;
    applyStep(delta, p, q);
  }
}

LimitViolation StewartKinematics::checkLegs(const LegVector& lengths_m, const LegVector* rates_mps) const {
  for (int i = 0; i < kNumLegs; ++i) {
    const LegGeometry& leg = geometry_.legs[static_cast<std::size_t>(i)];
    const double len = lengths_m(i);
    if (!std::isfinite(len)) return {LimitKind::kNonFinite, i, len, 0.0};
    if (len < leg.min_length_m) return {LimitKind::kMinLength, i, len, leg.min_length_m};
    if (len > leg.max_length_m) return {LimitKind::kMaxLength, i, len, leg.max_length_m};
    if (rates_mps != nullptr) {
      const double rate = (*rates_mps)(i);
      if (!std::isfinite(rate)) return {LimitKind::kNonFinite, i, rate, 0.0};
      // Signed rate against the signed limit on the same side, so value/limit read naturally.
      if (std::abs(rate) > leg.max_velocity_mps) {
        return {LimitKind::kVelocity, i, rate, std::copysign(leg.max_velocity_mps, rate)};
      }
    }
  }
  return {};
}

LimitViolation StewartKinematics::checkPose(const Pose& top_in_base, double max_condition) const {
  LegVector lengths;
  return checkPose(top_in_base, max_condition, lengths);
}

LimitViolation StewartKinematics::checkPose(const Pose& top_in_base, double max_condition,
                                            LegVector& lengths_m) const {
  return checkPose(top_in_base, max_condition, lengths_m, nullptr);
}

LimitViolation StewartKinematics::checkPose(const Pose& top_in_base, double max_condition, LegVector& lengths_m,
                                            ConditionCache& cache) const {
  return checkPose(top_in_base, max_condition, lengths_m, &cache);
}

LimitViolation StewartKinematics::checkPose(const Pose& top_in_base, double max_condition, LegVector& lengths_m,
                                            ConditionCache* cache) const {
  if (!allFinite(top_in_base) || top_in_base.orientation.norm() == 0.0) {
    lengths_m.setConstant(std::numeric_limits<double>::quiet_NaN());
    return {LimitKind::kNonFinite, -1, std::numeric_limits<double>::quiet_NaN(), 0.0};
  }
  Mat6 J;
  legLengthsAndJacobian(geometry_, top_in_base.position_m, rotationOf(top_in_base.orientation), lengths_m, &J);
  const LimitViolation legs = checkLegs(lengths_m);
  if (!legs.ok()) return legs;
  // cond_2(J) <= ||J||_F ||J^-1||_F: when that bound is already below the limit the SVD is not
  // needed for the verdict. With a cache, 1 / ||J^-1||_F comes from Weyl's inequality first
  // (ConditionCache). Rounding: the elimination's ||J^-1||_F is off by about 0.3 u cond(J)
  // relative (u the unit roundoff; measured), and the Frobenius norms and the difference by a few u
  // relative to the bound; the margin allows 64 u per unit of the bound, plus 1e-12.
  constexpr double kU = std::numeric_limits<double>::epsilon();
  const auto margin = [](double bound) { return 1.0 + 1e-12 + 64.0 * kU * bound; };
  if (J.allFinite()) {
    const double j_norm = J.norm();
    if (cache != nullptr && cache->sigma_min_lower > 0.0) {
      const double sigma_lower = cache->sigma_min_lower - (J - cache->jacobian).norm();
      if (sigma_lower > 0.0) {
        const double cached_bound = j_norm / sigma_lower;
        if (cached_bound * margin(cached_bound) <= max_condition) {
          ++cache->reuses;
          return {};
        }
      }
    }
    const double inv_norm = inverseFrobeniusNorm(J);
    const double bound = j_norm * inv_norm;
    if (cache != nullptr) {
      ++cache->refreshes;
      cache->jacobian = J;
      // 1 / ||J^-1||_F less the elimination's rounding budget: a lower bound of sigma_min(J).
      const double budget = 1e-12 + 64.0 * kU * bound;
      cache->sigma_min_lower = std::isfinite(bound) && inv_norm > 0.0 && budget < 0.5 ? (1.0 - budget) / inv_norm : 0.0;
    }
    if (std::isfinite(bound) && bound * margin(bound) <= max_condition) return {};
  }
  const double cond = conditionNumber(top_in_base);
  if (!(cond <= max_condition)) return {LimitKind::kSingular, -1, cond, max_condition};
  return {};
}

// ---------------------------------------------------------------------------------------------
FkTracker::FkTracker(const StewartKinematics& kinematics, const FkOptions& options)
    : kin_(&kinematics), options_(options), last_(kinematics.geometry().home_top_in_base) {}

void FkTracker::reset(const Pose& top_in_base) {
  last_ = top_in_base;
  have_last_ = allFinite(top_in_base) && top_in_base.orientation.norm() > 0.0;
  have_velocity_ = false;
  have_jinv_ = false;
}

bool FkTracker::refresh(const Pose& at) {
  Mat6 J;
  LegVector lengths;
  legLengthsAndJacobian(kin_->geometry(), at.position_m, rotationOf(at.orientation), lengths, &J);
  ++factorisations_;
  have_jinv_ = false;
  if (!J.allFinite()) return false;
  const Eigen::ColPivHouseholderQR<Mat6> qr(J);
  if (qr.rank() < kNumLegs) return false;
  j_inv_ = qr.inverse();
  have_jinv_ = j_inv_.allFinite();
  return have_jinv_;
}

FkResult FkTracker::accept(const FkResult& r, bool refresh_jacobian, bool warm) {
  if (r.converged) {
    // Only a warm solve's increment predicts the next one (not a jump, not a cold start).
    have_velocity_ = warm && have_last_;
    if (have_velocity_) {
      last_dp_ = r.top_in_base.position_m - last_.position_m;
      last_dq_ = (r.top_in_base.orientation * last_.orientation.conjugate()).normalized();
    }
    last_ = r.top_in_base;
    have_last_ = true;
    if (refresh_jacobian || !have_jinv_) refresh(last_);
  }
  return r;
}

FkResult FkTracker::solveCold(const LegVector& lengths_m) {
  return accept(kin_->forward(lengths_m, kin_->geometry().home_top_in_base, options_), true, false);
}

FkResult FkTracker::solve(const LegVector& lengths_m) {
  if (!have_last_) return solveCold(lengths_m);
  FkResult result;
  result.top_in_base = last_;
  result.residual_m = std::numeric_limits<double>::infinity();
  if (!lengths_m.allFinite()) return result;
  if (!have_jinv_ && !refresh(last_)) {
    return accept(kin_->forward(lengths_m, last_, options_), true, false);
  }
  const auto residualAt = [&](const Vec3& p, const Quat& q, LegVector& r) {
    LegVector lengths;
    legLengthsAndJacobian(kin_->geometry(), p, q.toRotationMatrix(), lengths, nullptr);
    r = lengths - lengths_m;
    return r.cwiseAbs().maxCoeff();
  };
  Vec3 p = last_.position_m;
  Quat q = last_.orientation.normalized();
  if (have_velocity_) {
    p += last_dp_;
    q = (last_dq_ * q).normalized();
  }
  double best = std::numeric_limits<double>::infinity();
  Pose best_pose = last_;
  for (int step = 0;; ++step) {
    LegVector r;
    const double residual = residualAt(p, q, r);
    result.top_in_base = Pose{p, q};
    result.iterations = step;
    result.residual_m = residual;
    if (residual < options_.tolerance_m) {
      result.converged = true;
      return accept(result, step > kRefreshAfterChordSteps, true);
    }
    // Not contracting (a far jump, or the factorisation too far from here): Newton with the
    // exact Jacobian from the best of the iterates and the last solution.
    if (!std::isfinite(residual) || step >= kMaxChordSteps || residual > kChordContraction * best) {
      if (std::isfinite(residual) && residual < best) {
        best = residual;
        best_pose = result.top_in_base;
      }
      LegVector r_last;
      const Pose from = residualAt(last_.position_m, last_.orientation.normalized(), r_last) < best ? last_ : best_pose;
      FkResult newton = kin_->forward(lengths_m, from, options_);
      newton.iterations += step;
      return accept(newton, true, false);
    }
    best = residual;
    best_pose = result.top_in_base;
    applyStep(j_inv_ * (-r), p, q);
  }
}

}  // namespace dockhil::model
