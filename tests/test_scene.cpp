// The iss-scene/1 reader: the case-study scenes, and one failing input per error class.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "iss/scene.hpp"
#include "source_tree.hpp"

using iss::test::scene_path;
using iss::test::source_path;

namespace {

using iss::Scene;
using iss::SceneError;
using nlohmann::json;
using Catch::Matchers::Contains;

// The SceneError that parsing `text` must raise.
SceneError error_of(const std::string& text, const std::string& file = "inline.json") {
  try {
    iss::parse_scene(text, file);
  } catch (const SceneError& e) {
    return e;
  }
  FAIL("expected a SceneError, but this scene was accepted: " << text.substr(0, 300));
  return SceneError("", "", "");
}

SceneError file_error_of(const std::string& path) {
  try {
    iss::read_scene_file(path);
  } catch (const SceneError& e) {
    return e;
  }
  FAIL("expected a SceneError, but " << path << " was accepted");
  return SceneError("", "", "");
}

void check_error(const SceneError& e, const std::string& file, const std::string& path, const std::string& fragment) {
  INFO("message: " << e.what());
  CHECK(e.file() == file);
  CHECK(e.json_path() == path);
  CHECK_THAT(e.reason(), Contains(fragment));
  CHECK(std::string(e.what()) == file + ": " + path + ": " + e.reason());
}

void check_error(const json& scene, const std::string& path, const std::string& fragment) {
  check_error(error_of(scene.dump()), "inline.json", path, fragment);
}

// A small valid scene: two strands crossing once.
json base_scene() {
  return json::parse(R"({
    "format": "iss-scene/1",
    "name": "base",
    "defaults": {"material": {"E": 1.0e10, "nu": 0.3, "width": 0.1, "thickness": 0.005, "torsion": "thin-strip"},
                 "edges": 10, "twist_start_deg": 0.0, "twist_end_deg": 30.0, "offset": 0.1},
    "strands": [
      {"id": "a", "start": [-1.0, 0.0, 0.0], "end": [1.0, 0.0, 0.0], "length": 3.0},
      {"id": "b", "start": [0.0, -1.0, 0.0], "end": [0.0, 1.0, 0.0], "length": 3.0}
    ],
    "crossings": [{"handle": [0.0, 0.0, 0.5], "order": "a>b"}]
  })");
}

Scene parse(const json& scene) { return iss::parse_scene(scene.dump(), "inline.json"); }

}  // namespace

TEST_CASE("the seven case-study scenes carry the case study's values", "[scene]") {
  const iss::Vec3 h1(0.10, 0.05, 2.00), h2(0.45, 0.26, 2.00);
  struct Expect {
    std::string stem;
    iss::Vec3 handle;
    std::vector<std::string> order;
  };
  const std::vector<Expect> expected = {
      {"case-study-v1", h1, {"1", "2", "3"}},           {"case-study-v2", h2, {"1", "2", "3"}},
      {"case-study-order-1-3-2", h1, {"1", "3", "2"}}, {"case-study-order-2-1-3", h1, {"2", "1", "3"}},
      {"case-study-order-2-3-1", h1, {"2", "3", "1"}}, {"case-study-order-3-1-2", h1, {"3", "1", "2"}},
      {"case-study-order-3-2-1", h1, {"3", "2", "1"}},
  };
  const double lengths[3] = {6.0, 5.5, 7.5}, spans[3] = {3.9, 4.0, 5.1}, directions_deg[3] = {0.0, 60.0, 120.0};
  std::set<std::vector<std::string>> orders_at_h1;
  for (const Expect& x : expected) {
    DYNAMIC_SECTION(x.stem) {
      const std::string path = scene_path(x.stem);
      const Scene s = iss::read_scene_file(path);
      CHECK(s.name == x.stem);
      CHECK(s.source == path);
      REQUIRE(s.strands.size() == 3);
      for (int k = 0; k < 3; ++k) {
        const iss::StrandSpec& st = s.strands[static_cast<size_t>(k)];
        INFO("strand " << st.id);
        CHECK(st.id == std::to_string(k + 1));
        CHECK(st.length == lengths[k]);
        CHECK(std::abs(st.span() - spans[k]) <= 1e-12);
        // Chords centred on the origin, horizontal, at 0, 60 and 120 degrees in plan.
        CHECK((st.start + st.end).norm() <= 1e-15);
        CHECK(st.start.z() == 0.0);
        CHECK(st.end.z() == 0.0);
        const iss::Vec3 chord = st.end - st.start;
        CHECK(std::abs(std::atan2(chord.y(), chord.x()) * 180.0 / M_PI - directions_deg[k]) <= 1e-12);
        CHECK(st.material.youngs_modulus == 8.0e9);
        CHECK(st.material.poisson_ratio == 0.3);
        CHECK(st.material.width == 0.150);
        CHECK(st.material.thickness == 0.006);
        CHECK(st.material.torsion == iss::TorsionModel::ThinStrip);
        CHECK(st.edges == 21);
        CHECK(st.twist_start_deg == 0.0);
        CHECK(st.twist_end_deg == 45.0);
      }
      // The exact coordinates the case study prescribes.
      CHECK(s.strands[0].start == iss::Vec3(-1.95, 0.0, 0.0));
      CHECK(s.strands[1].end == iss::Vec3(1.0, 1.7320508075688772, 0.0));
      CHECK(s.strands[2].start == iss::Vec3(1.275, -2.2083647796503185, 0.0));
      REQUIRE(s.crossings.size() == 1);
      CHECK(s.crossings[0].handle == x.handle);
      CHECK(s.crossings[0].order == x.order);
      CHECK(s.crossings[0].offset == 0.200);
    }
    if (x.handle == h1) orders_at_h1.insert(x.order);
  }
  CHECK(orders_at_h1.size() == 6);  // Figure 4: all six orders of {1, 2, 3} at h1
}

TEST_CASE("every file of the invalid-scene corpus fails with its own message", "[scene]") {
  struct Case {
    std::string file, path, fragment;
  };
  const std::vector<Case> cases = {
      {"malformed-json", "$", "malformed JSON at line 4, column 11: syntax error"},
      {"missing-format", "$", "missing required key \"format\""},
      {"wrong-format", "format", "unsupported format \"iss-scene/2\"; this reader understands \"iss-scene/1\""},
      {"unknown-key", "strands[0]", "unknown key \"colour\""},
      {"wrong-type", "strands[0].length", "expected a number, got a string"},
      {"missing-required-key", "strands[1]", "missing required key \"length\""},
      {"duplicate-key", "strands[0]", "duplicate key \"length\""},
      {"bad-vector", "strands[0].start", "expected an array of exactly 3 numbers (x, y, z), got 2"},
      {"non-positive-number", "defaults.material.width", "must be positive, got 0 m"},
      {"poisson-ratio-out-of-range", "strands[0].material.nu", "strictly between -1 and 0.5, got 0.5"},
      {"too-few-edges", "defaults.edges", "at least 4 edges, got 3"},
      {"too-many-edges", "strands[0].edges", "10000000 edges is absurd; at most 1000000"},
      {"non-integer-edges", "strands[0].edges", "expected an integer number of edges, got 21.5"},
      {"unknown-torsion", "defaults.material.torsion", "unknown torsion model \"bredt\""},
      {"section-stiffness-underflow", "defaults.material", "B2 = 0"},
      {"number-overflow", "strands[0].twist_end_deg", "number 1e999 at line 5, column 100 is too large for a double"},
      {"length-shorter-than-span", "strands[0].length", "1.9 m is shorter than the span 2 m between its supports"},
      {"straight-strand-in-crossing", "strands[1].length", "stays straight and cannot take part in a crossing (crossings[0]"},
      {"coincident-supports", "strands[0]", "start and end coincide at (-1, 0, 0)"},
      {"vertical-chord", "strands[1]", "is vertical, so the plan normal n0 = z x chord is undefined"},
      {"bad-id", "strands[0].id", "strand id \"a b\" must match [A-Za-z0-9_-]+"},
      {"repeated-id", "strands[1].id", "strand id \"a\" is already used by strands[0]"},
      {"empty-strands", "strands", "at least one strand, got an empty array"},
      {"order-unknown-id", "crossings[0].order", "names strand \"c\", but no strand has that id (ids: a, b)"},
      {"order-repeated-strand", "crossings[0].order", "order \"a>b>a\" lists strand \"a\" twice"},
      {"order-single-strand", "crossings[0].order", "must name at least two strands"},
      {"contradictory-orders", "crossings[1].order", "already put \"a\" above \"b\" (a > b): contradictory orders"},
      {"repeated-overlap", "crossings[1].order", "repeats the overlap \"a\" over \"b\" that crossings[0] gives"},
      {"handle-on-support", "crossings[0].handle",
       "lies, in plan, 0.1 m from the start support (-1, 0, 0) of strand \"a\", within one rest edge length (0.3 m"},
  };
  const std::string dir = source_path("tests/data/invalid-scenes");
  for (const Case& c : cases) {
    DYNAMIC_SECTION(c.file) {
      const std::string path = dir + "/" + c.file + ".json";
      REQUIRE(std::filesystem::is_regular_file(path));
      check_error(file_error_of(path), path, c.path, c.fragment);
    }
  }
  // The corpus and this table must not drift apart: every file is checked, each with its own message.
  std::set<std::string> listed, reasons;
  for (const Case& c : cases) listed.insert(c.file + ".json");
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    INFO("corpus file " << entry.path().filename().string() << " has no expected message in this test");
    CHECK(listed.count(entry.path().filename().string()) == 1);
  }
  for (const Case& c : cases) reasons.insert(c.fragment);
  CHECK(reasons.size() == cases.size());
}

TEST_CASE("a missing or unreadable scene file is reported", "[scene]") {
  const std::string missing = source_path("tests/data/invalid-scenes/no-such-file.json");
  check_error(file_error_of(missing), missing, "$", "cannot open the scene file: No such file or directory");
  const std::string dir = source_path("tests/data/invalid-scenes");
  check_error(file_error_of(dir), dir, "$", "it is a directory, not a file");
}

TEST_CASE("malformed JSON is reported with line and column", "[scene]") {
  check_error(error_of(""), "inline.json", "$", "malformed JSON at line 1, column 1: ");
  check_error(error_of("{\n  \"format\": \"iss-scene/1\",\n}"), "inline.json", "$", "malformed JSON at line 3, column 1:");
  check_error(error_of("{\"format\": tru}"), "inline.json", "$", "malformed JSON at line 1, column 15:");
  check_error(error_of("{} {}"), "inline.json", "$", "malformed JSON at line 1, column 4:");
  check_error(error_of("{\"format\": \"iss-scene/1\" // comment\n}"), "inline.json", "$", "malformed JSON at line 1, column 26:");
  check_error(error_of("{\"format\": \"iss\n\"}"), "inline.json", "$", "malformed JSON at line 1, column 16:");
  // Columns count characters: the two-byte e-acute is one column.
  check_error(error_of("{\"name\": \"caf\xc3\xa9\" x}"), "inline.json", "$", "malformed JSON at line 1, column 17:");
  // For ASCII text our line and column agree with nlohmann's own count.
  for (const std::string text : {"{\n\n   ]", "[1,\n 2,\n  3 4]", "{\"a\":\n\n\n   nul}", "\n\n\n\n\n      {"}) {
    std::string theirs;
    try {
      const json parsed = json::parse(text);
      FAIL("nlohmann accepted " << parsed.dump());
    } catch (const json::parse_error& e) {
      const std::string w = e.what();
      const size_t at = w.find("at line ");
      REQUIRE(at != std::string::npos);
      theirs = w.substr(at, w.find(':', at) - at);
    }
    REQUIRE(!theirs.empty());
    CHECK_THAT(error_of(text).reason(), Contains("malformed JSON " + theirs + ":"));
  }
}

TEST_CASE("the format key is checked before anything else", "[scene]") {
  json s = base_scene();
  s["format"] = 1;
  check_error(s, "format", "expected a string, got a number");
  s["format"] = "iss-result/1";
  s["colour"] = "oak";  // the format is reported, not the unknown key
  check_error(s, "format", "unsupported format \"iss-result/1\"");
  s = base_scene();
  s.erase("format");
  check_error(s, "$", "missing required key \"format\"");
}

TEST_CASE("values of the wrong JSON type name the expected type", "[scene]") {
  struct Case {
    json::json_pointer where;
    json value;
    std::string path, fragment;
  };
  const std::vector<Case> cases = {
      {json::json_pointer("/name"), 7, "name", "expected a string, got a number"},
      {json::json_pointer("/defaults"), json::array(), "defaults", "expected an object, got an array"},
      {json::json_pointer("/defaults/material"), "oak", "defaults.material", "expected an object, got a string"},
      {json::json_pointer("/defaults/material/E"), "8e9", "defaults.material.E", "expected a number, got a string"},
      {json::json_pointer("/defaults/material/torsion"), 1, "defaults.material.torsion", "expected a string, got a number"},
      {json::json_pointer("/defaults/edges"), true, "defaults.edges", "expected an integer number of edges, got a boolean"},
      {json::json_pointer("/defaults/offset"), nullptr, "defaults.offset", "expected a number, got null"},
      {json::json_pointer("/defaults/twist_end_deg"), "45", "defaults.twist_end_deg", "expected a number, got a string"},
      {json::json_pointer("/strands"), json::object(), "strands", "expected an array, got an object"},
      {json::json_pointer("/strands/0"), json::array(), "strands[0]", "expected an object, got an array"},
      {json::json_pointer("/strands/0/id"), 1, "strands[0].id", "expected a string, got a number"},
      {json::json_pointer("/strands/1/start"), "0 0 0", "strands[1].start", "expected an array of 3 numbers (x, y, z), got a string"},
      {json::json_pointer("/strands/1/end/2"), "0", "strands[1].end[2]", "expected a number, got a string"},
      {json::json_pointer("/strands/1/material"), 3, "strands[1].material", "expected an object, got a number"},
      {json::json_pointer("/strands/1/twist_start_deg"), json::array(), "strands[1].twist_start_deg", "expected a number, got an array"},
      {json::json_pointer("/crossings"), "a>b", "crossings", "expected an array, got a string"},
      {json::json_pointer("/crossings/0"), 0, "crossings[0]", "expected an object, got a number"},
      {json::json_pointer("/crossings/0/order"), json::array({"a", "b"}), "crossings[0].order", "expected a string, got an array"},
      {json::json_pointer("/crossings/0/handle"), 0.5, "crossings[0].handle", "expected an array of 3 numbers (x, y, z), got a number"},
      {json::json_pointer("/crossings/0/offset"), false, "crossings[0].offset", "expected a number, got a boolean"},
  };
  for (const Case& c : cases) {
    DYNAMIC_SECTION(c.path) {
      json s = base_scene();
      s[c.where] = c.value;
      check_error(s, c.path, c.fragment);
    }
  }
  check_error(error_of("[1, 2]"), "inline.json", "$", "expected an object, got an array");
  check_error(error_of("\"iss-scene/1\""), "inline.json", "$", "expected an object, got a string");
}

TEST_CASE("unknown keys are errors at every level and are named", "[scene]") {
  const std::vector<std::pair<std::string, std::string>> places = {
      {"", "$"},
      {"/defaults", "defaults"},
      {"/defaults/material", "defaults.material"},
      {"/strands/1", "strands[1]"},
      {"/strands/0/material", "strands[0].material"},
      {"/crossings/0", "crossings[0]"},
  };
  for (const auto& [pointer, path] : places) {
    DYNAMIC_SECTION(path) {
      json s = base_scene();
      s["strands"][0]["material"] = json::object();
      s[json::json_pointer(pointer + "/Length")] = 1;  // keys are case-sensitive
      check_error(s, path, "unknown key \"Length\" (allowed here: ");
    }
  }
  // A strand may not set an offset; only crossings and defaults can.
  json s = base_scene();
  s["strands"][0]["offset"] = 0.3;
  check_error(s, "strands[0]", "unknown key \"offset\"");
  s = base_scene();
  s["crossings"][0]["edges"] = 12;
  check_error(s, "crossings[0]", "unknown key \"edges\"");
}

TEST_CASE("missing required keys are named", "[scene]") {
  const std::vector<std::tuple<std::string, std::string, std::string, std::string>> cases = {
      {"", "name", "$", "missing required key \"name\""},
      {"", "strands", "$", "missing required key \"strands\""},
      {"/strands/0", "id", "strands[0]", "missing required key \"id\""},
      {"/strands/0", "start", "strands[0]", "missing required key \"start\""},
      {"/strands/1", "end", "strands[1]", "missing required key \"end\""},
      {"/strands/1", "length", "strands[1]", "missing required key \"length\""},
      {"/crossings/0", "handle", "crossings[0]", "missing required key \"handle\""},
      {"/crossings/0", "order", "crossings[0]", "missing required key \"order\""},
  };
  for (const auto& [pointer, key, path, fragment] : cases) {
    DYNAMIC_SECTION(path << " " << key) {
      json s = base_scene();
      s[json::json_pointer(pointer)].erase(key);
      check_error(s, path, fragment);
    }
  }
  // Everything else is optional.
  const Scene minimal = iss::parse_scene(
      R"({"format": "iss-scene/1", "name": "m", "strands": [{"id": "s", "start": [0, 0, 0], "end": [1, 0, 0], "length": 1.5}]})", "m.json");
  CHECK(minimal.crossings.empty());
  CHECK(minimal.strands.size() == 1);
}

TEST_CASE("empty arrays and strings", "[scene]") {
  json s = base_scene();
  s["strands"] = json::array();
  check_error(s, "strands", "at least one strand, got an empty array");
  s = base_scene();
  s["crossings"] = json::array();  // a scene without crossings stops meaningfully after stage II
  CHECK(parse(s).crossings.empty());
  s = base_scene();
  s["strands"][0]["start"] = json::array();
  check_error(s, "strands[0].start", "exactly 3 numbers (x, y, z), got 0");
  s = base_scene();
  s["crossings"][0]["handle"] = json::array({0, 0, 0, 1});
  check_error(s, "crossings[0].handle", "exactly 3 numbers (x, y, z), got 4");
  s = base_scene();
  s["crossings"][0]["order"] = "";
  check_error(s, "crossings[0].order", "must name at least two strands");
  s = base_scene();
  s["name"] = "";
  check_error(s, "name", "must not be empty");
  s = base_scene();
  s["strands"][0]["id"] = "";
  check_error(s, "strands[0].id", "strand id \"\" must match");
  s = base_scene();
  s["defaults"] = json::object();
  s["strands"][0]["material"] = json::object();  // empty objects override nothing
  const Scene parsed = parse(s);
  CHECK(parsed.strands[0].material.youngs_modulus == 8.0e9);
  CHECK(parsed.crossings[0].offset == 0.2);
}

TEST_CASE("huge, tiny and signed-zero numbers", "[scene]") {
  json s = base_scene();
  s["defaults"]["material"]["thickness"] = 1e-320;  // subnormal
  check_error(s, "defaults.material.thickness", "1e-320 m is below the smallest normal double");
  // Signed zero, as an integer literal and as a float literal.
  std::string minus_zero = base_scene().dump();
  minus_zero.replace(minus_zero.find("\"offset\":0.1"), 12, "\"offset\":-0");
  check_error(error_of(minus_zero), "inline.json", "defaults.offset", "must be positive, got 0 m");
  s = base_scene();
  s["defaults"]["material"]["width"] = -0.0;
  check_error(s, "defaults.material.width", "must be positive, got -0 m");
  s = base_scene();
  s["strands"][0]["length"] = -3.0;
  check_error(s, "strands[0].length", "must be positive, got -3 m");
  s = base_scene();
  s["defaults"]["material"]["E"] = 0;
  check_error(s, "defaults.material.E", "must be positive, got 0 Pa");
  // 1e308 is a finite double: a valid (if absurd) Young's modulus, its stiffnesses still finite.
  s = base_scene();
  s["strands"][1]["material"] = {{"E", 1e308}};
  CHECK(parse(s).strands[1].material.youngs_modulus == 1e308);
  // ... but with a huge width the stiffness overflows, which is reported at the material.
  s["strands"][1]["material"]["width"] = 1e100;
  check_error(s, "strands[1].material", "which are not all finite positive numbers");
  // Each thickness alone representable, its cube not.
  s = base_scene();
  s["strands"][0]["material"] = {{"thickness", 1e-110}};
  check_error(s, "strands[0].material", "strand \"a\" gets section stiffnesses");
  // Supports 1e308 apart: each coordinate finite, their distance not.
  s = base_scene();
  s["strands"][0]["start"] = {-1e308, 0, 0};
  s["strands"][0]["end"] = {1e308, 0, 0};
  s["strands"][0]["length"] = 1.7e308;
  check_error(s, "strands[0]", "the distance between start and end is too large for a double");
  // Literals beyond a double are refused while reading, with the path of the value.
  std::string text = base_scene().dump();
  text.replace(text.find("[0.0,0.0,0.5]"), 13, "[0.0,0.0,1e400]");
  check_error(error_of(text), "inline.json", "crossings[0].handle[2]", "number 1e400 at line 1, column ");
  text = base_scene().dump();
  text.replace(text.find("\"length\":3.0"), 12, "\"length\":-1e400");
  check_error(error_of(text), "inline.json", "strands[0].length", "number -1e400 at line 1");
  // A tiny underflowing literal reads as 0 and is then not positive.
  text = base_scene().dump();
  text.replace(text.find("\"offset\":0.1"), 12, "\"offset\":1e-400");
  check_error(error_of(text), "inline.json", "defaults.offset", "must be positive, got 0 m");
  // Twist angles may be any finite number.
  s = base_scene();
  s["strands"][0]["twist_end_deg"] = -1e308;
  CHECK(parse(s).strands[0].twist_end_deg == -1e308);
}

TEST_CASE("Poisson ratio and edges ranges", "[scene]") {
  auto with_nu = [](double nu) {
    json s = base_scene();
    s["defaults"]["material"]["nu"] = nu;
    return s;
  };
  check_error(with_nu(-1.0), "defaults.material.nu", "strictly between -1 and 0.5, got -1");
  check_error(with_nu(0.5), "defaults.material.nu", "got 0.5");
  CHECK(parse(with_nu(-0.99)).strands[0].material.poisson_ratio == -0.99);
  CHECK(parse(with_nu(0.4999)).strands[0].material.poisson_ratio == 0.4999);

  auto with_edges = [](const json& edges) {
    json s = base_scene();
    s["strands"][0]["edges"] = edges;
    return s;
  };
  CHECK(parse(with_edges(4)).strands[0].edges == 4);
  CHECK(parse(with_edges(1000000)).strands[0].edges == 1000000);
  CHECK(parse(with_edges(21.0)).strands[0].edges == 21);  // an integral number, as JSON Schema counts integers
  check_error(with_edges(-21), "strands[0].edges", "at least 4 edges, got -21");
  check_error(with_edges(1000001), "strands[0].edges", "1000001 edges is absurd");
  check_error(with_edges(1e300), "strands[0].edges", "1e+300 edges is absurd");
  check_error(with_edges(18446744073709551615ull), "strands[0].edges", "edges is absurd");
  check_error(with_edges(4.5), "strands[0].edges", "expected an integer number of edges, got 4.5");
}

TEST_CASE("deep nesting is an error, not a crash", "[scene]") {
  const std::string deep = std::string(10000, '[') + std::string(10000, ']');
  const SceneError e = error_of(deep);
  CHECK(e.json_path().rfind("$[0][0]", 0) == 0);
  CHECK_THAT(e.reason(), Contains("nested more than 32 levels deep"));
  // Deep nesting inside an otherwise valid scene is reported at its path.
  json s = base_scene();
  std::string text = s.dump();
  text.replace(text.find("\"name\":\"base\""), 13, "\"name\":" + std::string(1000000, '[') + std::string(1000000, ']'));
  const SceneError inner = error_of(text);
  CHECK(inner.json_path().rfind("name[0][0]", 0) == 0);
  CHECK_THAT(inner.reason(), Contains("nested more than 32 levels deep"));
  // Ordinary scenes nest four levels; that is far from the limit.
  CHECK_NOTHROW(parse(base_scene()));
}

TEST_CASE("duplicate keys are errors", "[scene]") {
  check_error(error_of(R"({"format": "iss-scene/1", "name": "a", "name": "b", "strands": []})"), "inline.json", "$",
              "duplicate key \"name\"");
  std::string text = base_scene().dump();
  text.replace(text.find("\"E\":"), 4, "\"E\":1,\"E\":");
  check_error(error_of(text), "inline.json", "defaults.material", "duplicate key \"E\"");
}

TEST_CASE("defaults, per-strand overrides and per-crossing offsets", "[scene]") {
  const Scene s = iss::parse_scene(R"({
    "format": "iss-scene/1",
    "name": "overrides",
    "defaults": {"material": {"E": 1.1e10, "thickness": 0.008}, "edges": 12, "twist_end_deg": 30, "offset": 0.25},
    "strands": [
      {"id": "plain", "start": [0, 0, 0], "end": [2, 0, 0], "length": 2.5},
      {"id": "thick", "start": [1, -1, 0], "end": [1, 1, 0], "length": 2.5, "material": {"thickness": 0.01}},
      {"id": "SV_3", "start": [0, 1, 0], "end": [2, -1, 0.5], "length": 3.5,
       "material": {"torsion": "saint-venant", "nu": 0.25, "width": 0.2, "E": 9e9},
       "edges": 30, "twist_start_deg": -10, "twist_end_deg": 0}
    ],
    "crossings": [
      {"handle": [1, 0, 0.7], "order": "plain>thick"},
      {"handle": [1.5, -0.5, 0.7], "order": "SV_3>plain", "offset": 0.15}
    ]
  })",
                                   "overrides.json");
  CHECK(s.name == "overrides");
  CHECK(s.source == "overrides.json");
  REQUIRE(s.strands.size() == 3);
  const iss::Material& plain = s.strands[0].material;
  CHECK(plain.youngs_modulus == 1.1e10);  // from defaults
  CHECK(plain.thickness == 0.008);        // from defaults
  CHECK(plain.width == 0.150);            // built in
  CHECK(plain.poisson_ratio == 0.3);      // built in
  CHECK(plain.torsion == iss::TorsionModel::ThinStrip);
  CHECK(s.strands[0].edges == 12);
  CHECK(s.strands[0].twist_start_deg == 0.0);
  CHECK(s.strands[0].twist_end_deg == 30.0);
  const iss::Material& thick = s.strands[1].material;
  CHECK(thick.thickness == 0.01);         // the strand's own
  CHECK(thick.youngs_modulus == 1.1e10);  // the rest still from defaults
  CHECK(thick.width == 0.150);
  const iss::StrandSpec& sv = s.strands[2];
  CHECK(sv.material.torsion == iss::TorsionModel::SaintVenant);
  CHECK(sv.material.poisson_ratio == 0.25);
  CHECK(sv.material.width == 0.2);
  CHECK(sv.material.youngs_modulus == 9e9);
  CHECK(sv.material.thickness == 0.008);
  CHECK(sv.edges == 30);
  CHECK(sv.twist_start_deg == -10.0);
  CHECK(sv.twist_end_deg == 0.0);
  CHECK(sv.end == iss::Vec3(2, -1, 0.5));
  REQUIRE(s.crossings.size() == 2);
  CHECK(s.crossings[0].offset == 0.25);
  CHECK(s.crossings[1].offset == 0.15);
  CHECK(s.crossings[1].order == std::vector<std::string>{"SV_3", "plain"});
  CHECK(s.strand_index("SV_3") == 2);
  CHECK(s.strand_index("sv_3") == -1);

  // No defaults at all: the built-in values.
  json b = base_scene();
  b.erase("defaults");
  const Scene builtin = parse(b);
  const iss::StrandSpec& st = builtin.strands[0];
  CHECK(st.material.youngs_modulus == 8.0e9);
  CHECK(st.material.poisson_ratio == 0.3);
  CHECK(st.material.width == 0.150);
  CHECK(st.material.thickness == 0.006);
  CHECK(st.material.torsion == iss::TorsionModel::ThinStrip);
  CHECK(st.edges == 21);
  CHECK(st.twist_start_deg == 0.0);
  CHECK(st.twist_end_deg == 0.0);
  CHECK(builtin.crossings[0].offset == 0.2);
}

TEST_CASE("length against span: shorter fails, equal is straight, allowed only without crossings", "[scene]") {
  json s = base_scene();
  s["strands"][0]["length"] = 1.5;
  check_error(s, "strands[0].length", "1.5 m is shorter than the span 2 m between its supports, so the strand cannot buckle");
  s["strands"][0]["length"] = 2.0 * (1 - 1e-9);
  check_error(s, "strands[0].length", "is shorter than the span 2 m");
  // Equal, within 1e-12 of the span: straight, fine with no crossing on it.
  for (double length : {2.0, 2.0 * (1 - 5e-13), 2.0 * (1 + 5e-13)}) {
    s = base_scene();
    s["strands"][0]["length"] = length;
    s["crossings"] = json::array();
    CHECK(parse(s).strands[0].length == length);
    s["crossings"] = base_scene()["crossings"];
    check_error(s, "strands[0].length", "stays straight and cannot take part in a crossing (crossings[0] lists it)");
  }
  // A straight strand not named by any crossing may sit beside crossing strands.
  s = base_scene();
  s["strands"].push_back({{"id", "c"}, {"start", {5, 0, 0}}, {"end", {6, 0, 0}}, {"length", 1.0}});
  CHECK(parse(s).strands.size() == 3);
}

TEST_CASE("supports: coincident and vertical chords", "[scene]") {
  json s = base_scene();
  s["strands"][1]["end"] = s["strands"][1]["start"];
  check_error(s, "strands[1]", "start and end coincide at (0, -1, 0)");
  s = base_scene();
  s["strands"][1]["end"] = {0.0, -1.0, 2.5};
  check_error(s, "strands[1]", "is vertical");
  s["strands"][1]["end"] = {1e-10, -1.0, 2.5};  // horizontal part 4e-11 of the chord
  check_error(s, "strands[1]", "is vertical");
  s["strands"][1]["end"] = {1e-6, -1.0, 2.5};  // steep but defined
  CHECK(parse(s).strands[1].span() == Approx(2.5));
  s["strands"][1]["end"] = {0.0, 1.0, 2.0};  // supports at different heights are fine
  CHECK(parse(s).strands[1].span() == Approx(std::sqrt(8.0)));
}

TEST_CASE("strand ids: pattern and uniqueness", "[scene]") {
  json s = base_scene();
  s["strands"][0]["id"] = "Az_09-x";
  s["crossings"][0]["order"] = "Az_09-x>b";
  CHECK(parse(s).strands[0].id == "Az_09-x");
  for (const std::string bad : {"a b", "a>b", "a.b", "caf\xc3\xa9", " a"}) {
    DYNAMIC_SECTION("id " << bad) {
      s = base_scene();
      s["strands"][0]["id"] = bad;
      check_error(s, "strands[0].id", "must match [A-Za-z0-9_-]+");
    }
  }
  s = base_scene();
  s["strands"][1]["id"] = "a";
  check_error(s, "strands[1].id", "already used by strands[0]");
  s["strands"][1]["id"] = "A";  // ids are case-sensitive
  s["crossings"][0]["order"] = "a>A";
  CHECK(parse(s).strands[1].id == "A");
}

TEST_CASE("crossing orders", "[scene]") {
  json s = base_scene();
  s["strands"].push_back({{"id", "c"}, {"start", {-1, -1, 0}}, {"end", {1, 1, 0}}, {"length", 3.5}});
  const json three = s;
  s["crossings"][0]["order"] = "a>b>c";
  CHECK(parse(s).crossings[0].order == std::vector<std::string>{"a", "b", "c"});

  s["crossings"][0]["order"] = "a > b";
  check_error(s, "crossings[0].order", "\"a \" is not a strand id");
  s["crossings"][0]["order"] = "a>>b";
  check_error(s, "crossings[0].order", "\"\" is not a strand id");
  s["crossings"][0]["order"] = "a>b>";
  check_error(s, "crossings[0].order", "\"\" is not a strand id");
  s["crossings"][0]["order"] = "a>d";
  check_error(s, "crossings[0].order", "names strand \"d\", but no strand has that id (ids: a, b, c)");
  s["crossings"][0]["order"] = "c>a>b>c";
  check_error(s, "crossings[0].order", "lists strand \"c\" twice");
  s["crossings"][0]["offset"] = 0;
  s["crossings"][0]["order"] = "a>b";
  check_error(s, "crossings[0].offset", "must be positive, got 0 m");

  auto with = [&](std::vector<std::pair<std::vector<double>, std::string>> crossings) {
    json x = three;
    x["crossings"] = json::array();
    for (const auto& [h, order] : crossings) x["crossings"].push_back({{"handle", h}, {"order", order}});
    return x;
  };
  const std::vector<double> h = {0, 0, 0.5}, elsewhere = {0.2, 0.2, 0.5};
  // Opposite orders at different handle points are fine: strands may weave.
  CHECK(parse(with({{h, "a>b"}, {elsewhere, "b>a"}})).crossings.size() == 2);
  // Consistent, non-repeating orders at one point are fine too.
  CHECK(parse(with({{h, "a>b"}, {h, "b>c"}})).crossings.size() == 2);
  // Direct contradiction.
  check_error(with({{h, "a>b>c"}, {h, "c>b"}}), "crossings[1].order", "contradictory orders");
  // Contradiction through a chain: a > b > c, then c above a.
  check_error(with({{h, "a>b"}, {h, "b>c"}, {h, "c>a"}}), "crossings[2].order",
              "crossings[0], crossings[1] at the same handle point (0, 0, 0.5) already put \"a\" above \"c\" (a > b > c)");
  // Within one order, relative to an earlier crossing: "b>c>a" after "a>b".
  check_error(with({{h, "a>b"}, {h, "b>c>a"}}), "crossings[1].order", "already put \"a\" above \"c\" (a > b > c)");
  // A pair already stacked through a third strand cannot also be stacked directly.
  check_error(with({{h, "a>b>c"}, {h, "a>c"}}), "crossings[1].order", "short-cuts the stack a > b > c that crossings[0] give");
  check_error(with({{h, "a>b"}, {h, "a>b"}}), "crossings[1].order", "repeats the overlap \"a\" over \"b\"");
  // Handles equal to 1e-12 relative count as the same point.
  check_error(with({{h, "a>b"}, {{0, 0, 0.5 + 1e-14}, "b>a"}}), "crossings[1].order", "contradictory orders");
  CHECK(parse(with({{h, "a>b"}, {{0, 0, 0.5 + 1e-9}, "b>a"}})).crossings.size() == 2);
}

TEST_CASE("the JSON Schema and the reader agree on keys, required keys and limits", "[scene]") {
  std::ifstream in(source_path("schemas/iss-scene-1.schema.json"));
  REQUIRE(in);
  const json schema = json::parse(in);
  CHECK(schema["$schema"] == "https://json-schema.org/draft/2020-12/schema");
  const json& defs = schema["$defs"];
  struct Level {
    std::string pointer, path;  // where in base_scene(), and its JSON path
    const json& schema;
  };
  const std::vector<Level> levels = {
      {"", "$", schema},
      {"/defaults", "defaults", schema["properties"]["defaults"]},
      {"/defaults/material", "defaults.material", defs["material"]},
      {"/strands/0", "strands[0]", defs["strand"]},
      {"/crossings/0", "crossings[0]", defs["crossing"]},
  };
  for (const Level& level : levels) {
    DYNAMIC_SECTION(level.path) {
      CHECK(level.schema["additionalProperties"] == false);
      // The reader's list of allowed keys (from its unknown-key message) is the schema's.
      json s = base_scene();
      s[json::json_pointer(level.pointer + "/no_such_key")] = 1;
      const std::string reason = error_of(s.dump()).reason();
      const std::string marker = "(allowed here: ";
      const size_t at = reason.find(marker);
      REQUIRE(at != std::string::npos);
      std::set<std::string> reader_keys, schema_keys;
      std::string list = reason.substr(at + marker.size());
      list = list.substr(0, list.find(')'));
      for (size_t from = 0; from <= list.size();) {
        const size_t comma = list.find(", ", from);
        reader_keys.insert(list.substr(from, comma == std::string::npos ? std::string::npos : comma - from));
        if (comma == std::string::npos) break;
        from = comma + 2;
      }
      for (const auto& item : level.schema["properties"].items()) schema_keys.insert(item.key());
      CHECK(reader_keys == schema_keys);
      // Each key the schema requires, the reader requires too; the others it does not.
      const std::set<std::string> required = level.schema.contains("required") ? level.schema["required"].get<std::set<std::string>>()
                                                                                 : std::set<std::string>{};
      for (const std::string& key : schema_keys) {
        json t = base_scene();
        t[json::json_pointer(level.pointer)].erase(key);
        if (required.count(key)) {
          CHECK_THAT(error_of(t.dump()).reason(), Contains("missing required key \"" + key + "\""));
        } else {
          INFO("optional key " << key);
          CHECK_NOTHROW(parse(t));
        }
      }
    }
  }
  CHECK(defs["edges"]["minimum"] == 4);
  CHECK(defs["edges"]["maximum"] == 1000000);
  CHECK(defs["positive"]["minimum"].get<double>() == std::numeric_limits<double>::min());
  CHECK(defs["material"]["properties"]["nu"]["exclusiveMinimum"] == -1);
  CHECK(defs["material"]["properties"]["nu"]["exclusiveMaximum"] == 0.5);
  CHECK(defs["id"]["pattern"] == "^[A-Za-z0-9_-]+$");
  CHECK(defs["crossing"]["properties"]["order"]["pattern"] == "^[A-Za-z0-9_-]+(>[A-Za-z0-9_-]+)+$");
  CHECK(schema["properties"]["format"]["const"] == "iss-scene/1");
}

TEST_CASE("a handle within one rest edge length of a support, in plan, is refused before any solve", "[scene]") {
  // base_scene: strands a and b of 3 m in 10 edges (e-bar = 0.3 m), supports at +-1 on the axes.
  json s = base_scene();
  s["crossings"][0]["handle"] = {0.0, 0.8, 2.0};  // 0.2 m from b's end in plan, whatever its height
  check_error(s, "crossings[0].handle", "from the end support (0, 1, 0) of strand \"b\", within one rest edge length");
  s["crossings"][0]["handle"] = {0.3, 0.0, -1.0};  // far from every support in plan: fine at any height
  CHECK_NOTHROW(parse(s));
  // The edge length is the strand's own: 40 edges make e-bar 0.075 m, so 0.2 m is far enough.
  s["crossings"][0]["handle"] = {0.0, 0.8, 0.5};
  s["strands"][1]["edges"] = 40;
  CHECK_NOTHROW(parse(s));
  // Only strands the crossing names count: a third strand ending under the handle does not.
  s = base_scene();
  s["strands"].push_back({{"id", "c"}, {"start", {0.1, 0.1, 0.0}}, {"end", {2.0, 2.0, 0.0}}, {"length", 3.5}});
  CHECK_NOTHROW(parse(s));
  s["crossings"][0]["order"] = "a>b>c";
  check_error(s, "crossings[0].handle", "of strand \"c\"");
}

TEST_CASE("crossing_point: defaults and per crossing, the crossing's wins, unknown words named", "[scene]") {
  json s = base_scene();
  CHECK(parse(s).crossings[0].point == iss::CrossingPoint::NearestVertex);  // the paper's rule by default
  s["defaults"]["crossing_point"] = "interpolated";
  CHECK(parse(s).crossings[0].point == iss::CrossingPoint::Interpolated);
  s["crossings"][0]["crossing_point"] = "nearest-vertex";
  CHECK(parse(s).crossings[0].point == iss::CrossingPoint::NearestVertex);
  s["crossings"][0]["crossing_point"] = "nearest";
  check_error(s, "crossings[0].crossing_point", "unknown crossing point \"nearest\" (expected \"nearest-vertex\" or \"interpolated\")");
  s["crossings"][0].erase("crossing_point");
  s["defaults"]["crossing_point"] = 3;
  check_error(s, "defaults.crossing_point", "expected a string");
  // Strands do not take it: it is the crossing's.
  s["defaults"].erase("crossing_point");
  s["strands"][0]["crossing_point"] = "interpolated";
  check_error(s, "strands[0]", "unknown key \"crossing_point\"");
}

TEST_CASE("clamp: defaults and per strand, the strand's wins, unknown words named", "[scene][clamp]") {
  json s = base_scene();
  CHECK(parse(s).strands[0].clamp == iss::ClampRule::EndEdge);  // the paper's rule by default
  s["defaults"]["clamp"] = "support";
  CHECK(parse(s).strands[0].clamp == iss::ClampRule::Support);
  CHECK(parse(s).strands[1].clamp == iss::ClampRule::Support);
  s["strands"][0]["clamp"] = "end-edge";
  CHECK(parse(s).strands[0].clamp == iss::ClampRule::EndEdge);
  CHECK(parse(s).strands[1].clamp == iss::ClampRule::Support);
  s["strands"][0]["clamp"] = "pinned";
  check_error(s, "strands[0].clamp", "unknown clamp \"pinned\" (expected \"end-edge\" or \"support\")");
  s["strands"][0].erase("clamp");
  s["defaults"]["clamp"] = true;
  check_error(s, "defaults.clamp", "expected a string");
  // Crossings do not take it: it is the strand's.
  s["defaults"].erase("clamp");
  s["crossings"][0]["clamp"] = "support";
  check_error(s, "crossings[0]", "unknown key \"clamp\"");
}

TEST_CASE("variants 1 and 2 have consistent twins: their interpolated twins with the support clamp", "[scene][clamp]") {
  for (const char* name : {"case-study-v1", "case-study-v2"}) {
    INFO(name);
    const Scene a = iss::read_scene_file(scene_path(std::string(name) + "-interpolated"));
    const Scene b = iss::read_scene_file(scene_path(std::string(name) + "-consistent"));
    CHECK(b.name == std::string(name) + "-consistent");
    REQUIRE(a.strands.size() == b.strands.size());
    for (size_t k = 0; k < a.strands.size(); ++k) {
      CHECK(a.strands[k].clamp == iss::ClampRule::EndEdge);
      CHECK(b.strands[k].clamp == iss::ClampRule::Support);
      CHECK(a.strands[k].start == b.strands[k].start);
      CHECK(a.strands[k].end == b.strands[k].end);
      CHECK(a.strands[k].length == b.strands[k].length);
      CHECK(a.strands[k].twist_end_deg == b.strands[k].twist_end_deg);
    }
    REQUIRE(a.crossings.size() == b.crossings.size());
    for (size_t k = 0; k < a.crossings.size(); ++k) {
      CHECK(b.crossings[k].point == iss::CrossingPoint::Interpolated);
      CHECK(a.crossings[k].handle == b.crossings[k].handle);
      CHECK(a.crossings[k].order == b.crossings[k].order);
    }
  }
}

TEST_CASE("every case-study scene has an interpolated twin that differs only in its name and crossing rule", "[scene]") {
  for (const char* name : {"case-study-v1", "case-study-v2", "case-study-order-1-3-2", "case-study-order-2-1-3",
                           "case-study-order-2-3-1", "case-study-order-3-1-2", "case-study-order-3-2-1"}) {
    INFO(name);
    const Scene a = iss::read_scene_file(scene_path(name));
    const Scene b = iss::read_scene_file(scene_path(std::string(name) + "-interpolated"));
    CHECK(b.name == a.name + "-interpolated");
    REQUIRE(a.crossings.size() == b.crossings.size());
    for (size_t k = 0; k < a.crossings.size(); ++k) {
      CHECK(a.crossings[k].point == iss::CrossingPoint::NearestVertex);
      CHECK(b.crossings[k].point == iss::CrossingPoint::Interpolated);
      CHECK(a.crossings[k].handle == b.crossings[k].handle);
      CHECK(a.crossings[k].order == b.crossings[k].order);
      CHECK(a.crossings[k].offset == b.crossings[k].offset);
    }
    REQUIRE(a.strands.size() == b.strands.size());
    for (size_t s = 0; s < a.strands.size(); ++s) {
      CHECK(a.strands[s].start == b.strands[s].start);
      CHECK(a.strands[s].end == b.strands[s].end);
      CHECK(a.strands[s].length == b.strands[s].length);
      CHECK(a.strands[s].edges == b.strands[s].edges);
      CHECK(a.strands[s].twist_end_deg == b.strands[s].twist_end_deg);
    }
  }
}
