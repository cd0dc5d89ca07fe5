#pragma once
// The end-frame alignment of stages I to III (docs/model.md, "Constraints"), written once on local
// geometry and templated on the scalar, as overlap_kernels.hpp writes the overlap: double evaluates
// it, the jets of jets.hpp differentiate the same code, so the Bishop form (constraints.cpp) and the
// reference form (reference_rod.hpp's alignment_value) take value and Jacobian from this line.
#include "iss/small_vector.hpp"

namespace iss::alignment_kernel {

// Edge tangent t, first director m1, target director d (unit): 2 (t x d) . m1 / (1 + d . m1) =
// 2 tan(phi / 2) of the angle phi from d to m1 about t, zero only at phi = 0, not at phi = pi.
template <class T>
T end_frame_alignment(const refrod::V3<T>& t, const refrod::V3<T>& m1, const Vec3& d) {
  using refrod::v3;
  return dot(cross(t, v3(d)), m1) * 2.0 / (1.0 + dot(v3(d), m1));
}

}  // namespace iss::alignment_kernel
