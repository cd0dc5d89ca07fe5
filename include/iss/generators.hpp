#pragma once
// Scene generators for many-strand weaves (docs/weaves.md): straight strands in plan, buckled by a
// length above their span, crossing at handles whose over/under orders alternate along every strand.
#include <string>

#include "iss/scene.hpp"

namespace iss {

enum class WeaveKind { Plain, Triaxial };
template <>
struct EnumWords<WeaveKind> {
  static constexpr const char* what = "weave";
  static constexpr std::array<std::pair<WeaveKind, const char*>, 2> words{
      {{WeaveKind::Plain, "plain-weave"}, {WeaveKind::Triaxial, "triaxial"}}};
};

struct WeaveOptions {
  // Plain weave: `rows` strands along x and `cols` along y. Triaxial: `rows` strands in each of the
  // three families at 0, 60 and 120 degrees (`cols` is not used).
  int rows = 4, cols = 4;
  double spacing = 0.5;        // m, between neighbouring parallel strands
  // l_init / span of every strand (> 1: it must buckle to cross). The rows and columns of a plain
  // weave arch alike, so at most crossings their heights differ by up to the rise, ~ span sqrt(ratio - 1),
  // and stage III pulls them together: 1.01 keeps that moderate (at 1.05 newton fails on the 20 x 20,
  // docs/weaves.md).
  double length_ratio = 1.01;
  Material material;           // the case study's timber strip by default (0.150 m x 0.006 m)
  double twist_deg = 0.0;      // twist_end_deg of every strand (twist_start_deg is 0)
  // Edges of every strand; 0: five per spacing along the longest strand, or more where the test
  // below needs them. Each strand's edge must be at most a third of the distance between the
  // crossing nearest to a support and that support, so that no crossing is nearest to a clamped vertex.
  int edges = 0;
  double offset = 0.0;  // m, the crossings' d; 0: the section thickness (the strips touch)

  // Empty when the options make a weave, else why not ("--rows: ..."), naming the option.
  std::string invalid_reason(WeaveKind kind) const;
  bool IsValid(WeaveKind kind) const { return invalid_reason(kind).empty(); }
};

// Throws std::invalid_argument with invalid_reason() when the options are not valid. The scene
// passes parse_scene (it is built through it: see scene_to_json).
Scene generate_weave(WeaveKind kind, const WeaveOptions& options);

// The scene as an iss-scene/1 document (every strand and crossing explicit, no defaults block).
std::string scene_to_json(const Scene& scene);

}  // namespace iss
