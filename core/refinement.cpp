#include "iss/refinement.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace iss {

namespace {

// Cubic Lagrange interpolation at parameter t of samples p[0 .. n-1] at t = 0, 1, ..., n-1, with the
// four samples nearest to t (shifted inwards at the ends).
template <class P>
P interpolate(const std::vector<P>& p, double t) {
  const int n = static_cast<int>(p.size());
  int k = static_cast<int>(std::floor(t)) - 1;  // first of the four
  k = std::clamp(k, 0, n - 4);
  const double u = t - k;  // in [0, 3] away from the ends
  const double w0 = -(u - 1) * (u - 2) * (u - 3) / 6, w1 = u * (u - 2) * (u - 3) / 2;
  const double w2 = -u * (u - 1) * (u - 3) / 2, w3 = u * (u - 1) * (u - 2) / 6;
  return w0 * p[k] + w1 * p[k + 1] + w2 * p[k + 2] + w3 * p[k + 3];
}

}  // namespace

StrandGeometry resample_strand(const StrandGeometry& shape, int edges) {
  const int nc = static_cast<int>(shape.directors.size());
  if (static_cast<int>(shape.vertices.size()) != nc + 1) throw std::invalid_argument("resample_strand: n + 1 vertices, n directors");
  if (nc < 3 || edges < 3) throw std::invalid_argument("resample_strand: at least 3 edges on either side");
  if (edges == nc) return shape;
  StrandGeometry g;
  g.stiffness = shape.stiffness;
  g.rest_edge_length = shape.rest_edge_length * nc / edges;
  g.vertices.resize(edges + 1);
  g.directors.resize(edges);
  const double ratio = static_cast<double>(nc) / edges;
  for (int i = 0; i <= edges; ++i) g.vertices[i] = i == 0 ? shape.vertices.front() : i == edges ? shape.vertices.back()
                                                                                                : interpolate(shape.vertices, i * ratio);
  // Directors sit at edge midpoints: coarse edge j at parameter j + 1/2, fine edge i at (i + 1/2) ratio.
  for (int i = 0; i < edges; ++i) {
    const double t = std::clamp((i + 0.5) * ratio - 0.5, 0.0, nc - 1.0);
    const Vec3 d = interpolate(shape.directors, t);
    const Vec3 tangent = (g.vertices[i + 1] - g.vertices[i]).normalized();
    g.directors[i] = (d - d.dot(tangent) * tangent).normalized();
  }
  return g;
}

std::vector<int> nested_levels(int edges, int coarsest) {
  std::vector<int> levels{edges};
  while ((levels.back() + 1) / 2 >= coarsest && levels.back() > 1) levels.push_back((levels.back() + 1) / 2);
  std::reverse(levels.begin(), levels.end());
  return levels;
}

}  // namespace iss
