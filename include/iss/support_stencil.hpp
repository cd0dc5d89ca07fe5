#pragma once
// The boundary stencil of a strand clamped at a support (ClampRule::Support, docs/accuracy.md
// "Clamps"): bending and twist between the support's frame (tangent T, director M, at s = 0) and the
// strand's end edge (at its midpoint, s = h/2), standing for the half edge [0, h/2]. It is the
// interior vertex stencil (docs/model.md, "Energies") with a virtual support edge along T whose
// material frame is (M, T x M), and the Voronoi length of that half edge, l-bar = e-bar:
//   kb = 2 T x e / (e-bar + T . e)   (start; e x T at the end),
//   E = sum over both edges of (B1 w1^2 + B2 w2^2) / (2 e-bar) + beta tau^2 / e-bar,
// with w1 = kb . m2, w2 = -kb . m1 of each edge and tau the signed angle about the edge's tangent from
// the transported support director to m1 (start), or about T from the transported m1 to M (end).
// Written once on the scalar: the Bishop, reference and edge-vector parametrisations and the
// least-squares residuals take values and derivatives from these lines.
#include <cmath>

#include "iss/reference_rod.hpp"
#include "iss/rod.hpp"

namespace iss::refrod {

// The stencil's five strains: (w1, w2) of the support's virtual edge, (w1, w2) of the strand's end
// edge, and the twist.
template <class S>
struct SupportStrains {
  S w1_support, w2_support, w1, w2, tau;
};

// e, t, m1, m2: the strand's end edge (edge 0 for the start, n-1 for the end): its vector, unit
// tangent and material directors.
template <class S>
SupportStrains<S> support_strains(const V3<S>& e, const V3<S>& t, const V3<S>& m1, const V3<S>& m2,
                                  const SupportFrame& f, StrandEnd end, double rest_length) {
  using std::atan2;
  const V3<double> T = v3(f.tangent), M = v3(f.director), N = v3(f.tangent.cross(f.director));
  const V3<S> support_edge{{S(f.tangent[0] * rest_length), S(f.tangent[1] * rest_length), S(f.tangent[2] * rest_length)}};
  const V3<S> kb = end == StrandEnd::Start ? curvature_binormal(support_edge, e, rest_length)
                                           : curvature_binormal(e, support_edge, rest_length);
  SupportStrains<S> out{dot(kb, N), -dot(kb, M), dot(kb, m2), -dot(kb, m1), S(0.0)};
  if (end == StrandEnd::Start) {
    const V3<S> p = transport(M, T, t);  // the support's director carried onto edge 0
    out.tau = atan2(dot(cross(p, m1), t), dot(p, m1));
  } else {
    const V3<S> p = transport(m1, t, T);  // edge n-1's director carried onto the support
    out.tau = atan2(dot(cross(p, M), T), dot(p, M));
  }
  return out;
}

// Bending and twisting energy of the stencil from its strains.
template <class S>
void support_energy(const SupportStrains<S>& w, double rest_length, const SectionStiffness& k, S& bending,
                    S& twisting) {
  const double lbar = rest_length;  // the half edge's Voronoi length: 0 (support side) + e-bar
  bending = (w.w1_support * w.w1_support * k.B1 + w.w2_support * w.w2_support * k.B2 + w.w1 * w.w1 * k.B1 +
             w.w2 * w.w2 * k.B2) *
            (1.0 / (2.0 * lbar));
  twisting = w.tau * w.tau * (k.beta / lbar);
}

// The same strains as least-squares residuals, 1/2 |r|^2 = bending + twisting.
constexpr int kSupportResiduals = 5;
template <class S>
std::array<S, kSupportResiduals> support_residuals(const SupportStrains<S>& w, double rest_length,
                                                   const SectionStiffness& k) {
  const double lbar = rest_length;
  const double s1 = std::sqrt(k.B1 / lbar), s2 = std::sqrt(k.B2 / lbar), st = std::sqrt(2.0 * k.beta / lbar);
  return {w.w1_support * s1, w.w2_support * s2, w.w1 * s1, w.w2 * s2, w.tau * st};
}

}  // namespace iss::refrod
