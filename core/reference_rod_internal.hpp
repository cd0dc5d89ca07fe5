#pragma once
// Helpers shared by the reference-frame strand's source files (reference_frames.cpp,
// reference_stencils.cpp); not installed.
#include <span>
#include <stdexcept>
#include <string>

#include "iss/reference_rod.hpp"

namespace iss::reference_rod_internal {

inline Vec3 vertex(std::span<const double> q, int i) { return Vec3(q[3 * i], q[3 * i + 1], q[3 * i + 2]); }

inline void check_edge_form(const ReferenceRod& rod, std::span<const double> qe, const char* who) {
  if (static_cast<int>(qe.size()) != edge_form_size(rod))
    throw std::invalid_argument(std::string(who) + ": q_e must have 4 n entries (edges, then angles)");
}
inline Vec3 edge_of(std::span<const double> qe, int j) { return Vec3(qe[3 * j], qe[3 * j + 1], qe[3 * j + 2]); }

}  // namespace iss::reference_rod_internal
