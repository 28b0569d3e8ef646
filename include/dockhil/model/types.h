#pragma once
/// @file types.h
/// Plain value types shared by every dockhil model and by the bus protocols (dockhil::io): poses,
/// twists, wrenches, leg vectors and F/T samples. Header-only (target dockhil::types, Eigen only):
/// a library that needs these types links no solver, no URDF parser and no physics.
///
/// Conventions (used everywhere in dockhil):
/// - SI units; right-handed frames.
/// - `Pose` named `X_in_Y` maps coordinates of frame X to frame Y: p_Y = X_in_Y * p_X.
///   Its `orientation` is the rotation R_YX (columns are X's axes expressed in Y) and its
///   `position_m` the origin of X expressed in Y.
/// - A `Twist` of frame X relative to Y is expressed in Y unless its name says otherwise.
/// - A `Wrench` is a force and the moment about a named reference point, both expressed in a
///   named frame; `transformWrench` moves it between frames.
/// All functions here are real-time safe (no allocation, no locks).

#include <cmath>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace dockhil::model {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Quat = Eigen::Quaterniond;

/// The Stewart platform's legs; index i is leg i + 1 everywhere.
inline constexpr int kNumLegs = 6;
/// One value per leg (lengths m, rates m/s, ...).
using LegVector = Eigen::Matrix<double, kNumLegs, 1>;

/// Rigid transform X_in_Y (see file comment). Orientation is kept unit by the producers.
struct Pose {
  Vec3 position_m = Vec3::Zero();
  Quat orientation = Quat::Identity();

  static Pose identity() { return {}; }

  /// p_Y = X_in_Y * p_X.
  [[nodiscard]] Vec3 operator*(const Vec3& p_X) const { return orientation * p_X + position_m; }

  /// Composition: (Y_in_Z * X_in_Y) = X_in_Z.
  [[nodiscard]] Pose operator*(const Pose& X_in_Y) const {
    return {orientation * X_in_Y.position_m + position_m, (orientation * X_in_Y.orientation).normalized()};
  }

  /// Y_in_X from X_in_Y.
  [[nodiscard]] Pose inverse() const {
    const Quat qi = orientation.conjugate();
    return {-(qi * position_m), qi};
  }
};

/// Linear and angular velocity, SI.
struct Twist {
  Vec3 linear_mps = Vec3::Zero();
  Vec3 angular_radps = Vec3::Zero();
};

/// Linear and angular acceleration, SI.
struct Accel {
  Vec3 linear_mps2 = Vec3::Zero();
  Vec3 angular_radps2 = Vec3::Zero();
};

/// Force and moment about the frame's origin, both expressed in that frame.
struct Wrench {
  Vec3 force_N = Vec3::Zero();
  Vec3 torque_Nm = Vec3::Zero();

  [[nodiscard]] Vec6 asVector() const {
    Vec6 v;
    v << force_N, torque_Nm;
    return v;
  }
  static Wrench fromVector(const Vec6& v) { return {v.head<3>(), v.tail<3>()}; }
};

/// One F/T sample as the sensor reports it: the load exerted on the active mechanism, in S about
/// S's origin, with bias, noise, quantisation and saturation applied.
struct FtSample {
  Wrench wrench_in_S;
  double t_sampled_s = 0.0;
  std::uint32_t counter = 0;  ///< increments by one per sample
  bool saturated = false;
  bool valid = false;         ///< false until the first sample is available
};

/// Moves a wrench given in frame A (about A's origin) into frame B (about B's origin), where
/// `A_in_B` is the pose of A in B. Same physical load, new reference point and coordinates.
[[nodiscard]] inline Wrench transformWrench(const Wrench& w_A, const Pose& A_in_B) {
  const Vec3 f_B = A_in_B.orientation * w_A.force_N;
  const Vec3 t_B = A_in_B.orientation * w_A.torque_Nm + A_in_B.position_m.cross(f_B);
  return {f_B, t_B};
}

/// Rotation vector (axis * angle, rad) of a unit quaternion, angle in [0, pi].
[[nodiscard]] inline Vec3 rotationVector(const Quat& q_in) {
  Quat q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec();  // small-angle limit, exact to O(angle^3)
  const double angle = 2.0 * std::atan2(s, q.w());
  return q.vec() * (angle / s);
}

/// Unit quaternion of a rotation vector (axis * angle, rad).
[[nodiscard]] inline Quat quatFromRotationVector(const Vec3& v) {
  const double angle = v.norm();
  if (angle < 1e-12) return Quat(1.0, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z()).normalized();
  return Quat(Eigen::AngleAxisd(angle, v / angle));
}

/// True when every component is finite (libfranka's checkFinite idea).
[[nodiscard]] inline bool allFinite(const Pose& p) {
  return p.position_m.allFinite() && p.orientation.coeffs().allFinite();
}

}  // namespace dockhil::model
