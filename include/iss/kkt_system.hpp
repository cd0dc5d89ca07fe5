#pragma once
// The sparse symmetric KKT matrix of an equality-constrained problem,
//     K = [ H + dw I    A^T  ]
//         [ A         -dc I  ],
// factorised by LDL^T without pivoting in a fixed elimination order, with its inertia read off the
// pivots (Sylvester's law) and solves refined against the unregularised matrix (dc = 0). Used by
// `newton` for its steps and by the verdict for its stationarity measure (docs/verdict.md).
//
// Elimination order: the constraint rows first (their block is -dc I, so those pivots are exactly
// -dc and what remains is H + dw I + A^T A / dc, positive definite exactly when K has the right
// inertia), then the variables in an AMD order of the pattern of H + A^T A (or a nested-dissection
// one, below). Rows with more than `dense_row_entries` entries (a closure or overlap row in
// edge-vector unknowns sums a whole strand) would make A^T A dense: they are left out of that
// pattern and eliminated last, after every variable, so they only fill the last rows of L. Their
// pivots and the variables' may then take either sign; the inertia is still the count of the signs.
//
// The factorisation is Eigen's up-looking simplicial LDL^T (the same operations in the same order, so
// the same bits), with the symbolic part done once: the elimination tree, each row's pattern of L in
// topological order and each entry's slot are computed when the pattern is analysed, where Eigen's
// SimplicialLDLT walks the tree again in every numeric factorisation, and an inertia search factorises
// the same pattern several times an iteration.
//
// That symbolic analysis depends on the two structures alone, and is shared: every KktSystem built on
// the same (n, m, structures, dense_row_entries, factorisation) uses one analysis, which a small process-wide cache
// (the four most recent) keeps for the next: newton and the verdict on a stage's problem, the
// same-sized strands of a weave. A system holds its own analysis for as long as it lives.
// The cache compares the structures entry by entry, so a shared analysis is the one the system would
// have computed, and the results are the same bits either way.
//
// Two numeric factorisations: the simplicial one above, and a supernodal one
// (core/supernodal_ldlt.hpp) that stores runs of columns with one structure as dense panels and
// updates by dense blocks, which pays where L has long columns (the large weaves) and costs
// overhead where it has short ones. `KktFactorisation::Automatic` chooses by the symbolic analysis
// alone (kkt_system.cpp, prefer_supernodal), so the choice, and the bits, do not depend on the
// machine or its load. For the supernodal one the variables are put in a nested-dissection order
// (CHOLMOD's, with METIS) instead of AMD's where that saves a tenth of its multiply-adds; the
// constraint and dense rows keep their places. That order is the same in every run (METIS reseeds
// libc's generator each call, and the calls are serialised), and on another machine with the same
// METIS and libc.
#include <Eigen/SparseCore>

#include <memory>
#include <vector>

#include "iss/enum_words.hpp"
#include "iss/problem.hpp"

namespace iss {

namespace supernodal {
struct Schedule;
}

enum class KktFactorisation { Automatic, Simplicial, Supernodal };
template <>
struct EnumWords<KktFactorisation> {
  static constexpr const char* what = "factorisation";
  static constexpr std::array<std::pair<KktFactorisation, const char*>, 3> words{
      {{KktFactorisation::Automatic, "automatic"},
       {KktFactorisation::Simplicial, "simplicial"},
       {KktFactorisation::Supernodal, "supernodal"}}};
};

class KktSystem {
 public:
  static constexpr int kDenseRowEntries = 64;

  KktSystem(int n, int m, const std::vector<SparsityEntry>& hessian_structure,
            const std::vector<SparsityEntry>& jacobian_structure, int dense_row_entries = kDenseRowEntries,
            KktFactorisation factorisation = KktFactorisation::Automatic);

  bool analysed() const;
  long nonzeros() const { return K_.nonZeros(); }
  int dense_rows() const;
  // Whether this system's numeric factorisation is the supernodal one, and whether its variables
  // are then in a nested-dissection order (taken when it saves work over AMD's, kkt_system.cpp).
  bool supernodal() const;
  bool nested_dissection() const;
  // The threads the supernodal factorisation may use (1 by default; 0: the machine's cores). Its
  // independent subtrees then run on threads of their own, with the same bits as on one
  // (core/supernodal_ldlt.hpp, Schedule); the simplicial factorisation always runs on one.
  void set_threads(int threads);
  // How many threads set_threads's schedule uses: 1 unless the subtrees are worth splitting.
  int factorisation_threads() const;
  // Whether the two systems use one symbolic analysis (the cache's, above).
  bool shares_analysis_with(const KktSystem& other) const { return analysis_ == other.analysis_; }
  struct Analysis;  // the symbolic part (kkt_system.cpp)

  // Fills K with H (values in the order of hessian_structure; the identity when h is null) + dw I in
  // the top block, A (values in the order of jacobian_structure) below it and -dc I in the bottom
  // block. The arrays must outlive the solves (apply() reads them).
  void assemble(const double* h, const double* a, double dw, double dc);
  // Numeric LDL^T; false on a zero or non-finite pivot. positive / negative: the pivots' signs, which
  // are the inertia of K. With `until_wrong_inertia` the factorisation stops (returning true) as soon
  // as more than n positive or m negative pivots are counted: K's inertia is then known to be wrong,
  // which is all an inertia search needs, and the counts are partial. Solves need a full one.
  bool factorize(int& positive, int& negative, bool until_wrong_inertia = false);
  // Solves K0 s = rhs (K0: the assembled matrix with dc = 0) with the factorisation of K and
  // iterative refinement against K0, which removes dc's effect whenever A has full row rank (the
  // iteration contracts at a rate ~ dc / (dc + sigma_min(A H^-1 A^T))). Refinement stops once
  // |rhs - K0 s| <= eta |rhs| (an inexact step with forcing term eta) or at rounding level; `exact`
  // says whether the residual got there.
  Eigen::VectorXd solve(const Eigen::VectorXd& rhs, double eta, bool& exact);
  // y = K0 s.
  void apply(const Eigen::VectorXd& s, Eigen::VectorXd& y) const;
  // The assembled K in elimination order (its upper triangle) and the pivots of the last complete
  // factorisation, so that benchmarks and tests can compare against another factorisation of it.
  const Eigen::SparseMatrix<double, Eigen::ColMajor, int>& permuted_matrix() const { return K_; }
  const std::vector<double>& pivots() const { return d_; }

  // Where the time goes, for reports.
  double factor_s = 0, solve_s = 0;
  int factorizations = 0, solves = 0;

 private:
  using SpMat = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
  double norm();  // infinity norm of the assembled K0
  Eigen::VectorXd ldl_solve(const Eigen::VectorXd& b) const;

  int n_, m_;
  const std::vector<SparsityEntry>& hs_;
  const std::vector<SparsityEntry>& js_;
  std::shared_ptr<const Analysis> analysis_;
  std::shared_ptr<const supernodal::Schedule> schedule_;  // set_threads's, when it has several tasks
  SpMat K_;  // the analysis's pattern of K, this system's values
  // L's values (one per entry of the analysis's pattern of L, or the supernodal panels), the pivots,
  // a zeroed work row.
  std::vector<double> l_val_, d_, work_;
  bool factorised_ = false;
  const double* h_ = nullptr;
  const double* a_ = nullptr;
  double dw_ = 0, norm_ = 0;
};

}  // namespace iss
