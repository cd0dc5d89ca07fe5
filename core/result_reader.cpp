// The iss-result/1 reader (formats.md), on its own so that the fuzzer (fuzz/) can build it alone.
// Every failure throws std::runtime_error "FILE: JSON.PATH: reason".
#include <cerrno>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "iss/result_io.hpp"

namespace iss {

using nlohmann::json;

namespace {

// As the scene reader's largest edge count (core/scene.cpp).
constexpr long long kMaxVertexIndex = 1'000'000;

struct Reader {
  std::string file;
  [[noreturn]] void fail(const std::string& path, const std::string& why) const {
    throw std::runtime_error(file + ": " + path + ": " + why);
  }
  const json& at(const json& j, const std::string& key, const std::string& path) const {
    if (!j.is_object() || !j.contains(key)) fail(path, "missing key '" + key + "'");
    return j.at(key);
  }
  double num(const json& j, const std::string& path) const {
    if (j.is_null()) return std::numeric_limits<double>::quiet_NaN();  // written for a non-finite number
    if (!j.is_number()) fail(path, "expected a number");
    return j.get<double>();
  }
  std::string str(const json& j, const std::string& path) const {
    if (!j.is_string()) fail(path, "expected a string");
    return j.get<std::string>();
  }
  // A vertex index: an integer in [0, kMaxVertexIndex] (a double cast to int beyond its range is undefined).
  int index(const json& j, const std::string& path) const {
    if (!j.is_number_integer() || j.get<long long>() < 0 || j.get<long long>() > kMaxVertexIndex)
      fail(path, "expected a vertex index, an integer in [0, " + std::to_string(kMaxVertexIndex) + "]");
    return static_cast<int>(j.get<long long>());
  }
  Vec3 vec3(const json& j, const std::string& path) const {
    if (!j.is_array() || j.size() != 3) fail(path, "expected an array of 3 numbers");
    return Vec3(num(j[0], path + "[0]"), num(j[1], path + "[1]"), num(j[2], path + "[2]"));
  }
  // One of an enum's words (enum_words.hpp).
  template <WordEnum E>
  E word(const json& j, const std::string& path) const {
    const std::string w = str(j, path);
    if (const auto v = from_string<E>(w)) return *v;
    fail(path, "unknown " + std::string(EnumWords<E>::what) + " '" + w + "' (expected " + expected_words<E>() + ")");
  }
  RodEnergy energy(const json& j, const std::string& path) const {
    return {num(at(j, "bending", path), path + ".bending"), num(at(j, "twisting", path), path + ".twisting")};
  }
};

}  // namespace

LoadedResult read_result_file(const std::string& path) {
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    throw std::runtime_error(path + ": $: cannot read the file: " + (err ? std::strerror(err) : "unknown error"));
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw std::runtime_error(path + ": $: cannot read the file");
  return parse_result(text.str(), path);
}

LoadedResult parse_result(const std::string& text, const std::string& path) {
  Reader rd{path};
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number beyond a double
    throw std::runtime_error(path + ": $: malformed JSON: " + e.what());
  }
  if (rd.str(rd.at(j, "format", "$"), "format") != "iss-result/1") rd.fail("format", "expected \"iss-result/1\"");
  LoadedResult r;
  r.scene = rd.str(rd.at(j, "scene", "$"), "scene");
  r.solver = rd.str(rd.at(rd.at(j, "solver", "$"), "name", "solver"), "solver.name");
  r.overlap = rd.word<OverlapForm>(rd.at(rd.at(j, "formulation", "$"), "overlap", "formulation"), "formulation.overlap");
  if (j.contains("accuracy")) {
    const json& acc = j["accuracy"];
    const int f = rd.index(rd.at(acc, "refinement", "accuracy"), "accuracy.refinement");
    if (f < 1 || f > 4096 || (f & (f - 1)) != 0) rd.fail("accuracy.refinement", "expected a power of two from 1 to 4096");
    r.refinement = f;
  }
  const json& stages = rd.at(j, "stages", "$");
  if (!stages.is_array()) rd.fail("stages", "expected an array");
  for (size_t k = 0; k < stages.size(); ++k) {
    const std::string p = "stages[" + std::to_string(k) + "]";
    const json& s = stages[k];
    LoadedStage ls;
    ls.kind = rd.word<StageKind>(rd.at(s, "stage", p), p + ".stage");
    ls.status = rd.word<StageStatus>(rd.at(s, "status", p), p + ".status");
    ls.energy = rd.energy(rd.at(s, "energy", p), p + ".energy");
    ls.max_violation = rd.num(rd.at(s, "max_constraint_violation", p), p + ".max_constraint_violation");
    ls.kkt_residual = rd.num(rd.at(s, "kkt_residual", p), p + ".kkt_residual");
    // null where the measure could not be computed (written as infinity's JSON stand-in).
    const json& stat = rd.at(s, "stationarity", p);
    ls.stationarity = stat.is_null() ? std::numeric_limits<double>::infinity() : rd.num(stat, p + ".stationarity");
    const json& strands = rd.at(s, "strands", p);
    if (!strands.is_array()) rd.fail(p + ".strands", "expected an array");
    for (size_t i = 0; i < strands.size(); ++i) {
      const std::string sp = p + ".strands[" + std::to_string(i) + "]";
      const json& st = strands[i];
      StrandGeometry g;
      ls.ids.push_back(rd.str(rd.at(st, "id", sp), sp + ".id"));
      g.rest_edge_length = rd.num(rd.at(st, "rest_edge_length", sp), sp + ".rest_edge_length");
      const json& B = rd.at(st, "bending_stiffness", sp);
      if (!B.is_array() || B.size() != 2) rd.fail(sp + ".bending_stiffness", "expected [B1, B2]");
      g.stiffness.B1 = rd.num(B[0], sp + ".bending_stiffness[0]");
      g.stiffness.B2 = rd.num(B[1], sp + ".bending_stiffness[1]");
      g.stiffness.beta = rd.num(rd.at(st, "twisting_stiffness", sp), sp + ".twisting_stiffness");
      const json& V = rd.at(st, "vertices", sp);
      const json& D = rd.at(st, "directors", sp);
      if (!V.is_array() || !D.is_array()) rd.fail(sp, "vertices and directors must be arrays");
      for (size_t v = 0; v < V.size(); ++v) g.vertices.push_back(rd.vec3(V[v], sp + ".vertices[" + std::to_string(v) + "]"));
      for (size_t d = 0; d < D.size(); ++d) g.directors.push_back(rd.vec3(D[d], sp + ".directors[" + std::to_string(d) + "]"));
      if (g.vertices.size() != g.directors.size() + 1 || g.directors.size() < 2)
        rd.fail(sp, "needs n >= 2 directors and n + 1 vertices");
      if (st.contains("energy")) ls.strand_energy.push_back(rd.energy(st["energy"], sp + ".energy"));
      ls.geometry.push_back(std::move(g));
    }
    const json& ovl = rd.at(s, "overlaps", p);
    if (!ovl.is_array()) rd.fail(p + ".overlaps", "expected an array");
    for (size_t i = 0; i < ovl.size(); ++i) {
      const std::string op = p + ".overlaps[" + std::to_string(i) + "]";
      OverlapResult o;
      o.top = rd.str(rd.at(ovl[i], "top", op), op + ".top");
      o.bottom = rd.str(rd.at(ovl[i], "bottom", op), op + ".bottom");
      o.top_vertex = rd.index(rd.at(ovl[i], "top_vertex", op), op + ".top_vertex");
      o.bottom_vertex = rd.index(rd.at(ovl[i], "bottom_vertex", op), op + ".bottom_vertex");
      o.offset = rd.num(rd.at(ovl[i], "offset", op), op + ".offset");
      if (ovl[i].contains("crossing_point")) {
        o.point = rd.word<CrossingPoint>(ovl[i]["crossing_point"], op + ".crossing_point");
        if (o.point == CrossingPoint::Interpolated) {
          o.top_arc_length = rd.num(rd.at(ovl[i], "top_arc_length", op), op + ".top_arc_length");
          o.bottom_arc_length = rd.num(rd.at(ovl[i], "bottom_arc_length", op), op + ".bottom_arc_length");
        }
      }
      ls.overlaps.push_back(o);
    }
    r.stages.push_back(std::move(ls));
  }
  return r;
}

}  // namespace iss
