// Hostile input (issue 7): every file of tests/data/hostile/, and a few inputs too large to commit,
// must be refused with a SceneError naming the file and a JSON path, never a crash or another
// exception; `iss solve BAD.json --out X` must exit with 2, say why, and leave no X behind.
// The generated stress scenes themselves must all be valid.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

#include "backends.hpp"
#include "cli.hpp"
#include "iss/result_io.hpp"
#include "iss/scene.hpp"
#include "source_tree.hpp"

using namespace iss;
using iss::test::iss_binary, iss::test::quoted, iss::test::slurp;
using iss::test::scene_path;
using iss::test::source_path;
using iss::test::stress_scene_path;
namespace fs = std::filesystem;

namespace {


// The error of a file; FAILs when it was accepted or when anything but a SceneError escaped.
void require_scene_error(const std::string& path) {
  INFO(path);
  bool refused = false;
  try {
    (void)read_scene_file(path);
  } catch (const SceneError& e) {
    refused = true;
    INFO("message: " << e.what());
    CHECK(e.file() == path);
    CHECK(!e.json_path().empty());
    CHECK(!e.reason().empty());
    CHECK(std::string(e.what()) == path + ": " + e.json_path() + ": " + e.reason());
  }  // anything else propagates: Catch2 reports the test as failed with the exception's message
  CHECK(refused);
}

fs::path scratch_dir() {
  const fs::path d = fs::temp_directory_path() / ("iss-stress-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

// Runs `iss solve FILE --out X`; requires exit code 2, a message naming the file, and no X.
void require_cli_refuses(const std::string& scene_path) {
  INFO(scene_path);
  const fs::path dir = scratch_dir();
  const fs::path out = dir / "out.json", err = dir / "stderr.txt";
  fs::remove(out);
  // Bounded: a refused file takes milliseconds; `timeout` turns a hang into exit code 124, a finding.
  const std::string cmd = "timeout 60 " + quoted(iss_binary()) + " solve " + quoted(scene_path) + " --solver newton --out " +
                          quoted(out.string()) + " >/dev/null 2>" + quoted(err.string());
  const int rc = std::system(cmd.c_str());
  REQUIRE(rc != -1);
  REQUIRE(WIFEXITED(rc));  // not killed by a signal (a crash)
  CHECK(WEXITSTATUS(rc) == 2);
  CHECK(!fs::exists(out));
  const std::string message = slurp(err.string());
  INFO("stderr: " << message);
  CHECK(message.find(scene_path) != std::string::npos);
  for (const auto& e : fs::directory_iterator(dir))  // no temporary result file left behind either
    CHECK((e.path().filename() == "stderr.txt"));
}

std::vector<std::string> hostile_files() {
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(source_path("tests/data/hostile")))
    if (e.is_regular_file()) files.push_back(e.path().string());  // results/ holds hostile result files
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

TEST_CASE("every hostile file is refused with a SceneError naming file and path", "[stress]") {
  const auto files = hostile_files();
  REQUIRE(files.size() >= 40);  // the corpus is there (scripts/stress/make-hostile.py)
  for (const auto& f : files) DYNAMIC_SECTION(fs::path(f).filename().string()) { require_scene_error(f); }
}

TEST_CASE("hostile inputs too large to commit are refused, not crashed on", "[stress]") {
  const fs::path dir = scratch_dir();
  auto write = [&](const std::string& name, const std::string& text) {
    const std::string p = (dir / name).string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  };
  const std::string scene =
      R"({"format": "iss-scene/1", "name": "x", "strands": [{"id": "a", "start": [-1, 0, 0], "end": [1, 0, 0], "length": 3}]})";
  SECTION("10 MB of whitespace") { require_scene_error(write("whitespace.json", std::string(10 << 20, ' '))); }
  SECTION("10 MB of whitespace, then a scene with an error") {
    std::string t(10 << 20, '\n');
    t += R"({"format": "iss-scene/1", "name": "x", "strands": []})";
    require_scene_error(write("whitespace-then-scene.json", t));
  }
  SECTION("a million unclosed arrays") { require_scene_error(write("open-arrays.json", std::string(1000000, '['))); }
  SECTION("a hundred thousand nested arrays as the name") {
    std::string t = R"({"format": "iss-scene/1", "name": )" + std::string(100000, '[') + std::string(100000, ']') + "}";
    require_scene_error(write("nested-name.json", t));
  }
  SECTION("a valid scene followed by 1 MB of garbage") {
    std::string t = scene + std::string(1 << 20, 'x');
    require_scene_error(write("scene-then-garbage.json", t));
  }
  SECTION("a strand array of a million nulls") {
    std::string t = R"({"format": "iss-scene/1", "name": "x", "strands": [null)";
    for (int k = 0; k < 1000000; ++k) t += ",null";
    require_scene_error(write("many-nulls.json", t + "]}"));
  }
  fs::remove_all(dir);
}

TEST_CASE("iss solve refuses every hostile file with exit code 2 and writes nothing", "[stress]") {
  REQUIRE(fs::is_regular_file(iss_binary()));
  for (const auto& f : hostile_files()) DYNAMIC_SECTION(fs::path(f).filename().string()) { require_cli_refuses(f); }
  fs::remove_all(scratch_dir());
}

TEST_CASE("the generated stress scenes are all valid", "[stress]") {
  std::set<std::string> names;
  int count = 0;
  for (const auto& e : fs::directory_iterator(source_path("studies/stress/scenes"))) {
    INFO(e.path().string());
    Scene sc;
    REQUIRE_NOTHROW(sc = read_scene_file(e.path().string()));
    CHECK(names.insert(sc.name).second);  // each scene has its own name (the study names results by it)
    ++count;
  }
  CHECK(count >= 40);
}

TEST_CASE("an absurd but valid scene (E = 1e308) ends within its budgets, honestly", "[stress]") {
  // The reader accepts E = 1e308 (finite and positive, formats.md); the stiffnesses are ~1e302 and
  // the energies ~1e299. Five iterations and 2 s per stage must end the run in a few seconds with
  // exit code 0 or 1; `timeout` turns a hang into 124.
  const fs::path dir = scratch_dir();
  std::string text = slurp(stress_scene_path("units-m"));
  const std::string e = "\"E\": 8000000000.0";
  REQUIRE(text.find(e) != std::string::npos);
  text.replace(text.find(e), e.size(), "\"E\": 1e308");
  const std::string scene = (dir / "E-1e308.json").string();
  std::ofstream(scene) << text;
  for (const std::string& solver : iss::test::built({"newton", "ipopt-exact"})) {
    DYNAMIC_SECTION(solver) {
      const fs::path out = dir / (solver + ".json");
      const std::string cmd = "timeout 20 " + quoted(iss_binary()) + " solve " + quoted(scene) + " --solver " + solver +
                              " --max-iter 5 --time-limit 2 --out " + quoted(out.string()) + " >/dev/null 2>&1";
      const int rc = std::system(cmd.c_str());
      REQUIRE(WIFEXITED(rc));
      INFO("exit code " << WEXITSTATUS(rc) << " (124: still running after 20 s)");
      CHECK((WEXITSTATUS(rc) == 0 || WEXITSTATUS(rc) == 1));
      if (WEXITSTATUS(rc) == 1) CHECK(fs::exists(out));
    }
  }
  fs::remove_all(dir);
}

namespace {

std::vector<std::string> files_in(const std::string& rel) {
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(source_path(rel)))
    if (e.is_regular_file()) files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

TEST_CASE("every hostile result file is refused with an error naming file and path, by the reader and iss check",
          "[stress]") {
  const auto files = files_in("tests/data/hostile/results");
  REQUIRE(files.size() >= 20);  // scripts/stress/make-hostile.py, and what the fuzzer found (results/fuzz/)
  const std::string scene = scene_path("case-study-v1");
  for (const auto& f : files)
    DYNAMIC_SECTION(fs::path(f).filename().string()) {
      bool refused = false;
      try {
        (void)read_result_file(f);
      } catch (const std::runtime_error& e) {  // anything else propagates and fails the test
        refused = true;
        const std::string m = e.what();
        INFO("message: " << m);
        CHECK(m.rfind(f + ": ", 0) == 0);
        CHECK(m.size() > f.size() + 2);
      }
      CHECK(refused);
      const std::string cmd = "timeout 60 " + quoted(iss_binary()) + " check " + quoted(scene) + " " + quoted(f) +
                              " >/dev/null 2>&1";
      const int rc = std::system(cmd.c_str());
      REQUIRE(WIFEXITED(rc));
      CHECK(WEXITSTATUS(rc) == 2);
    }
}

TEST_CASE("the fuzzer's seed result files read back", "[stress]") {
  const auto files = files_in("tests/data/results");
  REQUIRE(files.size() >= 3);
  for (const auto& f : files) DYNAMIC_SECTION(fs::path(f).filename().string()) {
      const LoadedResult r = read_result_file(f);
      CHECK(r.stages.size() == 3);
    }
}

TEST_CASE("a handle on a support is refused before solving, with the default back-end; the exact check stays",
          "[stress]") {
  const fs::path dir = scratch_dir();
  const std::string err = (dir / "stderr.txt").string(), out = (dir / "stdout.txt").string();
  auto solve = [&](const std::string& scene, const std::string& extra) {
    const std::string cmd = "timeout 120 " + quoted(iss_binary()) + " solve " + quoted(scene) + extra + " >" +
                            quoted(out) + " 2>" + quoted(err);
    const int rc = std::system(cmd.c_str());
    REQUIRE(WIFEXITED(rc));
    return WEXITSTATUS(rc);
  };
  // Within one edge length in plan: refused by the scene reader, before stage I (no stage line).
  const std::string on_support = source_path("tests/data/invalid-scenes/handle-on-support.json");
  CHECK(solve(on_support, "") == 2);  // the default back-end
  CHECK(slurp(err).find(on_support + ": crossings[0].handle: ") != std::string::npos);
  CHECK(slurp(out).find("elastica") == std::string::npos);
  // Farther than an edge in plan, but still nearest to clamped vertex 1 once stage II is solved: the
  // pipeline's nearest-vertex check refuses it then.
  std::string text = slurp(on_support);
  const std::string h = "[-1.0, 0.1, 0.5]";
  REQUIRE(text.find(h) != std::string::npos);
  text.replace(text.find(h), h.size(), "[-0.62, 0.05, 0.05]");
  const std::string near_support = (dir / "near-support.json").string();
  std::ofstream(near_support) << text;
  CHECK(solve(near_support, " --solver newton") == 2);
  CHECK(slurp(err).find(near_support + ": crossings[0].handle: ") != std::string::npos);
  CHECK(slurp(err).find("(after stage II) is vertex 1 of 0..10, which is clamped") != std::string::npos);
  fs::remove_all(dir);
}
