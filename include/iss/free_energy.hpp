#pragma once
// The energy of a strand from its geometry alone: vertices, one m1 director per edge, stiffness.
// No frames or angles from any solver enter, so this re-checks any result whatever produced it.
#include <vector>

#include "iss/rod.hpp"

namespace iss {

struct StrandGeometry {
  std::vector<Vec3> vertices;   // n + 1
  std::vector<Vec3> directors;  // n, m1 (panel width direction), unit, perpendicular to the edge
  double rest_edge_length = 0;
  SectionStiffness stiffness;
  // The support frames of a strand clamped at its supports (ClampRule::Support): their boundary
  // stencils are part of its energy. Not stored in result files: the scene and stage I give them.
  std::optional<SupportFrame> start_support = std::nullopt, end_support = std::nullopt;
  const std::optional<SupportFrame>& support(StrandEnd end) const {
    return end == StrandEnd::Start ? start_support : end_support;
  }
};

// Discrete twist at vertex i: signed angle about t^i from the space-parallel transport of m1^{i-1}
// onto t^i to m1^i (docs/model.md). In (-pi, pi].
double discrete_twist(const Vec3& t_prev, const Vec3& t_next, const Vec3& m1_prev, const Vec3& m1_next);

RodEnergy geometry_energy(const StrandGeometry& g);

// The support stencil at `end` of the strand (support_stencil.hpp; zero without a support there),
// from its end edge's vector e, unit tangent t and directors m1, m2 = t x m1.
RodEnergy support_stencil_energy(const StrandGeometry& g, StrandEnd end, const Vec3& e, const Vec3& t, const Vec3& m1,
                                 const Vec3& m2);

// Geometry of a Bishop-parametrised strand at q.
StrandGeometry strand_geometry(const BishopRod& rod, const RodState& s);

// Bishop angles theta that reproduce the given directors on the given vertices, with the rod's
// reference frame; consecutive angles are unwrapped so that theta^i - theta^{i-1} equals the
// discrete twist. Returns the full q vector of the rod.
std::vector<double> bishop_dofs_from_geometry(const BishopRod& rod, const std::vector<Vec3>& vertices,
                                              const std::vector<Vec3>& directors);

}  // namespace iss
