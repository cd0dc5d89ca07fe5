#pragma once
// One strand as an inextensible discrete Kirchhoff rod in the paper's Bishop-frame parametrisation.
//
// Degrees of freedom: the strand layout (strand_layout.hpp), x_0 ... x_n then theta^0 ... theta^{n-1}.
// The Bishop frame {t^j, u^j, v^j} is parallel-transported in space along the curve. Its first
// director u^0 is the smallest rotation of a fixed reference director onto t^0 (the reference tangent
// and director are fixed per strand); this makes the energy a smooth function of x_0 and x_1 too.
// m1^j = cos(theta^j) u^j + sin(theta^j) v^j is the panel width direction, m2^j = t^j x m1^j the normal.
#include <optional>
#include <span>
#include <vector>

#include "iss/geometry.hpp"
#include "iss/section.hpp"
#include "iss/strand_layout.hpp"

namespace iss {

// The frame a strand clamped at a support has at the support point itself (ClampRule::Support,
// docs/accuracy.md "Clamps"): unit tangent T and unit director M perpendicular to it. The energy
// gets a boundary stencil between this frame and the strand's end edge (support_stencil.hpp).
struct SupportFrame {
  Vec3 tangent, director;
};
enum class StrandEnd { Start, End };

struct RodParameters {
  int edges = 0;
  double rest_edge_length = 0;  // e-bar, uniform: l_init / n
  SectionStiffness stiffness;
  Vec3 reference_tangent = Vec3::UnitX();   // unit
  Vec3 reference_director = Vec3::UnitY();  // unit, perpendicular to reference_tangent
  // Supports whose frame the strand is clamped to (before edge 0, after edge n-1); none: the ends
  // are held by fixed degrees of freedom and constraints only.
  std::optional<SupportFrame> start_support = std::nullopt, end_support = std::nullopt;
  const std::optional<SupportFrame>& support(StrandEnd end) const {
    return end == StrandEnd::Start ? start_support : end_support;
  }
};

class BishopRod : public StrandLayout {
 public:
  explicit BishopRod(const RodParameters& p);
  const RodParameters& parameters() const { return p_; }
  // Voronoi length l-bar_i = |e-bar^{i-1}| + |e-bar^i| at an interior vertex (docs/model.md, "Energies").
  double voronoi_length() const { return 2.0 * p_.rest_edge_length; }

 private:
  RodParameters p_;
};

// Everything derived from q, computed once per point and shared by energy and constraints.
struct RodState {
  std::vector<Vec3> x, e, t, u, v, m1, m2;
  std::vector<double> length, theta;
  std::vector<Vec3> kb;      // energy curvature binormal at vertex i (rest lengths, docs/model.md); [0], [n]
                             // unused
  std::vector<Vec3> kb_geo;  // geometric curvature binormal 2 tan(phi/2) b, drives the holonomy
  Vec3 kb_reference;         // geometric binormal from the reference tangent to t^0
};

void evaluate_state(const BishopRod& rod, std::span<const double> q, RodState& s);

struct RodEnergy {
  double bending = 0, twisting = 0;
  double total() const { return bending + twisting; }
};

RodEnergy energy(const BishopRod& rod, const RodState& s);
// Energy and its gradient with respect to q, written into grad (size num_dofs, overwritten). O(n).
RodEnergy energy_and_gradient(const BishopRod& rod, const RodState& s, std::span<double> grad);

// Gradient of the Bishop frame's twist angle alpha^j of edge j (rotation of u^j about t^j) with
// respect to the vertices x_0 ... x_{j+1}; dalpha gets j + 2 entries. This is the holonomy term:
// moving any vertex before edge j rotates its Bishop frame.
void bishop_twist_gradient(const RodState& s, int j, std::vector<Vec3>& dalpha);

// Gradient of a scalar f(m1^j, m2^j, t^j) of edge j's material frame, given its partial derivatives
// a = df/dm1, b = df/dm2, c = df/dt. Adds scale * df/dq into grad (size num_dofs): x_0 ... x_{j+1}
// (holonomy and tangent) and theta^j. The frame moves rigidly with t and the twist angles:
//   dm1 = -t (m1 . dt) + (dalpha + dtheta) m2,  dm2 = -t (m2 . dt) - (dalpha + dtheta) m1.
void add_frame_functional_gradient(const BishopRod& rod, const RodState& s, int j, const Vec3& a,
                                   const Vec3& b, const Vec3& c, double scale, std::span<double> grad);

// Sets the first Bishop director for a strand whose reference is (t_ref, d_ref).
Vec3 first_bishop_director(const Vec3& reference_tangent, const Vec3& reference_director, const Vec3& t0);

}  // namespace iss
