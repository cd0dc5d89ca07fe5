// The study runner's schedule: the back-ends of one problem take their repeats in turn.
#include <catch2/catch.hpp>

#include <filesystem>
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
  CHECK(files.size() >= 9);  // six in studies/, three in studies/stress/ today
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
