#pragma once
// The case study's three stages from perturbed elastica starts, shared by the tests that compare
// another parametrisation of a stage (edge vectors, reference frames) with the Bishop one.
#include <random>
#include <vector>

#include "case_study.hpp"
#include "iss/pipeline.hpp"

namespace iss::test {

// Every strand's elastica start, each DOF moved by up to amp (uniformly, from `seed`).
inline std::vector<std::vector<double>> perturbed_starts(const Scene& sc, unsigned seed, double amp) {
  std::vector<std::vector<double>> q;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-amp, amp);
  for (const auto& s : sc.strands) {
    q.push_back(elastica_start(s, make_rod(s)));
    for (auto& v : q.back()) v += U(rng);
  }
  return q;
}

inline Scene with_crossing_point(Scene sc, CrossingPoint point) {
  for (auto& c : sc.crossings) c.point = point;
  return sc;
}

// The case study with every crossing at `point`, its strands at perturbed starts (the clamps' source
// and the start of every stage), stage III with the overlaps those starts select.
struct CaseStudyStages {
  CrossingPoint point = CrossingPoint::NearestVertex;
  Scene sc = with_crossing_point(case_study_scene(), point);
  std::vector<std::vector<double>> q = perturbed_starts(sc, 9, 0.02);
  std::vector<SceneOverlap> ov = select_overlaps(sc, q);
  StageProblem make(StageKind k, OverlapForm f) const {
    return make_stage(k, sc, {0, 1, 2}, q, q, k == StageKind::Interlaced ? ov : std::vector<SceneOverlap>{}, f);
  }
};

// Every stage with each overlap form it can take (the form enters stage III only).
struct StageForm {
  StageKind kind;
  OverlapForm form;
};

inline std::vector<StageForm> stage_forms() {
  return {{StageKind::Elastica, OverlapForm::Vector}, {StageKind::Twisted, OverlapForm::Vector},
          {StageKind::Interlaced, OverlapForm::Vector}, {StageKind::Interlaced, OverlapForm::Paper}};
}

}  // namespace iss::test
