// Weave generators (docs/weaves.md). Every strand is a straight line in plan, clipped to the patch
// one spacing beyond its outermost crossings; the over/under order of a crossing comes from the
// checkerboard colouring of the line arrangement, which makes the orders alternate along every strand.
#include "iss/generators.hpp"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace iss {

namespace {

struct PlanLine {
  std::string id;
  Eigen::Vector2d start, end;
  Eigen::Vector2d direction() const { return (end - start).normalized(); }
  Eigen::Vector2d normal() const { const auto d = direction(); return {-d.y(), d.x()}; }
  double span() const { return (end - start).norm(); }
};

Eigen::Vector2d unit(double deg) {
  const double a = deg * std::numbers::pi / 180.0;
  return {std::cos(a), std::sin(a)};
}

// A strand's name: its family's letter and its index. (Appended rather than concatenated with
// operator+, where g++ 12 warns falsely of a memcpy beyond the maximum object size.)
std::string strand_name(char family, int index) { return std::string(1, family).append(std::to_string(index)); }

// Centred offsets of n parallel strands, `spacing` apart.
double centred(int m, int n, double spacing) { return (m - 0.5 * (n - 1)) * spacing; }

std::vector<PlanLine> plain_lines(const WeaveOptions& o) {
  std::vector<PlanLine> lines;
  const double half_x = 0.5 * (o.cols + 1) * o.spacing, half_y = 0.5 * (o.rows + 1) * o.spacing;
  for (int i = 0; i < o.rows; ++i) {
    const double y = centred(i, o.rows, o.spacing);
    lines.push_back({strand_name('r', i), {-half_x, y}, {half_x, y}});
  }
  for (int j = 0; j < o.cols; ++j) {
    const double x = centred(j, o.cols, o.spacing);
    lines.push_back({strand_name('c', j), {x, -half_y}, {x, half_y}});
  }
  return lines;
}

// Three families at 0, 60 and 120 degrees, `rows` strands each, clipped to the hexagon whose sides
// lie one spacing outside each family's outermost strand. The third family is shifted by half a
// spacing when `rows` is odd: with the three families' normals n0 - n1 + n2 = 0, centred offsets
// would then meet three at a point (a triangular grid), and a weave needs the kagome pattern where
// only two strands cross at a time.
std::vector<PlanLine> triaxial_lines(const WeaveOptions& o) {
  const int n = o.rows;
  const double shift = n % 2 == 1 ? 0.5 * o.spacing : 0.0;
  const double outer = centred(n - 1, n, o.spacing) + shift + o.spacing;  // the hexagon's apothem
  const char families[3] = {'a', 'b', 'c'};
  std::vector<PlanLine> lines;
  for (int f = 0; f < 3; ++f) {
    const Eigen::Vector2d d = unit(60.0 * f), nf(-d.y(), d.x());
    for (int m = 0; m < n; ++m) {
      const double p = centred(m, n, o.spacing) + (f == 2 ? shift : 0.0);
      const Eigen::Vector2d c = p * nf;
      double lo = -1e300, hi = 1e300;
      for (int g = 0; g < 3; ++g) {
        if (g == f) continue;
        const Eigen::Vector2d dg = unit(60.0 * g), ng(-dg.y(), dg.x());
        const double a = ng.dot(c), b = ng.dot(d);  // b != 0: the families are not parallel
        double u1 = (-outer - a) / b, u2 = (outer - a) / b;
        if (u1 > u2) std::swap(u1, u2);
        lo = std::max(lo, u1), hi = std::min(hi, u2);
      }
      lines.push_back({strand_name(families[f], m), c + lo * d, c + hi * d});
    }
  }
  return lines;
}

std::vector<PlanLine> lines_of(WeaveKind kind, const WeaveOptions& o) {
  return kind == WeaveKind::Plain ? plain_lines(o) : triaxial_lines(o);
}

// Where two strands cross in plan: strand a at arc position ua from its start, b at ub.
struct PlanCrossing {
  size_t a, b;
  double ua, ub;
  Eigen::Vector2d x;
};

// Every point where two strands' chords meet. Plain weaves meet a spacing from every support; in a
// triaxial hexagon the outer crossings come within sqrt(1/3) of a spacing (half a spacing across the
// hexagon's side), which the edge count must resolve.
std::vector<PlanCrossing> plan_crossings(const std::vector<PlanLine>& lines) {
  std::vector<PlanCrossing> out;
  for (size_t a = 0; a < lines.size(); ++a)
    for (size_t b = a + 1; b < lines.size(); ++b) {
      const Eigen::Vector2d da = lines[a].direction(), db = lines[b].direction();
      const double cross = da.x() * db.y() - da.y() * db.x();
      if (std::abs(cross) < 1e-9) continue;  // parallel
      // lines[a].start + ua da = lines[b].start + ub db
      const Eigen::Vector2d r = lines[b].start - lines[a].start;
      const double ua = (r.x() * db.y() - r.y() * db.x()) / cross, ub = (r.x() * da.y() - r.y() * da.x()) / cross;
      if (ua <= 0 || ua >= lines[a].span() || ub <= 0 || ub >= lines[b].span()) continue;
      out.push_back({a, b, ua, ub, lines[a].start + ua * da});
    }
  return out;
}

// The nearest any crossing comes to a support of its strands, along the strand.
double closest_to_support(const std::vector<PlanLine>& lines, const std::vector<PlanCrossing>& crossings) {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& c : crossings)
    d = std::min({d, c.ua, lines[c.a].span() - c.ua, c.ub, lines[c.b].span() - c.ub});
  return d;
}

// A crossing's nearest vertex must not be a clamped one (0, 1, n-1, n): edges at most a third of the
// nearest crossing's distance from a support keep it at vertex 3 or beyond on the straight chord,
// with room for the stage II shape to move it.
constexpr double kEdgesToNearestCrossing = 3.0;

int edges_of(const WeaveOptions& o, const std::vector<PlanLine>& lines) {
  if (o.edges > 0) return o.edges;
  double longest = 0;
  for (const auto& l : lines) longest = std::max(longest, l.span());
  const double nearest = closest_to_support(lines, plan_crossings(lines));
  return std::max({4, static_cast<int>(std::ceil(5.0 * longest / o.spacing)),
                   static_cast<int>(std::ceil(kEdgesToNearestCrossing * o.length_ratio * longest / nearest))});
}

// Height of a strand of span `span` and length `length` at arc position u along its chord: the first
// clamped-clamped buckling mode, whose small-amplitude length excess pi^2 h^2 / (4 span) fixes the
// rise h. Only used to place handles near both strands, so an estimate is enough.
double estimated_height(double span, double length, double u) {
  const double rise = 2.0 / std::numbers::pi * std::sqrt(span * (length - span));
  return 0.5 * rise * (1.0 - std::cos(2.0 * std::numbers::pi * u / span));
}

std::string fmt_num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

std::string WeaveOptions::invalid_reason(WeaveKind kind) const {
  const bool plain = kind == WeaveKind::Plain;
  constexpr int kMostStrands = 200;
  if (rows < 1 || rows > kMostStrands)
    return std::string(plain ? "--rows" : "--strands") + ": " + std::to_string(rows) + " must lie in 1.." +
           std::to_string(kMostStrands);
  if (plain && (cols < 1 || cols > kMostStrands))
    return "--cols: " + std::to_string(cols) + " must lie in 1.." + std::to_string(kMostStrands);
  if (!(std::isfinite(spacing) && spacing > 0)) return "--spacing: " + fmt_num(spacing) + " m must be positive";
  if (!(std::isfinite(length_ratio) && length_ratio > 1.0 && length_ratio <= 1.5))
    return "--length-ratio: " + fmt_num(length_ratio) +
           " must lie in (1, 1.5]: a strand crosses others only when it is longer than its span, and much longer "
           "ones loop";
  if (!(std::isfinite(material.width) && material.width > 0 && std::isfinite(material.thickness) &&
        material.thickness > 0))
    return "--section: the width and thickness must be positive";
  if (material.thickness >= material.width)
    return "--section: the thickness " + fmt_num(material.thickness) + " m must be below the width " +
           fmt_num(material.width) + " m (a strip, bent about its thin axis)";
  if (material.width > spacing)
    return "--section: the width " + fmt_num(material.width) + " m exceeds the spacing " + fmt_num(spacing) +
           " m, so neighbouring parallel strips would overlap";
  if (!(std::isfinite(twist_deg) && std::abs(twist_deg) <= 360.0))
    return "--twist: " + fmt_num(twist_deg) + " degrees must lie in [-360, 360]";
  if (!(std::isfinite(offset) && offset >= 0)) return "--offset: " + fmt_num(offset) + " m must be 0 or positive";
  if (edges != 0 && (edges < 4 || edges > 1000000))
    return "--edges: " + std::to_string(edges) + " must be 0 (automatic) or lie in 4..1000000";
  const auto lines = lines_of(kind, *this);
  const int n = edges_of(*this, lines);
  const double nearest = closest_to_support(lines, plan_crossings(lines));
  for (const auto& l : lines) {
    const double rest = length_ratio * l.span() / n;
    if (kEdgesToNearestCrossing * rest > nearest)
      return "--edges: " + std::to_string(n) + " edges give strand " + l.id + " edges of " + fmt_num(rest) +
             " m, more than a third of the " + fmt_num(nearest) +
             " m between a crossing and its support, so a crossing could fall on a clamped vertex; use at least " +
             std::to_string(static_cast<int>(std::ceil(kEdgesToNearestCrossing * length_ratio * l.span() / nearest))) +
             " edges";
  }
  return {};
}

Scene generate_weave(WeaveKind kind, const WeaveOptions& o) {
  if (const auto why = o.invalid_reason(kind); !why.empty()) throw std::invalid_argument(why);
  const auto lines = lines_of(kind, o);
  const int edges = edges_of(o, lines);
  // Colour of a plan point in the checkerboard of the line arrangement: the parity of the lines it
  // lies to the left of.
  const auto colour = [&](const Eigen::Vector2d& x) {
    int left = 0;
    for (const auto& l : lines) left += l.normal().dot(x - l.start) > 0 ? 1 : 0;
    return left % 2;
  };
  nlohmann::json crossings = nlohmann::json::array();
  for (const auto& pc : plan_crossings(lines)) {
      const size_t a = pc.a, b = pc.b;
      const double ua = pc.ua, ub = pc.ub;
      const Eigen::Vector2d da = lines[a].direction(), db = lines[b].direction();
      const double cross = da.x() * db.y() - da.y() * db.x();
      const Eigen::Vector2d& x = pc.x;
      for (size_t c = 0; c < lines.size(); ++c)
        if (c != a && c != b && std::abs(lines[c].normal().dot(x - lines[c].start)) < 1e-6 * o.spacing)
          throw std::logic_error("generate_weave: three strands meet at one point");
      // In an alternating diagram the over strand is the one whose counter-clockwise turn sweeps the
      // faces of one colour. With b counter-clockwise from a (cross > 0) a's turn sweeps the wedge
      // between da and db.
      const Eigen::Vector2d ccw_first = cross > 0 ? da : db, ccw_second = cross > 0 ? db : da;
      const size_t first = cross > 0 ? a : b, second = cross > 0 ? b : a;
      const bool first_over = colour(x + 1e-3 * o.spacing * (ccw_first + ccw_second)) == 0;
      const size_t top = first_over ? first : second, bottom = first_over ? second : first;
      const double za = estimated_height(lines[a].span(), o.length_ratio * lines[a].span(), ua);
      const double zb = estimated_height(lines[b].span(), o.length_ratio * lines[b].span(), ub);
      crossings.push_back({{"handle", {x.x(), x.y(), 0.5 * (za + zb)}}, {"order", lines[top].id + ">" + lines[bottom].id}});
  }
  nlohmann::json strands = nlohmann::json::array();
  for (const auto& l : lines)
    strands.push_back({{"id", l.id},
                       {"start", {l.start.x(), l.start.y(), 0.0}},
                       {"end", {l.end.x(), l.end.y(), 0.0}},
                       {"length", o.length_ratio * l.span()}});
  const std::string name =
      kind == WeaveKind::Plain ? "plain-weave-" + std::to_string(o.rows) + "x" + std::to_string(o.cols)
                               : "triaxial-" + std::to_string(o.rows);
  nlohmann::json doc = {
      {"format", "iss-scene/1"},
      {"name", name},
      {"defaults",
       {{"material",
         {{"E", o.material.youngs_modulus},
          {"nu", o.material.poisson_ratio},
          {"width", o.material.width},
          {"thickness", o.material.thickness},
          {"torsion", to_string(o.material.torsion)}}},
        {"edges", edges},
        {"twist_start_deg", 0.0},
        {"twist_end_deg", o.twist_deg},
        {"offset", o.offset > 0 ? o.offset : o.material.thickness}}},
      {"strands", strands},
      {"crossings", crossings}};
  return parse_scene(doc.dump(), "<generated " + name + ">");
}

std::string scene_to_json(const Scene& scene) {
  nlohmann::ordered_json strands = nlohmann::ordered_json::array(), crossings = nlohmann::ordered_json::array();
  for (const auto& s : scene.strands) {
    const auto& m = s.material;
    strands.push_back({{"id", s.id},
                       {"start", {s.start.x(), s.start.y(), s.start.z()}},
                       {"end", {s.end.x(), s.end.y(), s.end.z()}},
                       {"length", s.length},
                       {"material",
                        {{"E", m.youngs_modulus},
                         {"nu", m.poisson_ratio},
                         {"width", m.width},
                         {"thickness", m.thickness},
                         {"torsion", to_string(m.torsion)}}},
                       {"edges", s.edges},
                       {"twist_start_deg", s.twist_start_deg},
                       {"twist_end_deg", s.twist_end_deg}});
  }
  for (const auto& c : scene.crossings) {
    std::string order;
    for (const auto& id : c.order) order += (order.empty() ? "" : ">") + id;
    crossings.push_back({{"handle", {c.handle.x(), c.handle.y(), c.handle.z()}}, {"order", order}, {"offset", c.offset}});
  }
  nlohmann::ordered_json doc = {{"format", "iss-scene/1"}, {"name", scene.name}, {"strands", strands}, {"crossings", crossings}};
  return doc.dump(1) + "\n";
}

}  // namespace iss
