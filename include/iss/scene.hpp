#pragma once
// Scenes in the iss-scene/1 format (shared spec formats.md; schema in schemas/iss-scene-1.schema.json).
#include <stdexcept>
#include <string>
#include <vector>

#include "iss/enum_words.hpp"
#include "iss/geometry.hpp"
#include "iss/section.hpp"

namespace iss {

// How stages II and III hold a strand at its supports (docs/accuracy.md, "Clamps"): `end-edge` (the
// paper's rule) keeps vertices 0, 1, n-1, n from stage I and twists the end edges, so the clamp sits
// half an edge inside each support and moves with the edge count; `support` fixes vertices 0 and n
// only and prescribes the tangent and director at the support point itself, through a boundary
// stencil against a virtual edge (support_stencil.hpp), the same for every edge count.
enum class ClampRule { EndEdge, Support };
template <>
struct EnumWords<ClampRule> {
  static constexpr const char* what = "clamp";
  static constexpr std::array<std::pair<ClampRule, const char*>, 2> words{
      {{ClampRule::EndEdge, "end-edge"}, {ClampRule::Support, "support"}}};
};

struct StrandSpec {
  std::string id;
  Vec3 start = Vec3::Zero(), end = Vec3::Zero();  // supports x-bar_0, x-bar_n (m)
  double length = 0;                              // l_init (m); the span l_tar is |end - start|
  Material material;
  int edges = 21;
  double twist_start_deg = 0, twist_end_deg = 0;
  ClampRule clamp = ClampRule::EndEdge;
  double span() const { return (end - start).norm(); }
};

// Where a crossing's overlap sits on each strand it stacks (docs/model.md, "III. Interlaced"):
// `nearest-vertex` (the paper's rule) on the vertex nearest the handle, whose arc length jumps by up
// to half an edge from one edge count to the next; `interpolated` at the material point closest to
// the handle, inside an edge, whose arc length converges with the edge count (docs/accuracy.md).
enum class CrossingPoint { NearestVertex, Interpolated };
template <>
struct EnumWords<CrossingPoint> {
  static constexpr const char* what = "crossing point";
  static constexpr std::array<std::pair<CrossingPoint, const char*>, 2> words{
      {{CrossingPoint::NearestVertex, "nearest-vertex"}, {CrossingPoint::Interpolated, "interpolated"}}};
};

struct CrossingSpec {
  Vec3 handle = Vec3::Zero();
  std::vector<std::string> order;  // strand ids, top to bottom ("a>b>c")
  double offset = 0.2;             // d (m)
  CrossingPoint point = CrossingPoint::NearestVertex;
};

struct Scene {
  std::string name;
  std::string source;  // file the scene was read from, for messages
  std::vector<StrandSpec> strands;
  std::vector<CrossingSpec> crossings;
  int strand_index(const std::string& id) const;  // -1 when absent
};

// Bad input: what() is "FILE: JSON.PATH: reason", e.g.
// "scenes/x.json: strands[2].length: 3.1 m is shorter than the span 3.9 m between its supports".
class SceneError : public std::runtime_error {
 public:
  SceneError(const std::string& file, const std::string& json_path, const std::string& reason);
  const std::string& file() const { return file_; }
  const std::string& json_path() const { return path_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string file_, path_, reason_;
};

// Parses and validates; throws SceneError on the first problem found.
Scene parse_scene(const std::string& text, const std::string& file_name);
Scene read_scene_file(const std::string& path);

}  // namespace iss
