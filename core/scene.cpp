// The iss-scene/1 reader and validator (shared spec formats.md; schema in schemas/iss-scene-1.schema.json).
//
// Parsing goes through nlohmann's SAX interface with our own small DOM builder, so that we can
//  - report malformed JSON with line and column (computed from the byte offset here),
//  - name the JSON path of a number too large for a double,
//  - reject duplicate keys (a DOM parser silently keeps the last one), and
//  - refuse absurdly deep nesting before it costs memory or stack.
// Validation then walks the known structure by hand; every failure throws SceneError with the file,
// the JSON path and a reason. The schema expresses the per-value rules; the cross-field rules
// (length against span, supports, ids, orders) exist only here.
#include "iss/scene.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

namespace iss {

SceneError::SceneError(const std::string& file, const std::string& json_path, const std::string& reason)
    : std::runtime_error(file + ": " + json_path + ": " + reason), file_(file), path_(json_path), reason_(reason) {}

int Scene::strand_index(const std::string& id) const {
  for (size_t k = 0; k < strands.size(); ++k)
    if (strands[k].id == id) return static_cast<int>(k);
  return -1;
}

namespace {

using json = nlohmann::json;

constexpr const char* kFormat = "iss-scene/1";
constexpr int kMinEdges = 4;
constexpr int kMaxEdges = 1000000;
// No iss-scene/1 value nests deeper than 4 (root > strands > strand > material); 32 is generous.
constexpr size_t kMaxDepth = 32;
constexpr double kSmallestNormal = std::numeric_limits<double>::min();
constexpr double kStraightTol = 1e-12;  // |length - span| <= kStraightTol * span: a straight strand
constexpr double kVerticalTol = 1e-9;   // horizontal part of the chord below this fraction: vertical
constexpr double kSamePointTol = 1e-12;  // handles closer than this (relative) are the same point

// Shortest decimal text that reads back as the same double.
std::string number_text(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string vec_text(const Vec3& v) { return "(" + number_text(v.x()) + ", " + number_text(v.y()) + ", " + number_text(v.z()) + ")"; }

bool is_identifier(const std::string& k) {
  if (k.empty() || std::isdigit(static_cast<unsigned char>(k[0]))) return false;
  return std::all_of(k.begin(), k.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; });
}

bool is_strand_id(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
}

std::string json_quote(const std::string& s) { return json(s).dump(); }  // JSON-escaped, in double quotes

std::string child(const std::string& path, const std::string& key) {
  if (!is_identifier(key)) return path + "[" + json_quote(key) + "]";
  return path == "$" ? key : path + "." + key;
}

std::string child(const std::string& path, size_t index) { return path + "[" + std::to_string(index) + "]"; }

std::string type_name(const json& j) {
  switch (j.type()) {
    case json::value_t::object: return "an object";
    case json::value_t::array: return "an array";
    case json::value_t::string: return "a string";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::null: return "null";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float: return "a number";
    default: return "an unsupported value";
  }
}

// 1-based line and column (in characters, counting a UTF-8 sequence as one) of byte index `at`.
std::pair<size_t, size_t> line_column(const std::string& text, size_t at) {
  at = std::min(at, text.size());
  size_t line = 1, column = 1;
  for (size_t k = 0; k < at; ++k) {
    const unsigned char c = static_cast<unsigned char>(text[k]);
    if (c == '\n') {
      ++line;
      column = 1;
    } else if ((c & 0xC0) != 0x80) {
      ++column;
    }
  }
  return {line, column};
}

// Builds the DOM from SAX events while tracking the JSON path of the value being read.
class DomBuilder {
 public:
  DomBuilder(const std::string& file, const std::string& text) : file_(file), text_(text) {}
  json& root() { return root_; }

  bool null() { return place(json(nullptr)); }
  bool boolean(bool v) { return place(json(v)); }
  bool number_integer(json::number_integer_t v) { return place(json(v)); }
  bool number_unsigned(json::number_unsigned_t v) { return place(json(v)); }
  bool number_float(json::number_float_t v, const json::string_t&) { return place(json(v)); }
  bool string(json::string_t& v) { return place(json(std::move(v))); }
  bool binary(json::binary_t&) { fail_here("binary values are not JSON"); }

  bool start_object(std::size_t) { return open(json::object()); }
  bool start_array(std::size_t) { return open(json::array()); }
  bool end_object() { return close(); }
  bool end_array() { return close(); }

  bool key(json::string_t& k) {
    Frame& f = frames_.back();
    if (!f.keys.insert(k).second)
      throw SceneError(file_, container_path(), "duplicate key " + json_quote(k) + "; a key may appear only once in an object");
    f.key = k;
    return true;
  }

  bool parse_error(std::size_t position, const std::string& last_token, const nlohmann::detail::exception& ex) {
    // `position` counts the bytes read, the offending one included.
    auto where = [&](size_t at) {
      const auto [line, column] = line_column(text_, at);
      return "line " + std::to_string(line) + ", column " + std::to_string(column);
    };
    if (ex.id == 406)  // a number literal beyond the range of a double; point at its first character
      fail_here("number " + last_token + " at " + where(position >= last_token.size() ? position - last_token.size() : 0) +
                " is too large for a double");
    std::string detail = ex.what();
    const size_t p = detail.find("parse error");
    const size_t colon = p == std::string::npos ? std::string::npos : detail.find(": ", p);
    if (colon != std::string::npos) {
      detail = detail.substr(colon + 2);
    } else if (const size_t bracket = detail.find("] "); bracket != std::string::npos) {
      detail = detail.substr(bracket + 2);
    }
    throw SceneError(file_, "$", "malformed JSON at " + where(position == 0 ? 0 : position - 1) + ": " + detail);
  }

 private:
  struct Frame {
    json* node;
    std::set<std::string> keys;  // object: keys seen so far
    std::string key;             // object: the key whose value is being read
    size_t count = 0;            // array: elements seen so far
  };

  // Path of the innermost open container.
  std::string container_path() const {
    std::string p = "$";
    for (size_t k = 0; k + 1 < frames_.size(); ++k) p = step(p, frames_[k], /*placed=*/true);
    return p;
  }

  // Path of the value being read now (not yet placed in its container).
  std::string reading_path() const {
    return frames_.empty() ? "$" : step(container_path(), frames_.back(), /*placed=*/false);
  }

  static std::string step(const std::string& p, const Frame& f, bool placed) {
    if (f.node->is_object()) return child(p, f.key);
    return child(p, placed ? f.count - 1 : f.count);
  }

  [[noreturn]] void fail_here(const std::string& reason) const {
    throw SceneError(file_, reading_path(), reason);
  }

  json* put(json&& v) {
    if (frames_.empty()) {
      root_ = std::move(v);
      return &root_;
    }
    Frame& f = frames_.back();
    if (f.node->is_array()) {
      ++f.count;
      f.node->push_back(std::move(v));
      return &f.node->back();
    }
    json& slot = (*f.node)[f.key];
    slot = std::move(v);
    return &slot;
  }

  bool place(json&& v) {
    put(std::move(v));
    return true;
  }

  bool open(json&& container) {
    if (frames_.size() >= kMaxDepth)
      fail_here("JSON nested more than " + std::to_string(kMaxDepth) + " levels deep; no iss-scene/1 value nests like that");
    json* node = put(std::move(container));
    frames_.push_back(Frame{node, {}, {}, 0});
    return true;
  }

  bool close() {
    frames_.pop_back();
    return true;
  }

  std::string file_;
  const std::string& text_;
  json root_;
  std::vector<Frame> frames_;
};

json parse_json(const std::string& text, const std::string& file) {
  DomBuilder builder(file, text);
  json::sax_parse(text, &builder, json::input_format_t::json, /*strict=*/true, /*ignore_comments=*/false);
  return std::move(builder.root());
}

// ---- Validation helpers ---------------------------------------------------------------------

class Validator {
 public:
  explicit Validator(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& reason) const { throw SceneError(file_, path, reason); }

  const json& object(const json& j, const std::string& path) const {
    if (!j.is_object()) fail(path, "expected an object, got " + type_name(j));
    return j;
  }

  const json& array(const json& j, const std::string& path) const {
    if (!j.is_array()) fail(path, "expected an array, got " + type_name(j));
    return j;
  }

  void only_keys(const json& j, const std::string& path, std::initializer_list<const char*> allowed) const {
    for (const auto& item : j.items()) {
      if (std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return item.key() == a; })) {
        std::string list;
        for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        fail(path, "unknown key " + json_quote(item.key()) + " (allowed here: " + list + ")");
      }
    }
  }

  const json& required(const json& j, const std::string& path, const char* key, const std::string& what) const {
    const auto it = j.find(key);
    if (it == j.end()) fail(path, "missing required key " + json_quote(key) + " (" + what + ")");
    return *it;
  }

  std::string string(const json& j, const std::string& path) const {
    if (!j.is_string()) fail(path, "expected a string, got " + type_name(j));
    return j.get<std::string>();
  }

  double number(const json& j, const std::string& path) const {
    if (!j.is_number()) fail(path, "expected a number, got " + type_name(j));
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(path, "expected a finite number, got " + number_text(v));
    return v;
  }

  // A strictly positive, finite, normal (not subnormal) number; `unit` is appended in messages.
  double positive(const json& j, const std::string& path, const std::string& unit) const {
    const double v = number(j, path);
    if (!(v > 0)) fail(path, "must be positive, got " + number_text(v) + unit);
    if (v < kSmallestNormal)
      fail(path, number_text(v) + unit + " is below the smallest normal double (" + number_text(kSmallestNormal) + "); too small to compute with");
    return v;
  }

  CrossingPoint crossing_point(const json& j, const std::string& path) const {
    const std::string word = string(j, path);
    if (const auto p = from_string<CrossingPoint>(word)) return *p;
    fail(path, "unknown crossing point " + json_quote(word) + " (expected " + expected_words<CrossingPoint>() + ")");
  }

  ClampRule clamp(const json& j, const std::string& path) const {
    const std::string word = string(j, path);
    if (const auto c = from_string<ClampRule>(word)) return *c;
    fail(path, "unknown clamp " + json_quote(word) + " (expected " + expected_words<ClampRule>() + ")");
  }

  int edges(const json& j, const std::string& path) const {
    if (!j.is_number()) fail(path, "expected an integer number of edges, got " + type_name(j));
    const double v = j.get<double>();
    if (!std::isfinite(v) || std::floor(v) != v) fail(path, "expected an integer number of edges, got " + number_text(v));
    const std::string text = std::abs(v) < 1e15 ? std::to_string(static_cast<long long>(v)) : number_text(v);
    if (v < kMinEdges) fail(path, "a strand needs at least " + std::to_string(kMinEdges) + " edges, got " + text);
    if (v > kMaxEdges) fail(path, text + " edges is absurd; at most " + std::to_string(kMaxEdges) + " are allowed");
    return static_cast<int>(v);
  }

  Vec3 vec3(const json& j, const std::string& path) const {
    if (!j.is_array()) fail(path, "expected an array of 3 numbers (x, y, z), got " + type_name(j));
    if (j.size() != 3) fail(path, "expected an array of exactly 3 numbers (x, y, z), got " + std::to_string(j.size()));
    Vec3 v;
    for (size_t k = 0; k < 3; ++k) v[static_cast<Eigen::Index>(k)] = number(j[k], child(path, k));
    return v;
  }

  // Overrides the keys that `j` gives on top of `base`.
  Material material(const json& j, const std::string& path, Material m) const {
    object(j, path);
    only_keys(j, path, {"E", "nu", "width", "thickness", "torsion"});
    if (j.contains("E")) m.youngs_modulus = positive(j["E"], child(path, "E"), " Pa");
    if (j.contains("nu")) {
      const double nu = number(j["nu"], child(path, "nu"));
      if (!(nu > -1.0 && nu < 0.5)) fail(child(path, "nu"), "Poisson ratio must lie strictly between -1 and 0.5, got " + number_text(nu));
      m.poisson_ratio = nu;
    }
    if (j.contains("width")) m.width = positive(j["width"], child(path, "width"), " m");
    if (j.contains("thickness")) m.thickness = positive(j["thickness"], child(path, "thickness"), " m");
    if (j.contains("torsion")) {
      const std::string p = child(path, "torsion");
      const std::string t = string(j["torsion"], p);
      const auto torsion = from_string<TorsionModel>(t);
      if (!torsion) fail(p, "unknown torsion model " + json_quote(t) + "; expected " + expected_words<TorsionModel>());
      m.torsion = *torsion;
    }
    return m;
  }

 private:
  std::string file_;
};

struct Defaults {
  Material material;  // the built-in values of section.hpp
  bool has_material = false;
  int edges = 21;
  double twist_start_deg = 0, twist_end_deg = 0;
  double offset = 0.2;
  CrossingPoint point = CrossingPoint::NearestVertex;
  ClampRule clamp = ClampRule::EndEdge;
};

Defaults read_defaults(const Validator& v, const json& j, const std::string& path) {
  Defaults d;
  v.object(j, path);
  v.only_keys(j, path, {"material", "edges", "twist_start_deg", "twist_end_deg", "offset", "crossing_point", "clamp"});
  if (j.contains("material")) {
    d.material = v.material(j["material"], child(path, "material"), d.material);
    d.has_material = true;
  }
  if (j.contains("edges")) d.edges = v.edges(j["edges"], child(path, "edges"));
  if (j.contains("twist_start_deg")) d.twist_start_deg = v.number(j["twist_start_deg"], child(path, "twist_start_deg"));
  if (j.contains("twist_end_deg")) d.twist_end_deg = v.number(j["twist_end_deg"], child(path, "twist_end_deg"));
  if (j.contains("offset")) d.offset = v.positive(j["offset"], child(path, "offset"), " m");
  if (j.contains("crossing_point")) d.point = v.crossing_point(j["crossing_point"], child(path, "crossing_point"));
  if (j.contains("clamp")) d.clamp = v.clamp(j["clamp"], child(path, "clamp"));
  return d;
}

// The stiffnesses a material yields must be usable numbers: catches E, width or thickness whose
// products overflow or underflow even though each value alone is fine.
void check_stiffness(const Validator& v, const Material& m, const std::string& path, const std::string& strand_id) {
  const SectionStiffness s = rectangular_section(m);
  auto usable = [](double x) { return std::isfinite(x) && x >= kSmallestNormal; };
  if (!usable(s.B1) || !usable(s.B2) || !usable(s.beta))
    v.fail(path, "strand " + json_quote(strand_id) + " gets section stiffnesses B1 = " + number_text(s.B1) + ", B2 = " + number_text(s.B2) +
                     ", GJ = " + number_text(s.beta) + " N m^2, which are not all finite positive numbers; E, width or thickness is out of range");
}

StrandSpec read_strand(const Validator& v, const json& j, const std::string& path, const Defaults& d) {
  v.object(j, path);
  v.only_keys(j, path, {"id", "start", "end", "length", "material", "edges", "twist_start_deg", "twist_end_deg", "clamp"});
  StrandSpec s;
  const std::string id_path = child(path, "id");
  s.id = v.string(v.required(j, path, "id", "the strand's name, matching [A-Za-z0-9_-]+"), id_path);
  if (!is_strand_id(s.id)) v.fail(id_path, "strand id " + json_quote(s.id) + " must match [A-Za-z0-9_-]+ (letters, digits, '_' or '-')");
  s.start = v.vec3(v.required(j, path, "start", "the support x-bar_0, [x, y, z] in m"), child(path, "start"));
  s.end = v.vec3(v.required(j, path, "end", "the support x-bar_n, [x, y, z] in m"), child(path, "end"));
  s.length = v.positive(v.required(j, path, "length", "the strand's length l_init in m"), child(path, "length"), " m");
  s.material = d.material;
  std::string material_path = d.has_material ? "defaults.material" : "";
  if (j.contains("material")) {
    material_path = child(path, "material");
    s.material = v.material(j["material"], material_path, d.material);
  }
  if (!material_path.empty()) check_stiffness(v, s.material, material_path, s.id);
  s.edges = j.contains("edges") ? v.edges(j["edges"], child(path, "edges")) : d.edges;
  s.twist_start_deg = j.contains("twist_start_deg") ? v.number(j["twist_start_deg"], child(path, "twist_start_deg")) : d.twist_start_deg;
  s.twist_end_deg = j.contains("twist_end_deg") ? v.number(j["twist_end_deg"], child(path, "twist_end_deg")) : d.twist_end_deg;
  s.clamp = j.contains("clamp") ? v.clamp(j["clamp"], child(path, "clamp")) : d.clamp;

  // Geometry of the supports.
  const Vec3 chord = s.end - s.start;
  const double span = s.span();
  if (!std::isfinite(span)) v.fail(path, "the distance between start and end is too large for a double");
  const double scale = std::max(s.start.lpNorm<Eigen::Infinity>(), s.end.lpNorm<Eigen::Infinity>());
  if (span == 0 || span <= 1e-12 * scale)
    v.fail(path, "start and end coincide at " + vec_text(s.start) + "; the supports of a strand must be apart");
  if (std::hypot(chord.x(), chord.y()) < kVerticalTol * span)
    v.fail(path, "the chord from start " + vec_text(s.start) + " to end " + vec_text(s.end) +
                     " is vertical, so the plan normal n0 = z x chord is undefined");
  const std::string length_path = child(path, "length");
  if (s.length < span && span - s.length > kStraightTol * span)
    v.fail(length_path, number_text(s.length) + " m is shorter than the span " + number_text(span) +
                            " m between its supports, so the strand cannot buckle (length must exceed the span)");
  return s;
}

bool is_straight(const StrandSpec& s) { return std::abs(s.length - s.span()) <= kStraightTol * s.span(); }

CrossingSpec read_crossing(const Validator& v, const json& j, const std::string& path, const Defaults& d,
                           const std::vector<StrandSpec>& strands) {
  v.object(j, path);
  v.only_keys(j, path, {"handle", "order", "offset", "crossing_point"});
  CrossingSpec c;
  c.handle = v.vec3(v.required(j, path, "handle", "the handle point, [x, y, z] in m"), child(path, "handle"));
  const std::string order_path = child(path, "order");
  const std::string order = v.string(v.required(j, path, "order", "strand ids top to bottom, e.g. \"1>2>3\""), order_path);
  size_t from = 0;
  while (true) {
    const size_t to = order.find('>', from);
    c.order.push_back(order.substr(from, to == std::string::npos ? std::string::npos : to - from));
    if (to == std::string::npos) break;
    from = to + 1;
  }
  if (c.order.size() < 2)
    v.fail(order_path, "order " + json_quote(order) + " must name at least two strands, top to bottom, e.g. \"1>2\"");
  for (size_t k = 0; k < c.order.size(); ++k) {
    const std::string& id = c.order[k];
    if (!is_strand_id(id))
      v.fail(order_path, "order " + json_quote(order) + ": " + json_quote(id) +
                             " is not a strand id (ids match [A-Za-z0-9_-]+; write the order as ids joined by '>' without spaces, e.g. \"1>2>3\")");
    if (std::none_of(strands.begin(), strands.end(), [&](const StrandSpec& s) { return s.id == id; })) {
      std::string known;
      for (const auto& s : strands) known += (known.empty() ? "" : ", ") + s.id;
      v.fail(order_path, "order " + json_quote(order) + " names strand " + json_quote(id) + ", but no strand has that id (ids: " + known + ")");
    }
    for (size_t i = 0; i < k; ++i)
      if (c.order[i] == id) v.fail(order_path, "order " + json_quote(order) + " lists strand " + json_quote(id) + " twice");
  }
  c.offset = j.contains("offset") ? v.positive(j["offset"], child(path, "offset"), " m") : d.offset;
  c.point = j.contains("crossing_point") ? v.crossing_point(j["crossing_point"], child(path, "crossing_point")) : d.point;
  return c;
}

bool same_point(const Vec3& a, const Vec3& b) {
  return (a - b).norm() <= kSamePointTol * std::max({1.0, a.norm(), b.norm()});
}

// All crossings at one handle point together define which strand lies over which there. Each
// adjacent pair "a>b" adds the overlap (a over b); it must neither reverse an earlier relation
// (contradiction) nor repeat or short-cut one (a is already above b: the offsets could not all hold).
void check_orders(const Validator& v, const std::vector<CrossingSpec>& crossings) {
  std::vector<bool> done(crossings.size(), false);
  for (size_t g = 0; g < crossings.size(); ++g) {
    if (done[g]) continue;
    // above[a] = list of (b, crossing index): overlaps (a over b) at this handle point so far.
    std::map<std::string, std::vector<std::pair<std::string, size_t>>> above;
    // Path from `from` down to `to` through the overlaps so far, as "x > y > z" and the crossings used.
    auto path_down = [&](const std::string& from, const std::string& to, std::string& chain, std::set<size_t>& used) {
      std::map<std::string, std::pair<std::string, size_t>> parent;
      std::vector<std::string> queue{from};
      std::set<std::string> seen{from};
      for (size_t q = 0; q < queue.size(); ++q) {
        const std::string cur = queue[q];
        if (cur == to) {
          std::vector<std::string> ids{to};
          for (std::string x = to; x != from; x = parent[x].first) {
            used.insert(parent[x].second);
            ids.push_back(parent[x].first);
          }
          std::reverse(ids.begin(), ids.end());
          for (size_t k = 0; k < ids.size(); ++k) chain += (k ? " > " : "") + ids[k];
          return true;
        }
        for (const auto& [next, via] : above[cur])
          if (seen.insert(next).second) {
            parent[next] = {cur, via};
            queue.push_back(next);
          }
      }
      return false;
    };
    auto crossing_list = [](const std::set<size_t>& used) {
      std::string s;
      for (size_t k : used) s += (s.empty() ? "" : ", ") + std::string("crossings[") + std::to_string(k) + "]";
      return s;
    };
    for (size_t k = g; k < crossings.size(); ++k) {
      if (done[k] || !same_point(crossings[g].handle, crossings[k].handle)) continue;
      done[k] = true;
      const auto& order = crossings[k].order;
      const std::string path = child(child("crossings", k), "order");
      for (size_t i = 0; i + 1 < order.size(); ++i) {
        const std::string &a = order[i], &b = order[i + 1];
        std::string chain;
        std::set<size_t> used;
        if (path_down(b, a, chain, used))
          v.fail(path, "puts strand " + json_quote(a) + " above " + json_quote(b) + ", but " + crossing_list(used) +
                           " at the same handle point " + vec_text(crossings[k].handle) + " already put " + json_quote(b) +
                           " above " + json_quote(a) + " (" + chain + "): contradictory orders");
        if (path_down(a, b, chain, used)) {
          const std::string at = " at the same handle point " + vec_text(crossings[k].handle);
          if (used.size() == 1 && chain == a + " > " + b)
            v.fail(path, "repeats the overlap " + json_quote(a) + " over " + json_quote(b) + " that " + crossing_list(used) + " gives" + at +
                             "; each overlap may be given only once");
          v.fail(path, "the overlap " + json_quote(a) + " over " + json_quote(b) + " short-cuts the stack " + chain + " that " +
                           crossing_list(used) + " give" + at + "; " + json_quote(a) + " is already above " + json_quote(b) +
                           " there, and both offsets could not hold");
        }
        above[a].emplace_back(b, k);
      }
    }
  }
}

// A handle within one rest edge length e-bar of a support, in plan, sits on the strand's clamped end:
// the strand's vertex nearest to it after stage II would be one of the clamped vertices 0, 1, n-1, n
// (vertex 1 lies e-bar from the support), which select_overlaps (pipeline.cpp) refuses only once
// stages I and II are solved. Checked here in plan, so that such a scene is refused before any solve;
// the exact nearest-vertex test after stage II stays where it is.
void check_handles(const Validator& v, const Scene& scene) {
  for (size_t k = 0; k < scene.crossings.size(); ++k) {
    const CrossingSpec& c = scene.crossings[k];
    for (const std::string& id : c.order) {
      const StrandSpec& s = scene.strands[static_cast<size_t>(scene.strand_index(id))];
      const double edge = s.length / s.edges;
      for (const auto& [support, which] : {std::pair{&s.start, "start"}, std::pair{&s.end, "end"}}) {
        const double plan = std::hypot(c.handle.x() - support->x(), c.handle.y() - support->y());
        if (plan <= edge)
          v.fail(child(child("crossings", k), "handle"),
                 "the handle " + vec_text(c.handle) + " lies, in plan, " + number_text(plan) + " m from the " + which +
                     " support " + vec_text(*support) + " of strand " + json_quote(id) + ", within one rest edge length (" +
                     number_text(edge) + " m = length / edges): the strand's vertex nearest to it would be a clamped one (0, 1, " +
                     "n-1 or n); move the handle towards the middle of the strand");
      }
    }
  }
}

Scene validate(const json& root, const std::string& file) {
  const Validator v(file);
  v.object(root, "$");
  // The format decides how to read the rest, so it is checked first.
  const json& format = v.required(root, "$", "format", "\"iss-scene/1\"");
  if (v.string(format, "format") != kFormat)
    v.fail("format", "unsupported format " + format.dump() + "; this reader understands \"" + std::string(kFormat) + "\"");
  v.only_keys(root, "$", {"format", "name", "defaults", "strands", "crossings"});

  Scene scene;
  scene.source = file;
  scene.name = v.string(v.required(root, "$", "name", "the scene's name"), "name");
  if (scene.name.empty()) v.fail("name", "the scene's name must not be empty");

  const Defaults d = root.contains("defaults") ? read_defaults(v, root["defaults"], "defaults") : Defaults{};

  const json& strands = v.array(v.required(root, "$", "strands", "the list of strands"), "strands");
  if (strands.empty()) v.fail("strands", "a scene needs at least one strand, got an empty array");
  for (size_t k = 0; k < strands.size(); ++k) {
    const std::string path = child("strands", k);
    StrandSpec s = read_strand(v, strands[k], path, d);
    const int earlier = scene.strand_index(s.id);
    if (earlier >= 0) v.fail(child(path, "id"), "strand id " + json_quote(s.id) + " is already used by strands[" + std::to_string(earlier) + "]");
    scene.strands.push_back(std::move(s));
  }

  if (root.contains("crossings")) {
    const json& crossings = v.array(root["crossings"], "crossings");
    for (size_t k = 0; k < crossings.size(); ++k)
      scene.crossings.push_back(read_crossing(v, crossings[k], child("crossings", k), d, scene.strands));
  }

  // A strand exactly as long as its span is straight: fine alone, but it cannot be lifted over or under another.
  for (size_t k = 0; k < scene.crossings.size(); ++k)
    for (const std::string& id : scene.crossings[k].order) {
      const int s = scene.strand_index(id);
      if (is_straight(scene.strands[static_cast<size_t>(s)]))
        v.fail(child(child("strands", static_cast<size_t>(s)), "length"),
               number_text(scene.strands[static_cast<size_t>(s)].length) + " m equals the span between its supports, so strand " + json_quote(id) +
                   " stays straight and cannot take part in a crossing (crossings[" + std::to_string(k) + "] lists it)");
    }

  check_orders(v, scene.crossings);
  check_handles(v, scene);
  return scene;
}

}  // namespace

Scene parse_scene(const std::string& text, const std::string& file_name) {
  return validate(parse_json(text, file_name), file_name);
}

Scene read_scene_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw SceneError(path, "$", "cannot read the scene: it is a directory, not a file");
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    throw SceneError(path, "$", std::string("cannot open the scene file: ") + (err ? std::strerror(err) : "unknown error"));
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw SceneError(path, "$", "cannot read the scene file");
  return parse_scene(text.str(), path);
}

}  // namespace iss
