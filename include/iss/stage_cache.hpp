#pragma once
// A cache of stage solutions keyed by a content hash of everything a stage's result depends on (the
// strands' specs, the clamps and start point the previous stage gives, the overlaps, the overlap
// form, the back-end, its options and the verdict's tolerances), so that the pipeline solves a
// problem it has seen once only (docs/model.md, "The stage cache"). Two levels:
//   stages:      the whole StageResult, reused bit for bit when every input of the stage is unchanged
//                (a study reports it for every scene that shares it);
//   subproblems: the solution of one strand (stages I and II) or one overlap component (stage III),
//                so that a change re-solves only the subproblems whose inputs it touches.
// A hash collision would hand back another problem's answer; the digest is 128 bits, so none is
// expected among any number of problems a machine can solve. Not thread-safe.
#include <compare>
#include <cstddef>
#include <cstdint>
#include <list>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "iss/pipeline.hpp"

namespace iss {

struct StageDigest {
  std::uint64_t high = 0, low = 0;
  auto operator<=>(const StageDigest&) const = default;
  std::string hex() const;
};

// Incremental 128-bit content hash (two independent 64-bit lanes). Every value is fed with its
// length or type fixed, so concatenations cannot alias ("ab"+"c" differs from "a"+"bc").
class ContentHasher {
 public:
  ContentHasher& add(std::uint64_t v);
  ContentHasher& add(int v) { return add(static_cast<std::uint64_t>(static_cast<std::int64_t>(v))); }
  ContentHasher& add(bool v) { return add(static_cast<std::uint64_t>(v)); }
  ContentHasher& add(double v);  // its bits: -0.0 and 0.0 differ, as they may in a result
  ContentHasher& add(const std::string& s);
  ContentHasher& add(std::span<const double> v);
  ContentHasher& add(const StageDigest& d) { return add(d.high).add(d.low); }
  StageDigest digest() const;

 private:
  std::uint64_t a_ = 0x9e3779b97f4a7c15ull, b_ = 0xcbf29ce484222325ull;
};

// What one subproblem's solve left: the strands' DOFs after it (in the order of the subproblem's
// strands) and its bookkeeping, added to the stage's when reused.
struct SubproblemSolution {
  std::vector<std::vector<double>> dofs;
  SolverExit exit = SolverExit::Failure;
  std::string message;
};

struct StageCacheOptions {
  // Entries kept per level; the least recently used goes first beyond it. An explorer session
  // stores one stage III entry per distinct handle position, so the bound keeps its memory finite.
  std::size_t max_entries = 4096;
  bool IsValid() const { return max_entries > 0; }
};

class StageCache {
 public:
  struct StageEntry {
    StageResult result;
    std::string origin;  // the run that solved it (PipelineOptions::run_label)
  };
  struct Counts {
    long stage_hits = 0, stage_misses = 0, subproblem_hits = 0, subproblem_misses = 0;
  };

  explicit StageCache(StageCacheOptions options = {});

  // Null when absent. A hit refreshes the entry's place in the eviction order.
  const StageEntry* find_stage(const StageDigest& key);
  void store_stage(const StageDigest& key, const StageResult& result, const std::string& origin);
  const SubproblemSolution* find_subproblem(const StageDigest& key);
  void store_subproblem(const StageDigest& key, SubproblemSolution solution);

  const Counts& counts() const { return counts_; }
  std::size_t size() const { return stages_.size() + subproblems_.size(); }
  void clear();

 private:
  template <class T>
  struct Level {
    std::list<std::pair<StageDigest, T>> entries;  // most recently used first
    std::map<StageDigest, typename std::list<std::pair<StageDigest, T>>::iterator> index;
    std::size_t size() const { return entries.size(); }
  };
  template <class T>
  static const T* find(Level<T>& level, const StageDigest& key);
  template <class T>
  static void store(Level<T>& level, const StageDigest& key, T value, std::size_t max_entries);

  StageCacheOptions options_;
  Level<StageEntry> stages_;
  Level<SubproblemSolution> subproblems_;
  Counts counts_;
};

}  // namespace iss
