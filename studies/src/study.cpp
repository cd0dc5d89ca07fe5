#include "study.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "iss/solvers/registry.hpp"
#include "iss/output_file.hpp"
#include "iss/result_io.hpp"
#include "iss/stage_cache.hpp"

namespace iss {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

[[noreturn]] void fail(const std::string& file, const std::string& path, const std::string& why) {
  throw std::runtime_error(file + ": " + path + ": " + why);
}

void only_keys(const json& j, const std::set<std::string>& keys, const std::string& file, const std::string& path) {
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!keys.count(it.key())) fail(file, path + (path == "$" ? "" : ".") + it.key(), "unknown key");
}

double positive(const json& j, const std::string& file, const std::string& path) {
  if (!j.is_number() || !std::isfinite(j.get<double>()) || j.get<double>() <= 0)
    fail(file, path, "expected a positive finite number");
  return j.get<double>();
}

int positive_int(const json& j, const std::string& file, const std::string& path) {
  if (!j.is_number_integer() || j.get<long long>() < 1 || j.get<long long>() > 100'000'000)
    fail(file, path, "expected a positive integer");
  return j.get<int>();
}

// One of an enum's words (enum_words.hpp).
template <WordEnum E>
E word(const json& j, const std::string& file, const std::string& path) {
  if (!j.is_string()) fail(file, path, "expected a string: " + expected_words<E>());
  try {
    return parse_word<E>(j.get<std::string>());
  } catch (const std::invalid_argument& e) {
    fail(file, path, e.what());
  }
}

// Numbers of result files; null stands for a non-finite value (result_io.cpp).
double jnum(const json& j) { return j.is_null() ? std::numeric_limits<double>::quiet_NaN() : j.get<double>(); }

std::string fmt_g(double v, int prec = 6) {
  std::ostringstream o;
  o << std::setprecision(prec) << v;
  return o.str();
}

std::string csv_escape(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return out + "\"";
}

std::string duration(double s) {
  const int t = static_cast<int>(std::lround(s));
  std::ostringstream o;
  o << t / 60 << ":" << std::setw(2) << std::setfill('0') << t % 60;
  return o.str();
}

// The BLAS, LAPACK and MUMPS libraries mapped into this process (Linux: /proc/self/maps), resolved
// through symbolic links: an unconverged back-end's end point can depend on which BLAS rounds its
// sums (README, "Things to know"), so a summary says which one it ran on.
std::string linear_algebra_libraries() {
  std::ifstream maps("/proc/self/maps");
  if (!maps) return "unknown (no /proc/self/maps)";
  std::set<std::string> found;
  for (std::string line; std::getline(maps, line);) {
    const auto slash = line.find('/');
    if (slash == std::string::npos) continue;
    const std::string path = line.substr(slash);
    const std::string name = fs::path(path).filename().string();
    if (name.find("blas") == std::string::npos && name.find("lapack") == std::string::npos &&
        name.find("atlas") == std::string::npos && name.find("mumps") == std::string::npos)
      continue;
    std::error_code ec;
    const fs::path real = fs::canonical(path, ec);
    found.insert(ec ? path : real.string());
  }
  if (found.empty()) return "none found";
  std::string out;
  for (const auto& f : found) out += (out.empty() ? "`" : ", `") + f + "`";
  return out;
}

struct RunKey {
  std::string scene_path, scene_name;
  int edges;
  OverlapForm overlap;
  double tolerance;
  const StudySolver* solver;
  double perturbation = 0.0;
  std::uint64_t seed = 1;
  // Unperturbed runs keep the names they had before perturbations existed, so earlier results
  // still resume and compare.
  std::string id() const {
    std::ostringstream o;
    o << scene_name << "__" << solver->label << "__tol" << std::setprecision(3) << tolerance << "__n"
      << (edges == 0 ? std::string("scene") : std::to_string(edges)) << "__" << to_string(overlap);
    if (perturbation != 0.0) o << "__p" << perturbation << "__s" << seed;
    return o.str();
  }
  // The same scene, edges, overlap form, tolerance and start: the runs of one problem.
  bool same_problem(const RunKey& o) const {
    return scene_path == o.scene_path && edges == o.edges && overlap == o.overlap && tolerance == o.tolerance &&
           perturbation == o.perturbation && seed == o.seed;
  }
};

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

std::string options_text(const StudySolver& sv) {
  const SolverOptions& o = sv.options;
  std::ostringstream s;
  s << "max_iter=" << o.max_iterations << ";time_limit_s=" << o.time_limit_s << ";lbfgs_history=" << o.lbfgs_history;
  if (sv.tolerance > 0) s << ";tol=" << sv.tolerance;
  if (sv.constraint_tolerance > 0) s << ";constraint_tol=" << sv.constraint_tolerance;
  for (const auto& [k, v] : o.extra) s << ";" << k << "=" << v;
  return s.str();
}

}  // namespace

StudySpec read_study_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail(path, "$", "cannot read the file");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::parse_error& e) {
    fail(path, "$", std::string("malformed JSON: ") + e.what());
  }
  if (!j.is_object()) fail(path, "$", "expected an object");
  only_keys(j, {"format", "name", "description", "scenes", "solvers", "tolerances", "edges", "overlaps", "perturbations",
                "seeds", "repeats", "stages", "verdict", "reference_solvers"},
            path, "$");
  StudySpec s;
  s.file = path;
  if (!j.contains("format") || j["format"] != "iss-study/1") fail(path, "format", "expected \"iss-study/1\"");
  if (!j.contains("name") || !j["name"].is_string() || j["name"].get<std::string>().empty() ||
      j["name"].get<std::string>().find_first_of("/\\") != std::string::npos)
    fail(path, "name", "expected a non-empty name without slashes (it names the results folder)");
  s.name = j["name"];
  const fs::path base = fs::path(path).parent_path();
  if (!j.contains("scenes") || !j["scenes"].is_array() || j["scenes"].empty())
    fail(path, "scenes", "expected a non-empty array of scene files");
  for (size_t k = 0; k < j["scenes"].size(); ++k) {
    if (!j["scenes"][k].is_string()) fail(path, "scenes[" + std::to_string(k) + "]", "expected a file name");
    s.scenes.push_back((base / j["scenes"][k].get<std::string>()).lexically_normal().string());
  }
  if (!j.contains("solvers") || !j["solvers"].is_array() || j["solvers"].empty())
    fail(path, "solvers", "expected a non-empty array of back-ends");
  std::set<std::string> labels;
  for (size_t k = 0; k < j["solvers"].size(); ++k) {
    const std::string p = "solvers[" + std::to_string(k) + "]";
    const json& e = j["solvers"][k];
    StudySolver sv;
    if (e.is_string()) {
      sv.name = e;
    } else if (e.is_object()) {
      // "note": free text (where a configuration came from, e.g. results/tuning/), not read.
      only_keys(e, {"name", "label", "options", "frame", "elastica", "repeats", "note", "nested"}, path, p);
      if (e.contains("note") && !e["note"].is_string()) fail(path, p + ".note", "expected a string");
      if (e.contains("elastica")) {
        if (e["elastica"] != "planar" && e["elastica"] != "full" && e["elastica"] != "default")
          fail(path, p + ".elastica", "expected \"planar\", \"full\" or \"default\"");
        sv.elastica = e["elastica"];
      }
      if (e.contains("repeats")) sv.repeats = positive_int(e["repeats"], path, p + ".repeats");
      if (e.contains("frame")) {
        const json& f = e["frame"];
        if (!f.is_string() || (f != "auto" && !from_string<Frame>(f.get<std::string>())))
          fail(path, p + ".frame", "expected \"auto\", " + expected_words<Frame>());
        if (f != "auto") sv.frame = from_string<Frame>(f.get<std::string>());
      }
      if (e.contains("nested")) {
        if (!e["nested"].is_number_integer() || e["nested"].get<long long>() < 0 || e["nested"].get<long long>() > 1000000)
          fail(path, p + ".nested", "expected a non-negative integer (edges of the coarsest level; 0: off)");
        sv.nested = e["nested"].get<int>();
      }
      if (!e.contains("name") || !e["name"].is_string()) fail(path, p + ".name", "expected a back-end name");
      sv.name = e["name"];
      if (e.contains("label")) {
        if (!e["label"].is_string()) fail(path, p + ".label", "expected a string");
        sv.label = e["label"];
      }
      if (e.contains("options")) {
        const json& o = e["options"];
        if (!o.is_object()) fail(path, p + ".options", "expected an object");
        for (auto it = o.begin(); it != o.end(); ++it) {
          const std::string op = p + ".options." + it.key();
          if (it.key() == "max_iter") sv.options.max_iterations = positive_int(*it, path, op);
          else if (it.key() == "time_limit_s") sv.options.time_limit_s = positive(*it, path, op);
          else if (it.key() == "lbfgs_history") sv.options.lbfgs_history = positive_int(*it, path, op);
          else if (it.key() == "tol") sv.tolerance = positive(*it, path, op);
          else if (it.key() == "constraint_tol") sv.constraint_tolerance = positive(*it, path, op);
          else if (it->is_string()) sv.options.extra[it.key()] = it->get<std::string>();
          else if (it->is_number()) sv.options.extra[it.key()] = it->dump();
          else fail(path, op, "expected a number or a string");
        }
      }
    } else {
      fail(path, p, "expected a back-end name or {name, label, options}");
    }
    if (!find_solver(sv.name)) fail(path, p + ".name", unknown_solver_message(sv.name));
    if (find_solver(sv.name)->needs_hessian && sv.frame == Frame::Bishop)
      fail(path, p + ".frame", sv.name + " needs exact Hessians, which only the reference frame provides");
    if (sv.label.empty()) sv.label = sv.name;
    if (!labels.insert(sv.label).second) fail(path, p + ".label", "label '" + sv.label + "' used twice");
    s.solvers.push_back(sv);
  }
  if (j.contains("tolerances")) {
    if (!j["tolerances"].is_array() || j["tolerances"].empty()) fail(path, "tolerances", "expected a non-empty array");
    for (size_t k = 0; k < j["tolerances"].size(); ++k)
      s.tolerances.push_back(positive(j["tolerances"][k], path, "tolerances[" + std::to_string(k) + "]"));
  } else {
    s.tolerances = {1e-10};
  }
  if (j.contains("edges")) {
    if (!j["edges"].is_array() || j["edges"].empty()) fail(path, "edges", "expected a non-empty array");
    for (size_t k = 0; k < j["edges"].size(); ++k) {
      const auto& e = j["edges"][k];
      if (e.is_string() && e == "scene") s.edges.push_back(0);
      else {
        const int n = positive_int(e, path, "edges[" + std::to_string(k) + "]");
        if (n < 4) fail(path, "edges[" + std::to_string(k) + "]", "a strand needs at least 4 edges");
        s.edges.push_back(n);
      }
    }
  } else {
    s.edges = {0};
  }
  if (j.contains("overlaps")) {
    if (!j["overlaps"].is_array() || j["overlaps"].empty()) fail(path, "overlaps", "expected a non-empty array");
    for (size_t k = 0; k < j["overlaps"].size(); ++k) {
      s.overlaps.push_back(word<OverlapForm>(j["overlaps"][k], path, "overlaps[" + std::to_string(k) + "]"));
    }
  } else {
    s.overlaps = {OverlapForm::Vector};
  }
  if (j.contains("perturbations")) {
    const auto& a = j["perturbations"];
    if (!a.is_array() || a.empty()) fail(path, "perturbations", "expected a non-empty array");
    for (size_t k = 0; k < a.size(); ++k) {
      const std::string p = "perturbations[" + std::to_string(k) + "]";
      if (!a[k].is_number() || !std::isfinite(a[k].get<double>()) || a[k].get<double>() < 0 || a[k].get<double>() > 10)
        fail(path, p, "expected a start perturbation amplitude in [0, 10] (edge lengths and radians)");
      if (std::find(s.perturbations.begin(), s.perturbations.end(), a[k].get<double>()) != s.perturbations.end())
        fail(path, p, "amplitude listed twice");
      s.perturbations.push_back(a[k].get<double>());
    }
  } else {
    s.perturbations = {0.0};
  }
  if (j.contains("seeds")) {
    const auto& a = j["seeds"];
    if (!a.is_array() || a.empty()) fail(path, "seeds", "expected a non-empty array");
    for (size_t k = 0; k < a.size(); ++k) {
      const std::string p = "seeds[" + std::to_string(k) + "]";
      if (!a[k].is_number_integer() || a[k].get<long long>() < 0 || a[k].get<long long>() > 2'000'000'000)
        fail(path, p, "expected a seed, an integer in [0, 2000000000]");
      const auto v = static_cast<std::uint64_t>(a[k].get<long long>());
      if (std::find(s.seeds.begin(), s.seeds.end(), v) != s.seeds.end()) fail(path, p, "seed listed twice");
      s.seeds.push_back(v);
    }
  } else {
    s.seeds = {1};
  }
  if (j.contains("repeats")) s.repeats = positive_int(j["repeats"], path, "repeats");
  if (j.contains("stages")) s.last_stage = word<StageKind>(j["stages"], path, "stages");  // the last stage run
  if (j.contains("verdict")) {
    const auto& v = j["verdict"];
    if (!v.is_object()) fail(path, "verdict", "expected an object");
    only_keys(v, {"feasibility", "optimality", "stationarity"}, path, "verdict");
    if (v.contains("feasibility")) s.verdict.feasibility = positive(v["feasibility"], path, "verdict.feasibility");
    if (v.contains("optimality"))
      throw std::runtime_error(path + ": verdict.optimality: the verdict's stationarity test is now the measure of "
                                      "docs/verdict.md; give its tolerance as verdict.stationarity");
    if (v.contains("stationarity")) s.verdict.stationarity = positive(v["stationarity"], path, "verdict.stationarity");
  }
  if (j.contains("reference_solvers")) {
    if (!j["reference_solvers"].is_array()) fail(path, "reference_solvers", "expected an array of labels");
    for (size_t k = 0; k < j["reference_solvers"].size(); ++k) {
      const auto& e = j["reference_solvers"][k];
      if (!e.is_string() || !labels.count(e.get<std::string>()))
        fail(path, "reference_solvers[" + std::to_string(k) + "]", "expected the label of one of the study's solvers");
      s.reference_solvers.push_back(e);
    }
  }
  return s;
}

namespace {

// Where a study keeps its files, results/<study>/: every run's result file, and its meta file,
// whose presence marks the run as finished; runs.csv, histories.csv and summary.md beside them.
struct StudyFiles {
  fs::path root;
  fs::path result(const std::string& run) const { return root / "results" / (run + ".json"); }
  fs::path meta(const std::string& run) const { return root / "runs" / (run + ".json"); }
  bool finished(const std::string& run) const { return fs::exists(result(run)) && fs::exists(meta(run)); }
};

// ---- Enumerate -----------------------------------------------------------------------------------

// Every run of the study in the order it runs. The back-end loop is innermost, so that the runs of
// one problem (RunKey::same_problem) are consecutive.
std::vector<RunKey> enumerate_runs(const StudySpec& spec, const std::vector<Scene>& scenes) {
  std::vector<RunKey> keys;
  for (size_t s = 0; s < scenes.size(); ++s)
    for (int n : spec.edges)
      for (OverlapForm f : spec.overlaps)
        for (double tol : spec.tolerances)
          for (double amp : spec.perturbations)
            // A perturbation of 0 ignores the seed: it runs once (as seed 1), not once per seed.
            for (size_t k = 0; k < (amp == 0.0 ? size_t{1} : spec.seeds.size()); ++k)
              for (const auto& sv : spec.solvers)
                keys.push_back({spec.scenes[s], scenes[s].name, n, f, tol, &sv, amp, amp == 0.0 ? 1 : spec.seeds[k]});
  return keys;
}

// ---- Execute -------------------------------------------------------------------------------------

// "[  12/ 140]   8%  elapsed 0:42  ETA 7:15  <run>", redrawn in place.
class ProgressBar {
 public:
  ProgressBar(std::ostream& out, int total) : out_(out), total_(total) {}
  void skipped() { ++done_; }
  void finished(double seconds) { ++done_, ++fresh_, fresh_seconds_ += seconds; }
  void show(const std::string& what) const {
    const double eta = fresh_ > 0 ? fresh_seconds_ / fresh_ * (total_ - done_) : 0.0;
    out_ << "\r[" << std::setw(4) << done_ << "/" << total_ << "] " << std::setw(3) << (100 * done_ / total_) << "%  "
         << "elapsed " << duration(clock_.seconds()) << "  ETA " << (fresh_ > 0 ? duration(eta) : std::string("?:??"))
         << "  " << std::left << std::setw(60) << what.substr(0, 60) << std::right << std::flush;
  }
  double seconds() const { return clock_.seconds(); }

 private:
  std::ostream& out_;
  int total_, done_ = 0, fresh_ = 0;
  double fresh_seconds_ = 0;  // wall time of the runs made in this invocation, for the ETA
  Stopwatch clock_;
};

// A run to make: its inputs, and what its repeats have given so far.
struct PendingRun {
  const RunKey* key = nullptr;
  Scene scene;
  PipelineOptions po;
  const SolverInfo* info = nullptr;
  int repeats = 1;
  PipelineResult last;
  std::vector<std::vector<double>> times;  // [stage][repeat]
  double seconds = 0;                      // wall time of its repeats, for the progress bar's ETA
  std::vector<double> starts;              // when each repeat began, in seconds since the study's start
};

PendingRun prepare_run(const StudySpec& spec, const std::vector<Scene>& scenes, const RunKey& key) {
  PendingRun p;
  p.key = &key;
  p.scene = scenes[std::find(spec.scenes.begin(), spec.scenes.end(), key.scene_path) - spec.scenes.begin()];
  p.info = find_solver(key.solver->name);
  p.repeats = key.solver->repeats > 0 ? key.solver->repeats : spec.repeats;
  if (key.edges > 0)
    for (auto& st : p.scene.strands) st.edges = key.edges;
  p.po.last_stage = spec.last_stage;
  p.po.overlap = key.overlap;
  p.po.verdict = spec.verdict;
  p.po.solver = key.solver->options;
  // The back-end's own tolerances when the study sets them for it, else the swept one.
  p.po.solver.tolerance = key.solver->tolerance > 0 ? key.solver->tolerance : key.tolerance;
  p.po.solver.constraint_tolerance =
      key.solver->constraint_tolerance > 0 ? key.solver->constraint_tolerance : key.tolerance;
  if (key.solver->elastica != "default") p.po.planar_elastica = key.solver->elastica == "planar";
  p.po.start_perturbation = key.perturbation;
  p.po.perturbation_seed = key.seed;
  if (key.solver->frame)
    p.po.frame = *key.solver->frame;
  else
    set_auto_frame(p.po, p.info->needs_hessian, p.scene);
  return p;
}

// Per stage, the run it was taken from (empty: solved by this run).
std::vector<std::string> reused_from(const PipelineResult& r) {
  std::vector<std::string> out;
  for (const auto& st : r.stages) out.push_back(st.reused_from);
  return out;
}

// The result first, then the meta file that marks the run as finished (resume looks for both).
void write_run(const PendingRun& p, const StudyFiles& files) {
  const RunKey& key = *p.key;
  const std::string id = key.id();
  const json meta = {{"run", id},
                     {"scene", key.scene_name},
                     {"scene_file", key.scene_path},
                     {"solver", key.solver->name},
                     {"label", key.solver->label},
                     {"options", options_text(*key.solver)},
                     {"tolerance", key.tolerance},
                     {"edges", key.edges == 0 ? p.scene.strands.front().edges : key.edges},
                     {"overlap", to_string(key.overlap)},
                     {"perturbation", key.perturbation},
                     {"seed", key.seed},
                     {"frame", to_string(p.po.frame)},
                     {"elastica", p.po.planar_elastica ? "planar" : "full"},
                     {"repeats", p.repeats},
                     {"wall_times_s", p.times},
                     {"reused_from", reused_from(p.last)},
                     {"repeat_starts_s", p.starts}};
  write_output_file(files.result(id).string(), result_to_json(p.last).dump(1) + "\n");
  write_output_file(files.meta(id).string(), meta.dump(1) + "\n");
}

// Makes every run that is not finished (every run, without resume). Runs that differ only in the
// back-end go round-robin, one repeat of each back-end in turn, so that a slow phase of the machine
// falls on every back-end of the problem alike instead of on one back-end's repeats, and the timing
// ratios within a problem stay comparable. Each run is written once its last repeat ends.
// A stage that an earlier run of this invocation solved with the same inputs (the same strands,
// clamps, start, overlaps, back-end and options: stage_cache.hpp) is taken from it, repeat by repeat,
// and the run names it in reused_from: each distinct stage problem is solved once per back-end and
// repeat. Whole stages only (reuse_subproblems off), so a stage's counts are always a whole stage's;
// nested runs, whose stages add the coarser levels' costs, solve every stage.
void execute_runs(const StudySpec& spec, const std::vector<Scene>& scenes, const std::vector<RunKey>& keys,
                  const StudyFiles& files, bool resume, std::ostream& progress) {
  ProgressBar bar(progress, static_cast<int>(keys.size()));
  std::map<int, StageCache> caches;  // by repeat
  for (size_t g = 0; g < keys.size();) {
    size_t g_end = g + 1;
    while (g_end < keys.size() && keys[g_end].same_problem(keys[g])) ++g_end;
    std::vector<PendingRun> pending;
    for (size_t k = g; k < g_end; ++k) {
      if (resume && files.finished(keys[k].id())) {
        bar.skipped();
        bar.show(keys[k].id());
        continue;
      }
      pending.push_back(prepare_run(spec, scenes, keys[k]));
    }
    int most = 0;
    for (const auto& p : pending) most = std::max(most, p.repeats);
    for (int r = 0; r < most; ++r)
      for (auto& p : pending) {
        if (r >= p.repeats) continue;
        bar.show(p.key->id());
        p.starts.push_back(bar.seconds());
        Stopwatch repeat_clock;
        const StudySolver& sv = *p.key->solver;
        if (sv.nested == 0) {
          p.po.cache = &caches[r];
          p.po.run_label = p.key->id();
          p.po.reuse_subproblems = false;
        }
        p.last = sv.nested > 0 ? run_nested_pipeline(p.scene, sv.label, p.info->solve, p.po, sv.nested)
                               : run_pipeline(p.scene, sv.label, p.info->solve, p.po);
        p.times.resize(p.last.stages.size());
        for (size_t s = 0; s < p.last.stages.size(); ++s) p.times[s].push_back(p.last.stages[s].wall_time_s);
        p.seconds += repeat_clock.seconds();
        if (r + 1 == p.repeats) {
          write_run(p, files);
          bar.finished(p.seconds);
        }
      }
    g = g_end;
  }
  bar.show("done");
  progress << "\n";
}

// ---- Collect -------------------------------------------------------------------------------------

// One stage of one finished run: a line of runs.csv.
struct Row {
  std::string run, scene, label, solver, options, message;
  OverlapForm overlap = OverlapForm::Vector;
  StageKind stage = StageKind::Elastica;
  StageStatus status = StageStatus::Failed;
  SolverExit solver_exit = SolverExit::Failure;
  double tolerance = 0, perturbation = 0;
  std::uint64_t seed = 1;
  int edges = 0, iterations = 0, largest_subproblem_iterations = 0, repeats = 0;
  double edge_iterations = 0, stationarity_floor = 0;
  long ev_f = 0, ev_g = 0, ev_c = 0, ev_j = 0, ev_h = 0;
  double time_median = 0, time_min = 0, time_max = 0, energy = 0, violation = 0, kkt = 0, stationarity = 0;
  double energy_error = NAN;  // relative to the reference energy of its problem and stage, when there is one
  std::string reference_run;
  std::string reused_from;  // the run this stage was taken from (empty: solved by this run)
  json history;
};

// An enum's word read back from a run's files (written by this runner, or by an earlier version).
template <WordEnum E>
E file_word(const json& j, const fs::path& file, const std::string& field) {
  try {
    return parse_word<E>(j.get<std::string>());
  } catch (const std::exception& e) {
    fail(file.string(), field, e.what());
  }
}

// Every stage of every run, read back from its files (this invocation's runs and resumed ones alike).
std::vector<Row> collect_rows(const std::vector<RunKey>& keys, const StudyFiles& files) {
  std::vector<Row> rows;
  for (const auto& key : keys) {
    const std::string id = key.id();
    std::ifstream rf(files.result(id)), mf(files.meta(id));
    const json res = json::parse(rf), meta = json::parse(mf);
    for (size_t s = 0; s < res["stages"].size(); ++s) {
      const json& st = res["stages"][s];
      const std::string at = "stages[" + std::to_string(s) + "]";
      Row r;
      r.run = id;
      r.scene = meta["scene"];
      r.label = meta["label"];
      r.solver = meta["solver"];
      r.options = meta["options"];
      r.tolerance = meta["tolerance"];
      r.edges = meta["edges"];
      r.overlap = file_word<OverlapForm>(meta["overlap"], files.meta(id), "overlap");
      // Runs finished before perturbations existed have neither key: unperturbed, seed 1.
      r.perturbation = meta.value("perturbation", 0.0);
      r.seed = meta.value("seed", std::uint64_t{1});
      r.repeats = meta["repeats"];
      r.stage = file_word<StageKind>(st["stage"], files.result(id), at + ".stage");
      r.status = file_word<StageStatus>(st["status"], files.result(id), at + ".status");
      r.solver_exit = file_word<SolverExit>(st["solver_exit"], files.result(id), at + ".solver_exit");
      r.message = st["solver_message"];
      r.iterations = st["iterations"];
      // Results written before the field existed lack it: 0, "not recorded".
      r.largest_subproblem_iterations = st.value("largest_subproblem_iterations", 0);
      r.edge_iterations = st.value("edge_iterations", 0.0);
      r.stationarity_floor = st["stationarity_floor"].is_null() ? std::nan("") : jnum(st["stationarity_floor"]);
      const json& ev = st["evaluations"];
      r.ev_f = ev["energy"], r.ev_g = ev["gradient"], r.ev_c = ev["constraints"], r.ev_j = ev["jacobian"];
      r.ev_h = ev["hessian"];
      std::vector<double> t = meta["wall_times_s"][s].get<std::vector<double>>();
      r.time_median = median(t);
      r.time_min = *std::min_element(t.begin(), t.end());
      r.time_max = *std::max_element(t.begin(), t.end());
      r.energy = jnum(st["energy"]["total"]);
      r.violation = jnum(st["max_constraint_violation"]);
      r.kkt = jnum(st["kkt_residual"]);
      r.stationarity = st["stationarity"].is_null() ? std::numeric_limits<double>::infinity() : jnum(st["stationarity"]);
      r.history = st["history"];
      // Runs written before the stage cache existed have no reused_from: every stage their own.
      if (meta.contains("reused_from") && s < meta["reused_from"].size()) r.reused_from = meta["reused_from"][s].get<std::string>();
      rows.push_back(std::move(r));
    }
  }
  return rows;
}

// Runs with a stage that did not converge.
int count_unconverged_runs(const std::vector<Row>& rows) {
  std::set<std::string> bad;
  for (const auto& r : rows)
    if (r.status != StageStatus::Converged) bad.insert(r.run);
  return static_cast<int>(bad.size());
}

// ---- Reference energies --------------------------------------------------------------------------

// The problems whose energies compare: one scene at one edge count and overlap form, one stage.
struct ReferenceKey {
  std::string scene;
  int edges = 0;
  OverlapForm overlap = OverlapForm::Vector;
  StageKind stage = StageKind::Elastica;
  auto operator<=>(const ReferenceKey&) const = default;
};
ReferenceKey reference_key(const Row& r) { return {r.scene, r.edges, r.overlap, r.stage}; }

struct ReferenceEnergy {
  double energy = 0;
  std::string run;
  bool from_reference_solver = false;  // else the lowest converged energy of any back-end, flagged "(any)"
  std::string source() const { return (from_reference_solver ? "" : "(any) ") + run; }
};
using ReferenceEnergies = std::map<ReferenceKey, ReferenceEnergy>;

// The lowest converged energy of each problem and stage among the study's reference back-ends;
// without any, the lowest converged energy of any back-end.
ReferenceEnergies reference_energies(const StudySpec& spec, const std::vector<Row>& rows) {
  const auto is_reference = [&](const Row& r) {
    return std::find(spec.reference_solvers.begin(), spec.reference_solvers.end(), r.label) !=
           spec.reference_solvers.end();
  };
  ReferenceEnergies ref;
  for (const bool reference_pass : {true, false})
    for (const auto& r : rows) {
      if (r.status != StageStatus::Converged || (reference_pass && !is_reference(r))) continue;
      const ReferenceKey key = reference_key(r);
      const auto it = ref.find(key);
      if (!reference_pass && it != ref.end() && it->second.from_reference_solver) continue;
      if (it == ref.end() || r.energy < it->second.energy) ref[key] = {r.energy, r.run, reference_pass};
    }
  return ref;
}

void attach_energy_errors(std::vector<Row>& rows, const ReferenceEnergies& ref) {
  for (auto& r : rows) {
    const auto it = ref.find(reference_key(r));
    if (it == ref.end()) continue;
    r.energy_error = std::abs(r.energy - it->second.energy) / std::max(std::abs(it->second.energy), 1e-300);
    r.reference_run = it->second.source();
  }
}

// ---- Write ---------------------------------------------------------------------------------------

// The header rows of runs.csv and histories.csv: a contract documented in docs/studies.md and read by
// studies/figures/study_csv.py (tests/test_study.cpp holds this side to it). The rows below follow it.
constexpr const char* kRunsColumns =
    "run,scene,solver,label,options,tolerance,edges,overlap,perturbation,seed,stage,status,solver_exit,iterations,"
    "evals_energy,evals_gradient,evals_constraints,evals_jacobian,evals_hessian,repeats,wall_time_s,"
    "wall_time_min_s,wall_time_max_s,energy,energy_error,reference_run,max_violation,kkt_residual,solver_message,"
    "largest_subproblem_iterations,stationarity,stationarity_floor,edge_iterations,reused_from";
constexpr const char* kHistoriesColumns =
    "run,scene,label,tolerance,edges,overlap,perturbation,seed,stage,iteration,energy,energy_error,max_violation,"
    "time_s,evaluations";

void write_runs_csv(const fs::path& file, const std::vector<Row>& rows) {
  std::ostringstream c;
  c << std::setprecision(17);
  c << kRunsColumns << "\n";
  for (const auto& r : rows)
    c << r.run << "," << r.scene << "," << r.solver << "," << r.label << "," << csv_escape(r.options) << ","
      << r.tolerance << "," << r.edges << "," << to_string(r.overlap) << "," << r.perturbation << "," << r.seed << ","
      << to_string(r.stage) << "," << to_string(r.status) << "," << to_string(r.solver_exit) << "," << r.iterations
      << "," << r.ev_f << "," << r.ev_g << "," << r.ev_c << "," << r.ev_j << "," << r.ev_h << "," << r.repeats << ","
      << r.time_median << "," << r.time_min << "," << r.time_max << "," << r.energy << ","
      << (std::isnan(r.energy_error) ? std::string("") : fmt_g(r.energy_error, 17)) << ","
      << csv_escape(r.reference_run) << "," << r.violation << "," << r.kkt << "," << csv_escape(r.message) << ","
      << r.largest_subproblem_iterations << "," << r.stationarity << "," << r.stationarity_floor << ","
      << r.edge_iterations << "," << csv_escape(r.reused_from) << "\n";
  write_output_file(file.string(), c.str());
}

// One line per iteration of every run.
void write_histories_csv(const fs::path& file, const std::vector<Row>& rows, const ReferenceEnergies& ref) {
  std::ostringstream c;
  c << std::setprecision(17);
  c << kHistoriesColumns << "\n";
  for (const auto& r : rows) {
    const auto it = ref.find(reference_key(r));
    for (const auto& h : r.history) {
      const double e = jnum(h["energy"]);
      c << r.run << "," << r.scene << "," << r.label << "," << r.tolerance << "," << r.edges << ","
        << to_string(r.overlap) << "," << r.perturbation << "," << r.seed << "," << to_string(r.stage) << ","
        << h["iteration"].get<int>() << "," << e << ","
        << (it == ref.end() ? std::string("") : fmt_g(std::abs(e - it->second.energy) / std::abs(it->second.energy), 17))
        << "," << jnum(h["max_constraint_violation"]) << "," << h["time_s"].get<double>() << ","
        << h["evaluations"].get<long>() << "\n";
    }
  }
  write_output_file(file.string(), c.str());
}

void write_summary(const fs::path& file, const StudySpec& spec, size_t num_runs, const std::vector<Row>& rows,
                   const ReferenceEnergies& ref) {
  std::ostringstream m;
  // Studies without perturbations keep their tables as they were.
  const bool perturbed = std::any_of(spec.perturbations.begin(), spec.perturbations.end(), [](double a) { return a != 0; });
  m << "# Study `" << spec.name << "`\n\n"
    << "From `" << spec.file << "`: " << spec.scenes.size() << " scene(s), " << spec.solvers.size() << " back-end(s), "
    << spec.tolerances.size() << " tolerance(s), " << spec.edges.size() << " edge count(s), "
    << spec.overlaps.size() << " overlap form(s)"
    << (perturbed ? ", " + std::to_string(spec.perturbations.size()) + " start perturbation(s) x " +
                        std::to_string(spec.seeds.size()) + " seed(s)"
                  : std::string())
    << "; " << num_runs << " runs, each timed by the median of its "
    << "repeats (column `repeats` of runs.csv; study default " << spec.repeats
    << "). Status is the workbench's verdict: violation <= " << spec.verdict.feasibility
    << " and stationarity <= " << spec.verdict.stationarity << " (docs/verdict.md). Energy error is relative to the "
    << "reference of each scene and stage (table at the end).\n\n"
    << "Linear-algebra libraries of the process that wrote this summary: " << linear_algebra_libraries() << ".\n\n";
  for (const auto& [stage, stage_word] : EnumWords<StageKind>::words) {
    if (std::none_of(rows.begin(), rows.end(), [&](const Row& r) { return r.stage == stage; })) continue;
    m << "## Stage " << stage_word << "\n\n"
      << "| scene | back-end | tol | edges | overlap | " << (perturbed ? "perturbation | seed | " : "")
      << "status | energy (J) | energy error | violation | stationarity | KKT | iterations | evaluations | time (s) |\n"
      << "|---|---|---|---|---|" << (perturbed ? "---|---|" : "") << "---|---|---|---|---|---|---|---|---|\n";
    for (const auto& r : rows) {
      if (r.stage != stage) continue;
      m << "| " << r.scene << " | " << r.label << " | " << fmt_g(r.tolerance, 2) << " | " << r.edges << " | "
        << to_string(r.overlap) << " | "
        << (perturbed ? fmt_g(r.perturbation, 3) + " | " +
                            (r.perturbation == 0 ? std::string("-") : std::to_string(r.seed)) + " | "
                      : std::string())
        << to_string(r.status) << " | " << fmt_g(r.energy, 12) << " | "
        << (std::isnan(r.energy_error) ? std::string("n/a") : fmt_g(r.energy_error, 2)) << " | "
        << fmt_g(r.violation, 2) << " | " << fmt_g(r.stationarity, 2) << " | " << fmt_g(r.kkt, 2) << " | "
        << r.iterations << " | "
        << (r.ev_f + r.ev_g + r.ev_c + r.ev_j + r.ev_h) << " | "
        << (r.reused_from.empty() ? fmt_g(r.time_median, 3) : std::string("reused")) << " |\n";
    }
    if (std::any_of(rows.begin(), rows.end(), [&](const Row& r) { return r.stage == stage && !r.reused_from.empty(); }))
      m << "\nRows timed `reused` are a stage that an earlier run solved with the same inputs (its run is in the "
           "`reused_from` column of runs.csv); their iterations and evaluations are that run's, and its time is "
           "counted once, there.\n";
    m << "\n";
  }
  m << "## Success rate per back-end\n\nDistinct stages: each stage problem once, however many scenes share it "
       "(the rows not reused from another run).\n\n"
    << "| back-end | stages converged | of | distinct stages converged | of |\n|---|---|---|---|---|\n";
  for (const auto& sv : spec.solvers) {
    int ok = 0, all = 0, distinct_ok = 0, distinct = 0;
    for (const auto& r : rows) {
      if (r.label != sv.label) continue;
      ++all, ok += r.status == StageStatus::Converged;
      if (r.reused_from.empty()) ++distinct, distinct_ok += r.status == StageStatus::Converged;
    }
    m << "| " << sv.label << " | " << ok << " | " << all << " | " << distinct_ok << " | " << distinct << " |\n";
  }
  m << "\n## Reference energies\n\n| scene | edges | overlap | stage | energy (J) | from run |\n|---|---|---|---|---|---|\n";
  for (const auto& [key, e] : ref)
    m << "| " << key.scene << " | " << key.edges << " | " << to_string(key.overlap) << " | " << to_string(key.stage)
      << " | " << fmt_g(e.energy, 15) << " | " << e.source() << " |\n";
  write_output_file(file.string(), m.str());
}

}  // namespace

StudyShard parse_shard(const std::string& text) {
  const size_t slash = text.find('/');
  const auto whole_number = [](const std::string& t) {
    return !t.empty() && t.size() < 7 && std::all_of(t.begin(), t.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (slash == std::string::npos || !whole_number(text.substr(0, slash)) || !whole_number(text.substr(slash + 1)))
    throw std::invalid_argument("'" + text + "' is not K/N (the K-th of N slices, e.g. 2/8)");
  StudyShard s{std::stoi(text.substr(0, slash)), std::stoi(text.substr(slash + 1))};
  if (s.count < 1 || s.index < 1 || s.index > s.count)
    throw std::invalid_argument("'" + text + "': K must lie in 1..N and N be at least 1");
  return s;
}

namespace {

// The runs of slice `shard`: whole problems, problem p (counted in the study's order) in slice
// p mod count + 1.
std::vector<RunKey> shard_runs(const std::vector<RunKey>& keys, const StudyShard& shard) {
  std::vector<RunKey> out;
  long problem = -1;
  for (size_t k = 0; k < keys.size(); ++k) {
    if (k == 0 || !keys[k].same_problem(keys[k - 1])) ++problem;
    if (problem % shard.count == shard.index - 1) out.push_back(keys[k]);
  }
  return out;
}

}  // namespace

int run_study(const StudySpec& spec, const StudyRunOptions& opt, std::ostream& progress) {
  // Read every scene first: a bad file stops the study before anything runs.
  std::vector<Scene> scenes;
  for (const auto& p : spec.scenes) scenes.push_back(read_scene_file(p));
  const StudyFiles files{fs::path(opt.output_root) / spec.name};
  fs::create_directories(files.root / "results");
  fs::create_directories(files.root / "runs");
  // A summary file that could not be written is refused now, not after every run has been solved.
  for (const char* f : {"runs.csv", "histories.csv", "summary.md"}) check_output_target((files.root / f).string());

  const std::vector<RunKey> keys = enumerate_runs(spec, scenes);
  if (opt.merge) {
    std::vector<std::string> missing;
    for (const auto& k : keys)
      if (!files.finished(k.id())) missing.push_back(k.id());
    if (!missing.empty())
      throw std::runtime_error(files.root.string() + ": " + std::to_string(missing.size()) + " of " +
                               std::to_string(keys.size()) + " runs are not finished (first: " + missing.front() +
                               "); run the missing slices first");
  } else if (!opt.shard.whole()) {
    const std::vector<RunKey> mine = shard_runs(keys, opt.shard);
    execute_runs(spec, scenes, mine, files, opt.resume, progress);
    return count_unconverged_runs(collect_rows(mine, files));
  } else {
    execute_runs(spec, scenes, keys, files, opt.resume, progress);
  }
  std::vector<Row> rows = collect_rows(keys, files);
  const ReferenceEnergies ref = reference_energies(spec, rows);
  attach_energy_errors(rows, ref);
  write_runs_csv(files.root / "runs.csv", rows);
  write_histories_csv(files.root / "histories.csv", rows, ref);
  write_summary(files.root / "summary.md", spec, keys.size(), rows, ref);
  return count_unconverged_runs(rows);
}

}  // namespace iss
