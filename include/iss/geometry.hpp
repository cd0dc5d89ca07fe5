#pragma once
// Small vector helpers shared by the rod model: parallel transport, signed angles, curvature binormal.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace iss {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// Rotates u by the smallest rotation taking unit vector t0 onto unit vector t1 (about t0 x t1).
// Written without trigonometry: P u = c u + b x u + (b.u) b / (1 + c), c = t0.t1, b = t0 x t1.
// Undefined for antiparallel tangents (c = -1), which a discretised rod never has.
inline Vec3 parallel_transport(const Vec3& u, const Vec3& t0, const Vec3& t1) {
  const Vec3 b = t0.cross(t1);
  const double c = t0.dot(t1);
  return c * u + b.cross(u) + (b.dot(u) / (1.0 + c)) * b;
}

// Signed angle from a to b about the unit axis n (both roughly perpendicular to n), in (-pi, pi].
inline double signed_angle(const Vec3& a, const Vec3& b, const Vec3& n) {
  return std::atan2(a.cross(b).dot(n), a.dot(b));
}

// Rotates v about the unit axis n by angle (right-hand rule).
inline Vec3 rotate_about(const Vec3& v, const Vec3& n, double angle) {
  return Eigen::AngleAxisd(angle, n) * v;
}

// Geometric curvature binormal 2 tan(phi/2) b of two edges, with the edges' actual lengths.
inline Vec3 geometric_curvature_binormal(const Vec3& a, const Vec3& c) {
  return 2.0 * a.cross(c) / (a.norm() * c.norm() + a.dot(c));
}

}  // namespace iss
