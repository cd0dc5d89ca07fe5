#include "iss/stages.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <tuple>

namespace iss {

Vec3 strand_plane_normal(const StrandSpec& s) { return Vec3::UnitZ().cross(s.end - s.start).normalized(); }

BishopRod make_rod(const StrandSpec& s) {
  RodParameters p;
  p.edges = s.edges;
  p.rest_edge_length = s.length / s.edges;
  p.stiffness = rectangular_section(s.material);
  p.reference_tangent = (s.end - s.start).normalized();
  p.reference_director = strand_plane_normal(s);
  return BishopRod(p);
}

StrandModels::StrandModels(const Scene& scene) {
  rods.reserve(scene.strands.size());
  for (const auto& s : scene.strands) rods.push_back(make_rod(s));
}

std::vector<double> elastica_start(const StrandSpec& s, const BishopRod& rod) {
  const int n = s.edges;
  const double eb = s.length / n, span = s.span();
  // Regular polygon with turning angle g: span(g) = eb sin(n g / 2) / sin(g / 2), decreasing on [0, 2 pi / n).
  auto span_of = [&](double g) { return g == 0.0 ? n * eb : eb * std::sin(n * g / 2) / std::sin(g / 2); };
  double lo = 0.0, hi = 2.0 * std::numbers::pi / n;
  if (span < n * eb * (1 - 1e-15)) {
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      (span_of(mid) > span ? lo : hi) = mid;
    }
  }
  const double g = 0.5 * (lo + hi) * (span < n * eb * (1 - 1e-15) ? 1.0 : 0.0);
  const Vec3 c = (s.end - s.start).normalized();
  const Vec3 w = c.cross(strand_plane_normal(s));  // in the vertical plane, upwards
  std::vector<double> q(rod.num_dofs(), 0.0);
  Vec3 x = s.start;
  for (int i = 0; i <= n; ++i) {
    const Vec3 xi = i == n ? s.end : x;
    for (int r = 0; r < 3; ++r) q[3 * i + r] = xi[r];
    if (i == n) break;
    const double a = 0.5 * (n - 1) * g - i * g;
    x += eb * (std::cos(a) * c + std::sin(a) * w);
  }
  return q;  // theta = 0: the width stays horizontal, m1 = n0
}

namespace {

// The angle theta^0 that stages II and III fix on edge 0 of a strand in state st: its director is n0
// turned by twist_start_deg about t^0.
double start_twist_angle(const StrandSpec& s, const RodState& st) {
  const Vec3 d0 = target_director(s, st.t[0], s.twist_start_deg);
  return std::atan2(d0.dot(st.v[0]), d0.dot(st.u[0]));
}

}  // namespace

std::vector<double> twisted_start(const StrandSpec& s, const BishopRod& rod, std::vector<double> q) {
  const int n = rod.edges();
  const double deg = std::numbers::pi / 180.0;
  const double spread = 180.0 * std::floor((s.twist_end_deg - s.twist_start_deg) / 180.0 + 0.5);
  RodState st;
  evaluate_state(rod, q, st);
  // Every angle turns with edge 0's clamp, so the start twist is not all taken by the first edge.
  const double offset = start_twist_angle(s, st) - q[rod.theta_dof(0)];
  for (int j = 0; j < n; ++j) q[rod.theta_dof(j)] += offset + spread * deg * j / (n - 1);
  return q;
}

void perturb_start(StageKind kind, const BishopRod& rod, std::vector<double>& q, double amplitude,
                   std::uint64_t seed, int strand) {
  if (!std::isfinite(amplitude) || amplitude < 0)
    throw std::invalid_argument("perturb_start: the amplitude must be finite and non-negative");
  if (amplitude == 0.0) return;
  if (static_cast<int>(q.size()) != rod.num_dofs()) throw std::invalid_argument("perturb_start: wrong size of q");
  std::seed_seq seq{static_cast<std::uint32_t>(seed & 0xffffffffu), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(kind), static_cast<std::uint32_t>(strand)};
  std::mt19937_64 gen(seq);
  auto symmetric = [&] {  // uniform in [-1, 1): 53 random bits, exact in double
    return 2.0 * (static_cast<double>(gen() >> 11) * 0x1.0p-53) - 1.0;
  };
  const int n = rod.edges();
  const int first = kind == StageKind::Elastica ? 1 : 2, last = kind == StageKind::Elastica ? n - 1 : n - 2;
  const double dx = amplitude * rod.parameters().rest_edge_length;
  // Stage I clamps the director of edge 0 (theta^0 = 0, i.e. m1^0 = n0) on the understanding that edge
  // 0 stays in the vertical plane of the strand (normal n0), as does edge n-1 (plane constraints).
  // Vertices 1 and n-1 therefore move only within that plane: out of it, the clamp of edge 0 means
  // another director in the reference frame (frames transported in time from the start, which is then
  // off the plane) than in the Bishop one, and the exact-Hessian back-ends would solve another problem
  // than the verdict checks (README of studies/stress).
  const Vec3 n0 = rod.parameters().reference_director;
  for (int i = first; i <= last; ++i) {
    Vec3 d;
    for (int c = 0; c < 3; ++c) d[c] = dx * symmetric();
    if (kind == StageKind::Elastica && (i == 1 || i == n - 1)) d -= d.dot(n0) * n0;
    for (int c = 0; c < 3; ++c) q[BishopRod::vertex_dof(i) + c] += d[c];
  }
  for (int j = 1; j <= n - 2; ++j) q[rod.theta_dof(j)] += amplitude * symmetric();
}

int nearest_vertex(const BishopRod& rod, std::span<const double> q, const Vec3& h) {
  int best = 0;
  double bd = std::numeric_limits<double>::infinity();
  for (int i = 0; i < rod.num_vertices(); ++i) {
    const double d = (Vec3(q[3 * i], q[3 * i + 1], q[3 * i + 2]) - h).squaredNorm();
    if (d < bd) bd = d, best = i;
  }
  return best;
}

namespace {

// The cubic Lagrange interpolant of the vertices through the four nodes around sigma, and its first
// two derivatives in sigma (as resample_strand interpolates shapes, refinement.hpp).
struct CurvePoint {
  Vec3 c, d1, d2;
};
CurvePoint cubic_centreline(std::span<const double> q, int edges, double sigma) {
  const int k0 = std::clamp(static_cast<int>(std::floor(sigma)) - 1, 0, edges - 3);
  const double t = sigma - k0;  // nodes at t = 0, 1, 2, 3
  CurvePoint p{Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  for (int a = 0; a < 4; ++a) {
    // L_a(t) = prod_{b != a} (t - b) / (a - b), and its derivatives from the product rule.
    double den = 1, L = 1, dL = 0, ddL = 0;
    for (int b = 0; b < 4; ++b) {
      if (b == a) continue;
      den *= a - b;
      ddL = ddL * (t - b) + 2 * dL;
      dL = dL * (t - b) + L;
      L *= t - b;
    }
    const Vec3 x(q[3 * (k0 + a)], q[3 * (k0 + a) + 1], q[3 * (k0 + a) + 2]);
    p.c += L / den * x, p.d1 += dL / den * x, p.d2 += ddL / den * x;
  }
  return p;
}

}  // namespace

double closest_material_coordinate(const BishopRod& rod, std::span<const double> q, const Vec3& h) {
  // The nearest point of the polyline first (ties: the lower edge) ...
  const int n = rod.edges();
  double best = 0, bd = std::numeric_limits<double>::infinity();
  for (int j = 0; j < n; ++j) {
    const Vec3 a(q[3 * j], q[3 * j + 1], q[3 * j + 2]), b(q[3 * j + 3], q[3 * j + 4], q[3 * j + 5]);
    const Vec3 e = b - a;
    const double f = std::clamp((h - a).dot(e) / e.squaredNorm(), 0.0, 1.0);
    const double d = (a + f * e - h).squaredNorm();
    if (d < bd) bd = d, best = j + f;
  }
  if (n < 3) return best;
  // ... then the foot of the perpendicular on the smooth centreline through the vertices: the
  // polyline's foot moves by O(h) with the handle's distance times the chords' tangent error, which
  // changes sign from edge to edge; the cubic's tangent is accurate to O(h^3). Newton on
  // g = c' . (c - h) = 0, steps bounded to half an edge.
  double sigma = best;
  for (int it = 0; it < 50; ++it) {
    const CurvePoint p = cubic_centreline(q, n, sigma);
    const Vec3 r = p.c - h;
    const double g = p.d1.dot(r), dg = p.d2.dot(r) + p.d1.squaredNorm();
    if (!(dg > 0)) break;  // not a minimum of the distance here: keep the polyline's point
    const double step = std::clamp(-g / dg, -0.5, 0.5);
    sigma = std::clamp(sigma + step, 0.0, static_cast<double>(n));
    if (std::abs(step) <= 1e-14 * std::max(1.0, sigma)) break;
  }
  return sigma;
}

Vec3 target_director(const StrandSpec& s, const Vec3& t, double twist_deg) {
  Vec3 n0 = strand_plane_normal(s);
  n0 = (n0 - n0.dot(t) * t).normalized();  // exactly perpendicular to the clamped edge
  return rotate_about(n0, t, twist_deg * std::numbers::pi / 180.0);
}

std::pair<SupportFrame, SupportFrame> support_frames(const StrandSpec& s, const BishopRod& rod,
                                                    std::span<const double> q_elastica) {
  RodState st;
  evaluate_state(rod, q_elastica, st);
  const int n = rod.edges();
  // t^0 and t^1 are the tangents at s = h/2 and 3h/2 to O(h^2); their linear extrapolation to the
  // support is too, where t^0 alone would be O(h) off a curved end.
  const Vec3 t0 = (3.0 * st.t[0] - st.t[1]).normalized();
  const Vec3 tn = (3.0 * st.t[n - 1] - st.t[n - 2]).normalized();
  return {SupportFrame{t0, target_director(s, t0, s.twist_start_deg)},
          SupportFrame{tn, target_director(s, tn, s.twist_end_deg)}};
}

StageProblem make_stage(StageKind kind, const Scene& scene, const std::vector<int>& strands,
                        const std::vector<std::vector<double>>& fixed_source,
                        const std::vector<std::vector<double>>& start, const std::vector<SceneOverlap>& overlaps,
                        OverlapForm form) {
  return make_stage(kind, scene, StrandModels(scene), strands, fixed_source, start, overlaps, form);
}

StageProblem make_stage(StageKind kind, const Scene& scene, const StrandModels& models, const std::vector<int>& strands,
                        const std::vector<std::vector<double>>& fixed_source,
                        const std::vector<std::vector<double>>& start, const std::vector<SceneOverlap>& overlaps,
                        OverlapForm form) {
  RodSystem sys;
  for (size_t r = 0; r < strands.size(); ++r) {
    const StrandSpec& spec = scene.strands[strands[r]];
    const BishopRod& rod = models.rods[strands[r]];
    if (kind == StageKind::Elastica || spec.clamp != ClampRule::Support) {
      sys.add(rod);
      continue;
    }
    RodParameters p = rod.parameters();
    std::tie(p.start_support, p.end_support) = support_frames(spec, rod, fixed_source[r]);
    sys.add(BishopRod(p));
  }
  std::vector<double> qf(sys.num_dofs, 0.0), q0(sys.num_dofs, 0.0);
  std::vector<bool> fixed(sys.num_dofs, false);
  ConstraintSet cs;
  for (size_t r = 0; r < strands.size(); ++r) {
    const StrandSpec& spec = scene.strands[strands[r]];
    const BishopRod& rod = sys.rods[r];
    const int off = sys.offset[r], n = rod.edges();
    const double eb = rod.parameters().rest_edge_length;
    std::copy(fixed_source[r].begin(), fixed_source[r].end(), qf.begin() + off);
    std::copy(start[r].begin(), start[r].end(), q0.begin() + off);
    auto fix_vertex = [&](int i, const Vec3* value) {
      for (int c = 0; c < 3; ++c) {
        fixed[off + 3 * i + c] = true;
        if (value) qf[off + 3 * i + c] = (*value)[c];
      }
    };
    const Vec3 n0 = strand_plane_normal(spec);
    if (kind == StageKind::Elastica) {
      fix_vertex(0, &spec.start);
      fix_vertex(n, &spec.end);
      fixed[off + rod.theta_dof(0)] = true;  // m1^0 = u^0 = n0 while edge 0 stays in the plane
      qf[off + rod.theta_dof(0)] = 0.0;
      for (int j = 0; j < n; ++j) cs.add(edge_length_constraint(static_cast<int>(r), j, eb));
      cs.add(plane_constraint(static_cast<int>(r), 0, n0));
      cs.add(plane_constraint(static_cast<int>(r), n - 1, n0));
      cs.add(end_frame_alignment_constraint(static_cast<int>(r), n - 1, n0));
    } else if (spec.clamp == ClampRule::Support) {
      // The supports' frames are in the rod's energy (support_stencil.hpp); every edge and angle is free.
      fix_vertex(0, nullptr);
      fix_vertex(n, nullptr);
      for (int j = 0; j < n; ++j) cs.add(edge_length_constraint(static_cast<int>(r), j, eb));
    } else {
      for (int i : {0, 1, n - 1, n}) fix_vertex(i, nullptr);
      // Edge 0 is clamped, so its Bishop frame is fixed and its end twist is a fixed angle.
      RodState st;
      evaluate_state(rod, std::span<const double>(qf.data() + off, rod.num_dofs()), st);
      fixed[off + rod.theta_dof(0)] = true;
      qf[off + rod.theta_dof(0)] = start_twist_angle(spec, st);
      for (int j = 1; j <= n - 2; ++j) cs.add(edge_length_constraint(static_cast<int>(r), j, eb));
      cs.add(end_frame_alignment_constraint(static_cast<int>(r), n - 1,
                                            target_director(spec, st.t[n - 1], spec.twist_end_deg)));
    }
  }
  if (kind == StageKind::Interlaced) {
    auto local = [&](int scene_index) {
      for (size_t r = 0; r < strands.size(); ++r)
        if (strands[r] == scene_index) return static_cast<int>(r);
      throw std::invalid_argument("make_stage: overlap on a strand outside the stage");
    };
    for (const auto& o : overlaps) {
      if (o.point == CrossingPoint::Interpolated) {
        const InterpolatedOverlapSpec spec{local(o.top), o.top_sigma, local(o.bottom), o.bottom_sigma, o.offset};
        cs.add(form == OverlapForm::Paper ? interpolated_overlap_paper_constraint(spec)
                                          : interpolated_overlap_vector_constraint(spec));
        continue;
      }
      OverlapSpec spec{local(o.top), o.top_vertex, local(o.bottom), o.bottom_vertex, o.offset};
      cs.add(form == OverlapForm::Paper ? overlap_paper_constraint(spec) : overlap_vector_constraint(spec));
    }
  }
  return StageProblem(std::move(sys), std::move(qf), std::move(q0), std::move(fixed), std::move(cs));
}

}  // namespace iss
