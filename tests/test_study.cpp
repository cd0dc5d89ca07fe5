// The study runner's schedule: the back-ends of one problem take their repeats in turn.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <set>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <unistd.h>

#include "backends.hpp"
#include "iss/scene.hpp"
#include "study.hpp"

using namespace iss;
namespace fs = std::filesystem;

namespace {

nlohmann::json read_json(const fs::path& p) {
  std::ifstream f(p);
  REQUIRE(f.good());
  return nlohmann::json::parse(f);
}

std::string first_line(const fs::path& p) {
  std::ifstream f(p);
  std::string line;
  std::getline(f, line);
  return line;
}

// The header row docs/studies.md gives for `table` (runs.csv, histories.csv).
std::string documented_header(const std::string& table) {
  std::ifstream f(fs::path(ISS_SOURCE_DIR) / "docs" / "studies.md");
  for (std::string line; std::getline(f, line);)
    if (line.rfind(table + ": ", 0) == 0) return line.substr(table.size() + 2);
  return "(docs/studies.md gives no header row for " + table + ")";
}

// A fresh scratch folder and in it the study file NAME.json on single-strand.json: {"format", "name",
// "scenes"} and then `rest`, the file's other keys.
struct ScratchStudy {
  fs::path dir, file;
  ScratchStudy(const std::string& name, const std::string& rest)
      : dir(fs::temp_directory_path() / ("iss-study-" + name + "-" + std::to_string(::getpid()))),
        file(dir / (name + ".json")) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    write(name, rest);
  }
  void write(const std::string& name, const std::string& rest) const {
    std::ofstream f(file);
    f << R"({"format": "iss-study/1", "name": ")" << name << R"(", "scenes": [")" << ISS_SOURCE_DIR
      << R"(/studies/scenes/single-strand.json"], )" << rest << "}";
  }
  ~ScratchStudy() { fs::remove_all(dir); }
};

std::vector<double> starts(const fs::path& runs, const std::string& label, int edges) {
  const std::string id = "single-strand__" + label + "__tol1e-08__n" + std::to_string(edges) + "__vector";
  const auto meta = read_json(runs / (id + ".json"));
  return meta.at("repeat_starts_s").get<std::vector<double>>();
}

}  // namespace

TEST_CASE("study: the back-ends of one problem take their repeats in turn, and resume re-runs only what is missing",
          "[study]" ISS_NEEDS_IPOPT) {
  const ScratchStudy study("s", R"("solvers": [{"name": "newton", "repeats": 3}, {"name": "ipopt-exact", "repeats": 2}],
                                   "tolerances": [1e-8], "edges": [8, 12], "stages": "elastica")");
  const fs::path& dir = study.dir;
  const StudySpec spec = read_study_file(study.file.string());
  StudyRunOptions ro;
  ro.output_root = dir.string();
  ro.resume = false;
  std::ostringstream progress;
  REQUIRE(run_study(spec, ro, progress) == 0);
  const fs::path runs = dir / "s" / "runs";

  for (int n : {8, 12}) {
    INFO("edges " << n);
    const auto a = starts(runs, "newton", n), b = starts(runs, "ipopt-exact", n);
    REQUIRE(a.size() == 3);
    REQUIRE(b.size() == 2);
    // Round-robin: newton, ipopt-exact, newton, ipopt-exact, newton.
    CHECK(a[0] < b[0]);
    CHECK(b[0] < a[1]);
    CHECK(a[1] < b[1]);
    CHECK(b[1] < a[2]);
  }
  // One problem after the other: every repeat at 8 edges begins before any at 12.
  CHECK(starts(runs, "newton", 8).back() < starts(runs, "newton", 12).front());
  for (const std::string label : {"newton", "ipopt-exact"}) {
    const auto meta = read_json(runs / ("single-strand__" + label + "__tol1e-08__n8__vector.json"));
    CHECK(meta.at("wall_times_s").size() == 1);  // one stage
    CHECK(meta.at("wall_times_s")[0].size() == (label == "newton" ? 3u : 2u));
  }

  // The summary names the BLAS the run used (an unconverged end point can depend on it).
  {
    std::ifstream f(dir / "s" / "summary.md");
    const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    const auto at = text.find("Linear-algebra libraries of the process that wrote this summary: ");
    REQUIRE(at != std::string::npos);
    const std::string line = text.substr(at, text.find('\n', at) - at);
    CHECK(line.find("blas") != std::string::npos);
  }

  // Resume: only the run whose marker is gone runs again, with all its repeats.
  const auto kept = starts(runs, "newton", 12);
  fs::remove(runs / "single-strand__ipopt-exact__tol1e-08__n12__vector.json");
  ro.resume = true;
  REQUIRE(run_study(spec, ro, progress) == 0);
  CHECK(starts(runs, "newton", 12) == kept);
  const auto again = starts(runs, "ipopt-exact", 12);
  CHECK(again.size() == 2);
}

// The committed study files are what the README's commands run: each must read (which checks its
// keys and back-end names) and point at scenes that read; a stale path or key would otherwise surface
// only in a 10-minute main job.
TEST_CASE("study: every committed study file and its scenes read", "[study]") {
  std::vector<fs::path> files;
  for (const fs::path& dir : {fs::path(ISS_SOURCE_DIR) / "studies", fs::path(ISS_SOURCE_DIR) / "studies" / "stress"})
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path());
  CHECK(files.size() >= 9);  // the study files of studies/ and studies/stress/ the README names
  for (const auto& f : files) {
    INFO(f.string());
    // A study that names a back-end this build leaves out is refused, and says which option builds it.
    std::string absent;
    const nlohmann::json study = read_json(f);
    for (const auto& s : study.at("solvers")) {
      const std::string name = s.is_string() ? s.get<std::string>() : s.at("name").get<std::string>();
      for (const auto& a : absent_solvers())
        if (a.name == name && absent.empty()) absent = a.name;
    }
    if (!absent.empty()) {
      CHECK_THROWS_WITH(read_study_file(f.string()), Catch::Contains("'" + absent + "' is not part of this build"));
      continue;
    }
    StudySpec spec;
    REQUIRE_NOTHROW(spec = read_study_file(f.string()));
    CHECK(!spec.solvers.empty());
    for (const auto& sc : spec.scenes) CHECK_NOTHROW(read_scene_file(sc));
  }
}

TEST_CASE("study: runs.csv and histories.csv carry the header rows of docs/studies.md", "[study]") {
  const ScratchStudy study("c", R"("solvers": ["newton"], "edges": [8], "stages": "elastica")");
  StudyRunOptions ro;
  ro.output_root = study.dir.string();
  ro.resume = false;
  std::ostringstream progress;
  REQUIRE(run_study(read_study_file(study.file.string()), ro, progress) == 0);
  CHECK(first_line(study.dir / "c" / "runs.csv") == documented_header("runs.csv"));
  CHECK(first_line(study.dir / "c" / "histories.csv") == documented_header("histories.csv"));
}

TEST_CASE("study: an unknown stage, overlap form or frame is refused naming the file and the field", "[study]") {
  const ScratchStudy study("w", R"("solvers": ["newton"])");
  for (const auto& [rest, field] : std::vector<std::pair<std::string, std::string>>{
           {R"("solvers": ["newton"], "stages": "woven")", "stages"},
           {R"("solvers": ["newton"], "overlaps": ["vector", "sideways"])", "overlaps[1]"},
           {R"("solvers": [{"name": "newton", "frame": "frenet"}])", "solvers[0].frame"}}) {
    INFO(rest);
    study.write("w", rest);
    CHECK_THROWS_WITH(read_study_file(study.file.string()),
                      Catch::StartsWith(study.file.string() + ": " + field + ": ") && Catch::Contains("expected"));
  }
}

namespace {

// A study table without its measured times, one string per line: the columns wall_time_s,
// wall_time_min_s, wall_time_max_s and time_s, and solver_message (newton's says where its time went).
std::vector<std::string> rows_without_times(const fs::path& csv) {
  std::ifstream f(csv);
  std::vector<std::string> lines;
  std::vector<size_t> timing;
  for (std::string line; std::getline(f, line);) {
    std::vector<std::string> cells;
    std::string cell;
    bool quoted = false;
    for (char c : line) {
      if (c == '"') quoted = !quoted;
      if (c == ',' && !quoted) cells.push_back(cell), cell.clear();
      else cell += c;
    }
    cells.push_back(cell);
    if (lines.empty())
      for (size_t k = 0; k < cells.size(); ++k)
        if (cells[k].rfind("wall_time", 0) == 0 || cells[k] == "time_s" || cells[k] == "solver_message")
          timing.push_back(k);
    std::string kept;
    for (size_t k = 0; k < cells.size(); ++k)
      if (std::find(timing.begin(), timing.end(), k) == timing.end()) kept += cells[k] + ",";
    lines.push_back(kept);
  }
  return lines;
}

}  // namespace

TEST_CASE("study: N slices merged give the rows of one unsharded run", "[study][shard]") {
  const ScratchStudy study("sh", R"("solvers": [{"name": "newton", "label": "a"},
                                                {"name": "newton", "label": "b", "options": {"max_iter": 400}}],
                                    "edges": [8, 10, 12, 14, 16], "stages": "twisted")");
  const StudySpec spec = read_study_file(study.file.string());
  std::ostringstream progress;
  StudyRunOptions whole;
  whole.output_root = (study.dir / "whole").string();
  REQUIRE(run_study(spec, whole, progress) == 0);
  const auto expected = rows_without_times(study.dir / "whole" / "sh" / "runs.csv");
  REQUIRE(expected.size() == 1 + 5 * 2 * 2);  // header, 5 problems x 2 back-ends x 2 stages

  for (int n : {2, 3}) {
    INFO(n << " slices");
    const fs::path root = study.dir / ("sliced" + std::to_string(n));
    StudyRunOptions merge;
    merge.output_root = root.string();
    merge.merge = true;
    std::set<std::string> seen;
    for (int k = 1; k <= n; ++k) {
      if (k == n) CHECK_THROWS_AS(run_study(spec, merge, progress), std::runtime_error);  // a slice missing
      StudyRunOptions slice;
      slice.output_root = root.string();
      slice.shard = {k, n};
      const auto before = fs::exists(root / "sh" / "runs") ? std::distance(fs::directory_iterator(root / "sh" / "runs"),
                                                                           fs::directory_iterator{})
                                                           : 0;
      REQUIRE(run_study(spec, slice, progress) == 0);
      CHECK_FALSE(fs::exists(root / "sh" / "runs.csv"));  // the tables are the merge's
      // A slice holds whole problems: both back-ends of each of its edge counts.
      for (const auto& e : fs::directory_iterator(root / "sh" / "runs")) seen.insert(e.path().filename().string());
      const long made = static_cast<long>(seen.size()) - before;
      CHECK(made % 2 == 0);
      for (const auto& id : seen) {
        const std::string other = id.find("__a__") != std::string::npos ? std::string(id).replace(id.find("__a__"), 5, "__b__")
                                                                         : std::string(id).replace(id.find("__b__"), 5, "__a__");
        CHECK(seen.count(other) == 1);
      }
    }
    CHECK(seen.size() == 10);
    REQUIRE(run_study(spec, merge, progress) == 0);
    CHECK(rows_without_times(root / "sh" / "runs.csv") == expected);
    CHECK(rows_without_times(root / "sh" / "histories.csv") == rows_without_times(study.dir / "whole" / "sh" / "histories.csv"));
  }
  CHECK_THROWS_AS(parse_shard("0/3"), std::invalid_argument);
  CHECK_THROWS_AS(parse_shard("4/3"), std::invalid_argument);
  CHECK_THROWS_AS(parse_shard("2"), std::invalid_argument);
  CHECK(parse_shard("2/3").index == 2);
}
