#pragma once
// Solver studies: every combination of scenes x back-ends (with options) x tolerances x edge counts
// x overlap forms x start perturbations x seeds, each run repeated and timed by its median, written to results/<study>/.
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "iss/pipeline.hpp"

namespace iss {

struct StudySolver {
  std::string name;   // registry name
  std::string label;  // unique label in the study (defaults to name)
  SolverOptions options;
  // The back-end's own tolerances when the study file sets them for it ("tol", "constraint_tol" in
  // its options); otherwise both follow the study's swept `tolerances`.
  double tolerance = 0, constraint_tolerance = 0;  // 0: not set
  std::optional<Frame> frame;        // none: "auto" (auto_frame: the Hessian frame for back-ends that need one)
  std::string elastica = "default";  // stage I: planar, full, or default (PipelineOptions' default)
  int repeats = 0;             // 0: the study's
  int nested = 0;              // nested iteration down to this many edges a strand (0: off)
};

struct StudySpec {
  std::string name;
  std::string file;
  std::vector<std::string> scenes;  // paths, relative to the study file's folder in the file
  std::vector<StudySolver> solvers;
  std::vector<double> tolerances;   // swept solver tolerance (tol = constraint_tol)
  std::vector<int> edges;           // 0: the scene's own
  std::vector<OverlapForm> overlaps;
  std::vector<double> perturbations;  // start perturbation amplitudes (PipelineOptions::start_perturbation)
  std::vector<std::uint64_t> seeds;   // perturbation seeds; a perturbation of 0 runs once, seedless
  int repeats = 1;
  StageKind last_stage = StageKind::Interlaced;
  VerdictTolerances verdict;
  std::vector<std::string> reference_solvers;  // labels whose converged runs define the reference energies
};

// Throws std::runtime_error "FILE: PATH: reason".
StudySpec read_study_file(const std::string& path);

// The index-th of `count` disjoint slices of a study (1 <= index <= count), for a cluster's job
// array (docs/studies.md, "Sharding"). A study is split by problem (scene, edges, overlap form,
// tolerance, start), never by back-end: the back-ends of one problem keep taking their repeats in
// turn in one process, so their timing ratios stay measured within one run. Problem p (in the
// study's order, from 0) belongs to slice p mod count + 1.
struct StudyShard {
  int index = 1, count = 1;
  bool whole() const { return count == 1; }
};
// "K/N" with 1 <= K <= N; throws std::invalid_argument saying why not.
StudyShard parse_shard(const std::string& text);

struct StudyRunOptions {
  std::string output_root = "results";
  bool resume = true;  // reuse finished runs found in results/<study>/runs/
  // A slice only: its runs are made and written to results/<study>/results/ and runs/ (which the
  // slices share), and the tables are left to a merge.
  StudyShard shard;
  // No run is made: the tables are written from the finished runs of every slice, the same
  // runs.csv, histories.csv and summary.md as one unsharded run's. Throws std::runtime_error naming
  // the runs that are missing.
  bool merge = false;
};

// Runs the study (or its slice), writes every result file and, unless a slice, runs.csv,
// histories.csv and summary.md. Returns the number of runs (of the slice) with a stage that did not
// converge. Progress goes to `progress`.
int run_study(const StudySpec& spec, const StudyRunOptions& opt, std::ostream& progress);

}  // namespace iss
