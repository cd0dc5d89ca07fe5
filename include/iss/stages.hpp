#pragma once
// The paper's three stages (docs/model.md, "The three stages"), each built as a StageProblem over a set
// of strands of a scene: ElasticaStage (I), TwistedElasticaStage (II), InterlacedStage (III).
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "iss/enum_words.hpp"
#include "iss/scene.hpp"
#include "iss/stage_problem.hpp"

namespace iss {

enum class StageKind { Elastica = 1, Twisted = 2, Interlaced = 3 };
template <>
struct EnumWords<StageKind> {
  static constexpr const char* what = "stage";
  static constexpr std::array<std::pair<StageKind, const char*>, 3> words{
      {{StageKind::Elastica, "elastica"}, {StageKind::Twisted, "twisted"}, {StageKind::Interlaced, "interlaced"}}};
};
// The overlap equations of stage III: the regular vector form (3 rows) or the paper's pair.
enum class OverlapForm { Vector, Paper };
template <>
struct EnumWords<OverlapForm> {
  static constexpr const char* what = "overlap form";
  static constexpr std::array<std::pair<OverlapForm, const char*>, 2> words{
      {{OverlapForm::Vector, "vector"}, {OverlapForm::Paper, "paper"}}};
};

// n0 = normalize(z x (x-bar_n - x-bar_0)): horizontal, perpendicular to the chord.
Vec3 strand_plane_normal(const StrandSpec& s);
// The rod of a strand: its reference frame is (chord direction, n0), so the flat strand has theta = 0.
BishopRod make_rod(const StrandSpec& s);
// What follows from a scene's strand specs alone: each strand's rod (make_rod). Built once per solve
// or check and handed to the stages, the overlap selection and the assessment, which would
// otherwise each rebuild every rod. A stage's rods under the support clamp add their supports' frames
// to these (make_stage), since those come from the stage I shape.
struct StrandModels {
  StrandModels() = default;
  explicit StrandModels(const Scene& scene);
  std::vector<BishopRod> rods;  // rods[s] = make_rod(scene.strands[s])
};
// Deterministic stage I start, the same for every back-end: the flat strand (m1 = n0) bent into a
// regular polygon arch of n edges of length e-bar over the chord, bulging upwards (+z side of the
// vertical plane). Feasible for every stage I constraint.
std::vector<double> elastica_start(const StrandSpec& s, const BishopRod& rod);

// Stage II start from the stage I shape q. Every angle first turns by the twist that stage II fixes on
// edge 0 (twist_start_deg), so that the start is continuous at the clamped edge: without it a start
// twist of 180 degrees sat entirely between edges 0 and 1, and a strand reversed (start and end
// swapped, twists negated and swapped) did not start from the image of its original's start. The
// end twist T = twist_end - twist_start is then split into the
// multiple of 180 degrees nearest to it, S, spread linearly over the angles (theta^j += S j / (n - 1)),
// and a remainder of at most 90 degrees that the solver closes. Without the spread a twist of 180
// degrees would start on the far side of its own constraint, and 360 degrees would not be applied at
// all (an end director alone cannot tell 0 from 360 degrees; the path from the flat strand can). The
// remainder is not spread because a start with the whole twist spread is slower to converge (128
// against 26 newton iterations, summed over the strands, on the case study's 45 degrees; measured).
std::vector<double> twisted_start(const StrandSpec& s, const BishopRod& rod, std::vector<double> q);

// Perturbed start (issue 7, stress tests): displaces the start q of strand `strand` (its index in the
// scene) for stage `kind` by a deterministic pseudo-random amount. Every coordinate of every interior
// vertex moves by a uniform amount in [-a e-bar, a e-bar) (e-bar: the rest edge length), every
// interior angle theta^1 ... theta^{n-2} by a uniform amount in [-a, a) radians. The stage's clamped
// vertices (stage I: 0 and n; stages II and III: 0, 1, n-1 and n) and the end-edge angles theta^0
// and theta^{n-1} are left alone, so the start keeps the stage's supports; the constraints (edge
// lengths, planes, end alignment, overlaps) may be violated, which is the point. In stage I, vertices 1
// and n-1 move only within the strand's vertical plane, which edges 0 and n-1 must keep (the clamp of
// the director of edge 0 presumes it; see stages.cpp). a = 0 leaves q
// untouched, bit for bit. The numbers come from std::mt19937_64 seeded through std::seed_seq with
// (seed, stage, strand), mapped to [0, 1) as (x >> 11) 2^-53: both are specified exactly by the
// standard, so the same seed gives the same bits with every conforming library (unlike
// std::uniform_real_distribution). Throws std::invalid_argument for a negative or non-finite a.
void perturb_start(StageKind kind, const BishopRod& rod, std::vector<double>& q, double amplitude,
                   std::uint64_t seed, int strand);

// Vertex of strand q nearest to point h (ties: lower index).
int nearest_vertex(const BishopRod& rod, std::span<const double> q, const Vec3& h);
// Material coordinate sigma = s / e-bar (0 .. n) of the point of strand q's centreline closest to h:
// the foot of the perpendicular on the cubic interpolant of the vertices, found from the nearest
// point of the polyline (ties: the lower edge). It converges with the shape as n grows.
double closest_material_coordinate(const BishopRod& rod, std::span<const double> q, const Vec3& h);

// Overlap between strands of the scene (strand indices into scene.strands).
struct SceneOverlap {
  int crossing;  // index into scene.crossings
  int top, bottom;
  int top_vertex, bottom_vertex;  // nearest-vertex rule; interpolated: the first vertex of each point's edge
  double offset;
  CrossingPoint point = CrossingPoint::NearestVertex;
  double top_sigma = 0, bottom_sigma = 0;  // interpolated rule: the material coordinates (overlap_kernels.hpp)
};

// The support frames of a strand clamped at its supports (ClampRule::Support, docs/accuracy.md
// "Clamps"), from its stage I shape: the tangent at each support, extrapolated linearly from the
// first (last) two edges' tangents (an O(h^2) estimate), and n0 turned about it by the prescribed
// twist (target_director).
std::pair<SupportFrame, SupportFrame> support_frames(const StrandSpec& s, const BishopRod& rod,
                                                    std::span<const double> q_elastica);

// Builds a stage over `strands` (indices into scene.strands). For every listed strand:
//   fixed_source: the vector the clamped values come from (stage I: supports from the scene, theta^0
//     = 0; stages II and III: the stage I shape, whose vertices 0, 1, n-1, n and end twists the
//     end-edge clamp keeps, and from which the support clamp takes its frames (support_frames));
//   start: the start point.
// overlaps (stage III only) must only involve listed strands.
// `models` are the scene's (StrandModels(scene)); the overload without them builds them.
StageProblem make_stage(StageKind kind, const Scene& scene, const StrandModels& models, const std::vector<int>& strands,
                        const std::vector<std::vector<double>>& fixed_source,
                        const std::vector<std::vector<double>>& start, const std::vector<SceneOverlap>& overlaps = {},
                        OverlapForm form = OverlapForm::Vector);
StageProblem make_stage(StageKind kind, const Scene& scene, const std::vector<int>& strands,
                        const std::vector<std::vector<double>>& fixed_source,
                        const std::vector<std::vector<double>>& start, const std::vector<SceneOverlap>& overlaps = {},
                        OverlapForm form = OverlapForm::Vector);

// The physical end directors a stage II/III strand must have: n0 turned by twist_start_deg about t^0
// and by twist_end_deg about t^{n-1} (right-hand rule), on the clamped edges of q.
Vec3 target_director(const StrandSpec& s, const Vec3& edge_tangent, double twist_deg);

}  // namespace iss
