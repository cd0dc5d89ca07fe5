// iss: form-finding of interlaced space structures, and a workbench for the solvers behind it.
// One struct per subcommand: define() declares its options, run() does it and returns the exit code.
#include <CLI/CLI.hpp>
#include <spawn.h>
#include <sys/wait.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>

#include "iss/accuracy.hpp"
#include "iss/check.hpp"
#include "iss/generators.hpp"
#include "iss/output_file.hpp"
#include "iss/result_io.hpp"
#include "iss/solvers/registry.hpp"
#include "iss/stability.hpp"
#include "study.hpp"

#ifndef ISS_VERSION
#define ISS_VERSION "0.0.0"
#endif
// The Python that `iss export` runs the package's exporter with, when ISS_PYTHON is not set: the
// one the Python module was built for (CMake's Python_EXECUTABLE), else python3 from PATH.
#ifndef ISS_PYTHON_DEFAULT
#define ISS_PYTHON_DEFAULT "python3"
#endif

extern char** environ;

namespace {

constexpr int kExitConverged = 0, kExitNotConverged = 1, kExitBadInput = 2, kExitWriteFailed = 3;

// A refused output target is bad input (2); a write that failed on the way (a full disk) is 3.
int exit_code_of(const iss::OutputError& e) {
  return e.kind() == iss::OutputError::Kind::BadTarget ? kExitBadInput : kExitWriteFailed;
}

std::string fmt(const char* f, auto... args) {
  char buf[512];
  std::snprintf(buf, sizeof buf, f, args...);
  return buf;
}

// Every word of an enum, for CLI11's IsMember (the same table the files use).
template <iss::WordEnum E>
std::vector<std::string> words_of() {
  std::vector<std::string> out;
  for (const auto& [value, word] : iss::EnumWords<E>::words) out.push_back(word);
  return out;
}

// --stages: a prefix of the stage sequence, each stage starting from the one before; its last stage.
std::optional<iss::StageKind> last_stage_of(const std::string& prefix) {
  std::string joined;
  for (const auto& [kind, word] : iss::EnumWords<iss::StageKind>::words) {
    joined += (joined.empty() ? "" : ",") + std::string(word);
    if (prefix == joined) return kind;
  }
  return std::nullopt;
}

std::string all_stages() {
  std::string joined;
  for (const auto& w : words_of<iss::StageKind>()) joined += (joined.empty() ? "" : ",") + w;
  return joined;
}

void print_stage_line(const iss::StageResult& s) {
  const auto& e = s.evaluations;
  std::cout << fmt("  %-10s %-14s iter %6d  evals f/g/c/J/H %ld/%ld/%ld/%ld/%ld  E %.10g J  viol %.2e  stat %.2e  "
                   "kkt %.2e  %.4f s\n",
                   iss::to_string(s.kind), iss::to_string(s.status), s.iterations, e.energy, e.gradient, e.constraints,
                   e.jacobian, e.hessian, s.energy.total(), s.max_violation, s.stationarity, s.kkt_residual,
                   s.wall_time_s);
}

// The levels of `iss solve --accuracy` and the estimate from them.
void print_accuracy(const iss::AccuracyReport& a) {
  std::cout << fmt("  accuracy target %.3g (relative, every stage)\n", a.target);
  for (const auto& l : a.levels) {
    std::cout << fmt("  level %6d edges  %.3f s solving, %.3f s in all  E", l.edges, l.wall_time_s, l.elapsed_s);
    for (double e : l.energies) std::cout << fmt(" %.12g", e);
    std::cout << "\n";
  }
  for (const auto& e : a.estimate)
    std::cout << fmt("  %-10s E_inf %.12g J  order %.3f  +- %.2e J  estimated error %.2e%s\n", iss::to_string(e.kind),
                     e.energy, e.order, e.uncertainty, e.relative_error, e.asymptotic ? "" : "  (no asymptotic regime)");
}

// The table `iss solve --solver all` ends with.
void print_comparison(const std::vector<iss::PipelineResult>& results) {
  std::cout << "\n" << fmt("%-14s %-11s %-14s %8s %10s %18s %10s %10s\n", "solver", "stage", "status", "iter", "evals",
                           "energy (J)", "violation", "time (s)");
  for (const auto& r : results)
    for (const auto& st : r.stages)
      std::cout << fmt("%-14s %-11s %-14s %8d %10ld %18.12g %10.2e %10.4f\n", r.solver.c_str(),
                       iss::to_string(st.kind), iss::to_string(st.status), st.iterations, st.evaluations.total(),
                       st.energy.total(), st.max_violation, st.wall_time_s);
}

std::string out_path_for(const std::string& out, const std::string& solver, bool many) {
  if (!many || out.empty()) return out;
  std::filesystem::path p(out);
  return (p.parent_path() / (p.stem().string() + "." + solver + p.extension().string())).string();
}

// ---- iss solvers ---------------------------------------------------------------------------------

struct SolversCommand {
  CLI::App* cmd = nullptr;

  void define(CLI::App& app) { cmd = app.add_subcommand("solvers", "List the back-ends."); }

  int run() const {
    for (const auto& s : iss::all_solvers()) std::cout << fmt("%-14s %s\n", s.name.c_str(), s.description.c_str());
    for (const auto& s : iss::absent_solvers())
      std::cout << fmt("%-14s not part of this build (configure with -D%s=ON)\n", s.name.c_str(), s.option.c_str());
    return 0;
  }
};

// ---- iss solve -----------------------------------------------------------------------------------

struct SolveCommand {
  CLI::App* cmd = nullptr;
  std::string scene_path, solver = "newton", stages = all_stages(),
              overlap = iss::to_string(iss::OverlapForm::Vector), out, frame = "auto", elastica = "planar";
  iss::SolverOptions so;
  iss::VerdictTolerances vt;
  double perturb = 0.0;
  std::uint64_t perturb_seed = 1;
  int nested = 0, threads = 1;
  double accuracy = 0.0;  // 0: off
  int accuracy_levels = iss::AccuracyOptions{}.max_levels;
  std::vector<std::string> backend_options;

  SolveCommand() {
    so.constraint_tolerance = vt.feasibility;  // every back-end is asked for the feasibility the verdict checks
    so.max_iterations = 20000;                 // the case study's budget (studies/case-study.json)
    so.time_limit_s = 60.0;
  }

  void define(CLI::App& app) {
    cmd = app.add_subcommand("solve", "Find the shape of a scene: elastica, twisted elastica, interlaced.");
    cmd->add_option("SCENE", scene_path, "iss-scene/1 file")->required();
    cmd->add_option("--solver", solver, "back-end name (see `iss solvers`; the paper's method is ipopt-lbfgs), or `all`")
        ->capture_default_str();
    cmd->add_option("--stages", stages, "stages to run, a prefix of " + all_stages())->capture_default_str();
    cmd->add_option("--overlap", overlap, "overlap equations: vector (regular, 3 rows) or paper (the paper's pair)")
        ->check(CLI::IsMember(words_of<iss::OverlapForm>()))
        ->capture_default_str();
    std::vector<std::string> frames = words_of<iss::Frame>();
    frames.insert(frames.begin(), "auto");
    cmd->add_option("--frame", frame, "parametrisation handed to the back-end: bishop (the paper's), reference "
                                      "(frames transported in time, exact Hessians), edges (the same with edge-vector "
                                      "unknowns, for long strands), or auto (reference or, above 1000 edges a strand, "
                                      "edges for back-ends that need a Hessian); the verdict is computed from the "
                                      "geometry")
        ->check(CLI::IsMember(frames))
        ->capture_default_str();
    cmd->add_option("--tol", so.tolerance, "the back-end's optimality tolerance")->capture_default_str();
    cmd->add_option("--constraint-tol", so.constraint_tolerance, "the back-end's feasibility tolerance")
        ->capture_default_str();
    cmd->add_option("--max-iter", so.max_iterations, "iteration limit per subproblem")->capture_default_str();
    cmd->add_option("--time-limit", so.time_limit_s, "wall-time limit per stage, s")->capture_default_str();
    cmd->add_option("--lbfgs-history", so.lbfgs_history, "limited-memory history (ipopt-lbfgs, nlopt-auglag); 0: the "
                                                         "back-end's tuned default")
        ->capture_default_str();
    cmd->add_option("--feasibility-tol", vt.feasibility, "verdict: largest violation, m or rad")->capture_default_str();
    cmd->add_option("--stationarity-tol", vt.stationarity,
                    "verdict: the stationarity measure (the relative energy the point can still lose, docs/verdict.md)")
        ->capture_default_str();
    cmd->add_option("--out", out, "write the iss-result/1 file here (with --solver all: one file per back-end, "
                                  "FILE.<solver>.json)");
    cmd->add_option("--perturb", perturb, "perturb every stage's start: interior vertices by up to AMP rest edge "
                                          "lengths per coordinate, interior angles by up to AMP radians (stress tests; "
                                          "clamps stay)")
        ->check(CLI::Range(0.0, 10.0))
        ->capture_default_str();
    cmd->add_option("--seed", perturb_seed, "seed of --perturb (the same seed gives the same start, bit for bit)")
        ->check(CLI::Range(std::uint64_t{0}, std::uint64_t{2'000'000'000}))
        ->capture_default_str();
    cmd->add_option("--nested", nested, "nested iteration: solve at halved edge counts first, down to this many "
                                        "edges a strand, each level warm-started from the coarser one (0: off)")
        ->check(CLI::Range(0, 1 << 30))
        ->capture_default_str();
    cmd->add_option("--threads", threads, "threads for a stage's independent strands and connected groups (0: every "
                                          "core), or for newton's KKT factorisations when a stage is one connected "
                                          "weave; with more than one, each stage's verdict also runs on a thread of its "
                                          "own beside the later stages' solves. The result is the same whatever the "
                                          "count. newton only: the library back-ends are not promised to be reentrant")
        ->check(CLI::Range(0, 1024))
        ->capture_default_str();
    cmd->add_option("--accuracy", accuracy, "solve at the scene's edges, twice, four times ... as many (each level "
                                            "warm-started from the one before) until Richardson extrapolation puts "
                                            "every stage's energy within this relative error of its continuum limit "
                                            "(docs/accuracy.md); exit 1 when no asymptotic regime shows within the "
                                            "budget. The result is the finest level's, with an accuracy block")
        ->check(CLI::Range(0.0, 1.0));
    cmd->add_option("--accuracy-levels", accuracy_levels, "budget of --accuracy: at most this many levels")
        ->check(CLI::Range(4, 12))
        ->capture_default_str();
    cmd->add_option("--option", backend_options, "a back-end option KEY=VALUE (repeatable; see `iss solvers`)");
    cmd->add_option("--elastica", elastica, "stage I as the planar elastica (in-plane coordinates, no angles) or the "
                                            "full 3D stage; the verdict is the same either way")
        ->check(CLI::IsMember({"planar", "full"}))
        ->capture_default_str();
    cmd->add_flag("--verbose", so.verbose, "let the back-end print its own log");
    cmd->footer("Examples:\n  iss solve studies/scenes/case-study-v1.json --out r.json\n"
                "  iss solve studies/scenes/case-study-v1.json --solver ipopt-lbfgs --out r-paper.json");
  }

  int run() const {
    iss::PipelineOptions po;
    po.solver = so;
    for (const auto& kv : backend_options) {
      const auto eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) {
        std::cerr << "iss solve: --option: '" << kv << "' is not KEY=VALUE\n";
        return kExitBadInput;
      }
      po.solver.extra[kv.substr(0, eq)] = kv.substr(eq + 1);
    }
    po.verdict = vt;
    po.overlap = iss::parse_word<iss::OverlapForm>(overlap);  // CLI11 has checked the word
    po.start_perturbation = perturb;
    po.perturbation_seed = perturb_seed;
    po.planar_elastica = elastica == "planar";
    po.threads = threads;
    const auto last = last_stage_of(stages);
    if (!last) {
      std::cerr << "iss solve: --stages: '" << stages << "' is not a prefix of " << all_stages()
                << " (each stage starts from the one before)\n";
      return kExitBadInput;
    }
    po.last_stage = *last;
    std::vector<const iss::SolverInfo*> chosen;
    if (solver == "all") {
      for (const auto& s : iss::all_solvers()) chosen.push_back(&s);
    } else if (const auto* s = iss::find_solver(solver)) {
      chosen.push_back(s);
    } else {
      std::cerr << "iss solve: --solver: " << iss::unknown_solver_message(solver) << " (or all, every back-end)\n";
      return kExitBadInput;
    }
    const bool frame_auto = frame == "auto";  // else a word CLI11 has checked
    const iss::Frame frame_given = frame_auto ? iss::Frame::Bishop : iss::parse_word<iss::Frame>(frame);
    iss::Scene scene;
    try {
      scene = iss::read_scene_file(scene_path);
    } catch (const std::exception& e) {
      std::cerr << "iss solve: " << e.what() << "\n";
      return kExitBadInput;
    }
    // Every output is checked before anything is solved: a bad --out costs no solve.
    for (const auto* s : chosen) {
      const std::string path = out_path_for(out, s->name, chosen.size() > 1);
      if (path.empty()) continue;
      try {
        iss::check_output_target(path);
      } catch (const iss::OutputError& e) {
        std::cerr << "iss solve: --out: " << e.what() << "\n";
        return exit_code_of(e);
      }
    }
    if (threads != 1)
      for (const auto* s : chosen)
        if (!s->reentrant) {
          std::cerr << "iss solve: --threads " << threads << ": " << s->name
                    << " is not promised to be reentrant; only newton runs on several threads\n";
          return kExitBadInput;
        }
    if (accuracy >= 1.0) {
      std::cerr << "iss solve: --accuracy: " << accuracy << " is not a relative error in (0, 1)\n";
      return kExitBadInput;
    }
    if (accuracy > 0.0 && (chosen.size() != 1 || nested > 0)) {
      std::cerr << "iss solve: --accuracy takes one back-end (not --solver all) and does its own nesting (not --nested)\n";
      return kExitBadInput;
    }
    bool all_ok = true;
    std::vector<iss::PipelineResult> results;
    for (const auto* s : chosen) {
      std::cout << scene.name << " with " << s->name << (po.overlap == iss::OverlapForm::Paper ? " (paper overlaps)" : "")
                << ":\n";
      if (frame_auto) {
        iss::set_auto_frame(po, s->needs_hessian, scene);
      } else {
        po.frame = frame_given;
        po.edge_unknowns_for_long_strands = false;
      }
      if (s->needs_hessian && po.frame == iss::Frame::Bishop) {
        std::cerr << "iss solve: --frame bishop: " << s->name
                  << " needs exact Hessians, which only the reference frame provides\n";
        return kExitBadInput;
      }
      iss::PipelineResult r;
      std::optional<iss::AccuracyRun> acc;
      try {
        if (accuracy > 0.0) {
          iss::AccuracyOptions ao;
          ao.target = accuracy;
          ao.max_levels = accuracy_levels;
          acc = iss::run_accuracy_pipeline(scene, s->name, s->solve, po, ao);
          r = acc->result;
        } else {
          r = nested > 0 ? iss::run_nested_pipeline(scene, s->name, s->solve, po, nested)
                         : iss::run_pipeline(scene, s->name, s->solve, po);
        }
      } catch (const iss::SceneError& e) {  // e.g. a handle nearest to a clamped vertex
        std::cerr << "iss solve: " << e.what() << "\n";
        return kExitBadInput;
      }
      if (acc) print_accuracy(*r.accuracy);
      for (const auto& st : r.stages) print_stage_line(st);
      if (acc && !acc->reached) std::cerr << "iss solve: --accuracy " << accuracy << ": " << acc->message << "\n";
      const std::string path = out_path_for(out, s->name, chosen.size() > 1);
      if (!path.empty()) {
        try {
          iss::write_output_file(path, iss::result_to_json(r).dump(1) + "\n");
          std::cout << "  wrote " << path << "\n";
        } catch (const iss::OutputError& e) {
          std::cerr << "iss solve: " << e.what() << "\n";
          return exit_code_of(e);
        }
      }
      all_ok = all_ok && r.all_converged() && (!acc || acc->reached);
      results.push_back(std::move(r));
    }
    if (results.size() > 1) print_comparison(results);
    return all_ok ? kExitConverged : kExitNotConverged;
  }
};

// ---- iss check -----------------------------------------------------------------------------------

struct CheckCommand {
  CLI::App* cmd = nullptr;
  std::string scene_path, result_path;
  bool curvature = false;

  void define(CLI::App& app) {
    cmd = app.add_subcommand("check", "Recompute energies, violations and verdicts of a result from its "
                                      "vertices and directors alone.");
    cmd->add_option("SCENE", scene_path, "the iss-scene/1 file the result was solved from")->required();
    cmd->add_option("RESULT", result_path, "iss-result/1 file")->required();
    cmd->add_flag("--curvature", curvature, "also print each stage's second-order check: the eigenvalues of "
                                            "the Hessian of the Lagrangian on the constraints' null space "
                                            "(a strict local minimum, or a saddle the verdict cannot tell)");
    cmd->footer("Example:\n  iss check studies/scenes/case-study-v1.json r.json");
  }

  int run() const {
    try {
      const auto scene = iss::read_scene_file(scene_path);
      const auto result = iss::read_result_file(result_path);
      const auto rep = iss::check_result(scene, result);
      for (const auto& l : rep.lines) std::cout << "  " << l << "\n";
      if (curvature && rep.ok()) {
        const auto curv = iss::result_curvatures(scene, result);
        for (size_t k = 0; k < curv.size(); ++k)
          std::cout << fmt("  %-10s reduced Hessian (%d directions) eigenvalues %.3e .. %.3e: %s\n",
                           iss::to_string(result.stages[k].kind), curv[k].dimension, curv[k].smallest,
                           curv[k].largest, curv[k].what());
      }
      for (const auto& m : rep.mismatches) std::cerr << result_path << ": " << m << "\n";
      std::cout << (rep.ok() ? "check passed: " : "check FAILED: ") << result_path << "\n";
      return rep.ok() ? 0 : kExitNotConverged;
    } catch (const std::exception& e) {
      std::cerr << "iss check: " << e.what() << "\n";
      return kExitBadInput;
    }
  }
};

// ---- iss study -----------------------------------------------------------------------------------

struct StudyCommand {
  CLI::App* cmd = nullptr;
  std::string study_path, out_root = "results", shard;
  bool no_resume = false, merge = false;

  void define(CLI::App& app) {
    cmd = app.add_subcommand("study", "Run a solver study: every scene x back-end x tolerance x edge count, "
                                      "timed by the median of its repeats, into results/<study>/.");
    cmd->add_option("STUDY", study_path, "iss-study/1 file")->required();
    cmd->add_option("--out-root", out_root, "folder that receives <study>/")->capture_default_str();
    cmd->add_flag("--no-resume", no_resume, "re-run finished runs instead of reusing them");
    auto* shard_opt = cmd->add_option("--shard", shard, "make only the K-th of N slices, K/N (1 <= K <= N), split by "
                                                        "problem, never by back-end; the tables are left to --merge "
                                                        "(a cluster's job array: scripts/slurm/)");
    cmd->add_flag("--merge", merge, "make no run: write runs.csv, histories.csv and summary.md from every slice's "
                                    "finished runs, the same as one unsharded run's")
        ->excludes(shard_opt);
    cmd->footer("Example:\n  iss study studies/case-study.json\nWrites runs.csv, histories.csv, summary.md, results/ "
                "and runs/; an interrupted study keeps its finished runs and resumes from them.");
  }

  int run() const {
    try {
      iss::StudyRunOptions ro;
      ro.output_root = out_root;
      ro.resume = !no_resume;
      if (!shard.empty()) {
        try {
          ro.shard = iss::parse_shard(shard);
        } catch (const std::invalid_argument& e) {
          std::cerr << "iss study: --shard: " << e.what() << "\n";
          return kExitBadInput;
        }
      }
      ro.merge = merge;
      const auto spec = iss::read_study_file(study_path);
      const int failed = iss::run_study(spec, ro, std::cerr);
      if (!ro.shard.whole())
        std::cout << "study " << spec.name << ", slice " << ro.shard.index << "/" << ro.shard.count << ": " << failed
                  << " run(s) with a stage that did not converge; merge the slices with --merge\n";
      else
        std::cout << "study " << spec.name << ": " << failed << " run(s) with a stage that did not converge; see "
                  << out_root << "/" << spec.name << "/summary.md\n";
      return 0;  // a back-end failing a case is a finding, written in the summary, not an error
    } catch (const iss::OutputError& e) {
      std::cerr << "iss study: " << e.what() << "\n";
      return exit_code_of(e);
    } catch (const std::exception& e) {  // bad study or scene files among them
      std::cerr << "iss study: " << e.what() << "\n";
      return kExitBadInput;
    }
  }
};

// ---- iss generate --------------------------------------------------------------------------------

struct GenerateCommand {
  CLI::App* cmd = nullptr;
  CLI::App* plain = nullptr;
  CLI::App* triaxial = nullptr;
  iss::WeaveOptions wo;
  std::vector<double> section;  // b,t
  std::string out;

  void add_common(CLI::App* sub) {
    sub->add_option("--spacing", wo.spacing, "distance between neighbouring parallel strands, m")->capture_default_str();
    sub->add_option("--length-ratio", wo.length_ratio, "length / span of every strand, in (1, 1.5]")
        ->capture_default_str();
    sub->add_option("--section", section, "the strips' width,thickness in m (default 0.15,0.006)")
        ->delimiter(',')
        ->expected(2);
    sub->add_option("--twist", wo.twist_deg, "end twist of every strand, degrees")->capture_default_str();
    sub->add_option("--edges", wo.edges, "edges of every strand (0: five per spacing along the longest)")
        ->capture_default_str();
    sub->add_option("--offset", wo.offset, "the crossings' offset d, m (0: the strips' thickness)")
        ->capture_default_str();
    sub->add_option("--out", out, "the iss-scene/1 file to write")->required();
  }

  void define(CLI::App& app) {
    cmd = app.add_subcommand("generate", "Write a many-strand weave as an iss-scene/1 file (docs/weaves.md).");
    cmd->require_subcommand(1);
    plain = cmd->add_subcommand("plain-weave", "ROWS strands along x and COLS along y, over and under in turn.");
    plain->add_option("--rows", wo.rows, "strands along x")->capture_default_str();
    plain->add_option("--cols", wo.cols, "strands along y")->capture_default_str();
    add_common(plain);
    plain->footer("Example:\n  iss generate plain-weave --rows 20 --cols 20 --edges 100 --out weave.json");
    triaxial = cmd->add_subcommand("triaxial", "Three families of strands at 0, 60 and 120 degrees (a kagome "
                                               "pattern), in a hexagon, over and under in turn.");
    triaxial->add_option("--strands", wo.rows, "strands in each family")->capture_default_str();
    add_common(triaxial);
    triaxial->footer("Example:\n  iss generate triaxial --strands 6 --out triaxial.json");
  }

  int run() {
    const iss::WeaveKind kind = plain->parsed() ? iss::WeaveKind::Plain : iss::WeaveKind::Triaxial;
    const std::string who = std::string("iss generate ") + iss::to_string(kind);
    if (!section.empty()) wo.material.width = section[0], wo.material.thickness = section[1];
    if (const auto why = wo.invalid_reason(kind); !why.empty()) {
      std::cerr << who << ": " << why << "\n";
      return kExitBadInput;
    }
    try {
      iss::check_output_target(out);
      const iss::Scene scene = iss::generate_weave(kind, wo);
      iss::write_output_file(out, iss::scene_to_json(scene));
      std::cout << "wrote " << out << ": " << scene.name << ", " << scene.strands.size() << " strands, "
                << scene.crossings.size() << " crossings, " << scene.strands.front().edges << " edges a strand\n";
    } catch (const iss::OutputError& e) {
      std::cerr << who << ": --out: " << e.what() << "\n";
      return exit_code_of(e);
    }
    return 0;
  }
};

// ---- iss reference-energies ----------------------------------------------------------------------

struct ReferenceEnergiesCommand {
  CLI::App* cmd = nullptr;
  std::vector<std::string> scenes;
  std::string solver = "newton", out;
  double tolerance = 1e-10;

  void define(CLI::App& app) {
    cmd = app.add_subcommand("reference-energies",
                             "Solve scenes with one back-end and write their stage energies: the CI regression "
                             "reference (tests/data/reference-energies.json).");
    cmd->add_option("SCENES", scenes, "iss-scene/1 files")->required();
    cmd->add_option("--solver", solver, "back-end")->capture_default_str();
    cmd->add_option("--tol", tolerance, "back-end tolerance")->capture_default_str();
    cmd->add_option("--out", out, "output file")->required();
    cmd->footer("Regenerate the committed reference when a change of energies is meant:\n"
                "  build/iss reference-energies studies/scenes/case-study-v?.json studies/scenes/case-study-order-?-?-?.json --out tests/data/reference-energies.json");
  }

  int run() const {
    const auto* s = iss::find_solver(solver);
    if (!s) {
      std::cerr << "iss reference-energies: --solver: " << iss::unknown_solver_message(solver) << "\n";
      return kExitBadInput;
    }
    try {
      iss::check_output_target(out);
    } catch (const iss::OutputError& e) {
      std::cerr << "iss reference-energies: --out: " << e.what() << "\n";
      return exit_code_of(e);
    }
    nlohmann::json file = {{"format", "iss-reference-energies/1"}, {"solver", solver}, {"tolerance", tolerance},
                           {"scenes", nlohmann::json::object()}};
    bool ok = true;
    for (const auto& path : scenes) {
      try {
        const auto scene = iss::read_scene_file(path);
        iss::PipelineOptions po;
        po.solver.tolerance = po.solver.constraint_tolerance = tolerance;
        iss::set_auto_frame(po, s->needs_hessian, scene);
        const auto r = iss::run_pipeline(scene, s->name, s->solve, po);
        nlohmann::json stages = nlohmann::json::object();
        for (const auto& st : r.stages) {
          stages[iss::to_string(st.kind)] = {{"energy", st.energy.total()}, {"status", iss::to_string(st.status)}};
          std::cout << fmt("%-28s %-10s %-12s %.15g J\n", scene.name.c_str(), iss::to_string(st.kind),
                           iss::to_string(st.status), st.energy.total());
          ok = ok && st.status == iss::StageStatus::Converged;
        }
        file["scenes"][scene.name] = {{"file", path}, {"stages", stages}};
      } catch (const std::exception& e) {
        std::cerr << "iss reference-energies: " << e.what() << "\n";
        return kExitBadInput;
      }
    }
    if (!ok) {
      std::cerr << "iss reference-energies: a stage did not converge; the reference is not written\n";
      return kExitNotConverged;
    }
    try {
      iss::write_output_file(out, file.dump(2) + "\n");
    } catch (const iss::OutputError& e) {
      std::cerr << "iss reference-energies: " << e.what() << "\n";
      return exit_code_of(e);
    }
    std::cout << "wrote " << out << "\n";
    return 0;
  }
};

// ---- iss export ----------------------------------------------------------------------------------

// Every format is written by the Python package (python/iss/export.py): one implementation of the
// ribbon mesh for all four, and the Rhino format exists only as rhino3dm. This runs it.
struct ExportCommand {
  CLI::App* cmd = nullptr;
  std::string result_path, scene_path, format, out, stage;

  void define(CLI::App& app) {
    cmd = app.add_subcommand("export", "Write a result's shape as OBJ, glTF 2.0 (GLB), Rhino .3dm or CSV: ribbons "
                                       "at the strands' true widths, in metres (runs the Python package's exporter).");
    cmd->add_option("RESULT", result_path, "iss-result/1 file")->required();
    cmd->add_option("--scene", scene_path, "the iss-scene/1 file it was solved from (for the strands' widths)")
        ->required();
    cmd->add_option("--format", format, "obj, gltf (binary .glb), 3dm (Rhino, needs rhino3dm) or csv")
        ->check(CLI::IsMember({"obj", "gltf", "3dm", "csv"}))
        ->required();
    cmd->add_option("--out", out, "output file")->required();
    cmd->add_option("--stage", stage, "the stage to export (default: the result's last)")
        ->check(CLI::IsMember(words_of<iss::StageKind>()));
    cmd->footer(std::string("Runs ISS_PYTHON (default ") + ISS_PYTHON_DEFAULT +
                ") -m iss.export; that Python needs the package (pip install .).\n"
                "Example:\n  iss export r.json --scene studies/scenes/case-study-v1.json --format 3dm --out r.3dm");
  }

  int run() const {
    try {  // a bad target costs no work, and no Python start
      iss::check_output_target(out);
    } catch (const iss::OutputError& e) {
      std::cerr << "iss export: --out: " << e.what() << "\n";
      return exit_code_of(e);
    }
    const char* env = std::getenv("ISS_PYTHON");
    const std::string python = env && *env ? env : ISS_PYTHON_DEFAULT;
    std::vector<std::string> args{python, "-m", "iss.export", result_path, "--scene", scene_path,
                                  "--format", format, "--out", out};
    if (!stage.empty()) args.insert(args.end(), {"--stage", stage});
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::cout.flush();
    pid_t pid = 0;
    const int err = posix_spawnp(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ);
    if (err != 0) {
      std::cerr << "iss export: cannot run " << python << ": " << std::strerror(err) << " (set ISS_PYTHON)\n";
      return kExitBadInput;
    }
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    const int rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (rc == 0 || rc == kExitBadInput || rc == kExitWriteFailed) return rc;
    std::cerr << "iss export: " << python << " -m iss.export failed (exit " << rc
              << "); is the package installed there (pip install .)? Set ISS_PYTHON to choose the Python.\n";
    return kExitBadInput;
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"iss: form-finding of interlaced space structures (Nabaei, Baverel & Weinand 2014), "
               "and a workbench that compares the solvers behind it."};
  app.set_version_flag("--version", std::string("iss ") + ISS_VERSION);
  app.require_subcommand(1);
  app.footer("Exit codes: 0 every stage converged (or the check passed), 1 a stage did not converge (the result "
             "is still written) or the check found a mismatch, 2 bad input (including an output path that names "
             "a device, FIFO, directory or socket, or a missing folder), 3 an output could not be written (a full "
             "disk, an I/O error; the previous file is left as it was).");

  SolversCommand solvers;
  SolveCommand solve;
  CheckCommand check;
  StudyCommand study;
  ReferenceEnergiesCommand reference_energies;
  ExportCommand export_cmd;
  GenerateCommand generate;
  solvers.define(app);
  solve.define(app);
  check.define(app);
  study.define(app);
  reference_energies.define(app);
  export_cmd.define(app);
  generate.define(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kExitBadInput;
  }

  if (solvers.cmd->parsed()) return solvers.run();
  if (check.cmd->parsed()) return check.run();
  if (study.cmd->parsed()) return study.run();
  if (reference_energies.cmd->parsed()) return reference_energies.run();
  if (export_cmd.cmd->parsed()) return export_cmd.run();
  if (generate.cmd->parsed()) return generate.run();
  return solve.run();
}
