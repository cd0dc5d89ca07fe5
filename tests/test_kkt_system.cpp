// KktSystem (kkt_system.hpp): its solves against a dense solve of the same matrix, and the sharing
// of one symbolic analysis between systems on the same structures.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>
#include <thread>
#include <vector>

#include "iss/kkt_system.hpp"

using iss::KktSystem;
using iss::SparsityEntry;

namespace {

// A chain of n variables: H tridiagonal (lower triangle, diagonal first in each column), and m rows
// of A, row k touching variables k, k + 1 and k + 3 (k + 3 < n).
struct ChainKkt {
  int n, m;
  std::vector<SparsityEntry> hs, js;
  std::vector<double> h, a;
};

ChainKkt chain_kkt(int n, int m) {
  ChainKkt c{n, m, {}, {}, {}, {}};
  for (int j = 0; j < n; ++j) {
    c.hs.push_back({j, j});
    c.h.push_back(4.0 + 0.1 * j);
    if (j + 1 < n) c.hs.push_back({j + 1, j}), c.h.push_back(-1.0);
  }
  for (int k = 0; k < m; ++k)
    for (int j : {k, k + 1, k + 3}) c.js.push_back({k, j}), c.a.push_back(1.0 + 0.25 * j - 0.5 * k);
  return c;
}

// The unregularised K = [H A^T; A 0] as a dense matrix.
Eigen::MatrixXd dense_kkt(const ChainKkt& c) {
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(c.n + c.m, c.n + c.m);
  for (size_t e = 0; e < c.hs.size(); ++e) {
    K(c.hs[e].row, c.hs[e].col) += c.h[e];
    if (c.hs[e].row != c.hs[e].col) K(c.hs[e].col, c.hs[e].row) += c.h[e];
  }
  for (size_t e = 0; e < c.js.size(); ++e) {
    K(c.n + c.js[e].row, c.js[e].col) += c.a[e];
    K(c.js[e].col, c.n + c.js[e].row) += c.a[e];
  }
  return K;
}

// Whether s solves K s = rhs as a dense LU of K does, to rounding.
bool agrees_with_dense(const ChainKkt& c, const Eigen::VectorXd& rhs, const Eigen::VectorXd& s) {
  const Eigen::VectorXd ref = dense_kkt(c).partialPivLu().solve(rhs);
  return (s - ref).lpNorm<Eigen::Infinity>() <= 1e-12 * ref.lpNorm<Eigen::Infinity>();
}

Eigen::VectorXd solve_with(KktSystem& kkt, const ChainKkt& c, const Eigen::VectorXd& rhs) {
  kkt.assemble(c.h.data(), c.a.data(), 0.0, 1e-10);
  int pos = 0, neg = 0;
  REQUIRE(kkt.factorize(pos, neg));
  CHECK(pos == c.n);  // H positive definite, A of full row rank: the inertia of a minimum
  CHECK(neg == c.m);
  bool exact = false;
  const Eigen::VectorXd s = kkt.solve(rhs, 1e-14, exact);
  CHECK(exact);
  return s;
}

Eigen::VectorXd test_rhs(int size) {
  Eigen::VectorXd r(size);
  for (int i = 0; i < size; ++i) r[i] = std::sin(1.0 + i);
  return r;
}

}  // namespace

TEST_CASE("KktSystem solves the KKT matrix as a dense factorisation does", "[kkt]") {
  const ChainKkt c = chain_kkt(12, 4);
  KktSystem kkt(c.n, c.m, c.hs, c.js);
  REQUIRE(kkt.analysed());
  const Eigen::VectorXd rhs = test_rhs(c.n + c.m);
  CHECK(agrees_with_dense(c, rhs, solve_with(kkt, c, rhs)));
}

TEST_CASE("KktSystems on the same structures share one analysis, others do not", "[kkt]") {
  const ChainKkt c = chain_kkt(10, 3);
  const ChainKkt copy = chain_kkt(10, 3);  // equal structures in other vectors
  KktSystem first(c.n, c.m, c.hs, c.js);
  KktSystem same(copy.n, copy.m, copy.hs, copy.js);
  CHECK(first.shares_analysis_with(same));

  // Same sizes, one Jacobian entry moved: another pattern.
  ChainKkt moved = chain_kkt(10, 3);
  moved.js.back().col = 9;
  KktSystem other(moved.n, moved.m, moved.hs, moved.js);
  CHECK_FALSE(first.shares_analysis_with(other));
  // The same structures with another dense-row threshold: another elimination order.
  KktSystem dense_rows(c.n, c.m, c.hs, c.js, 2);
  CHECK_FALSE(first.shares_analysis_with(dense_rows));
  CHECK(dense_rows.dense_rows() == c.m);

  // A shared analysis gives the same bits as the first system's.
  const Eigen::VectorXd rhs = test_rhs(c.n + c.m);
  const Eigen::VectorXd s1 = solve_with(first, c, rhs);
  const Eigen::VectorXd s2 = solve_with(same, copy, rhs);
  CHECK(s1 == s2);
  CHECK(first.pivots() == same.pivots());
}

TEST_CASE("A KktSystem keeps its analysis after the cache has moved on, and threads may build at once", "[kkt]") {
  const ChainKkt c = chain_kkt(9, 3);
  KktSystem kept(c.n, c.m, c.hs, c.js);
  // Many other patterns since: whatever the cache holds now, `kept` still owns its analysis.
  std::vector<ChainKkt> others;
  for (int n = 20; n < 40; ++n) others.push_back(chain_kkt(n, 2));
  for (const ChainKkt& o : others) KktSystem(o.n, o.m, o.hs, o.js);
  const Eigen::VectorXd rhs = test_rhs(c.n + c.m);
  CHECK(agrees_with_dense(c, rhs, solve_with(kept, c, rhs)));

  // Two threads building systems on a few patterns at once (for the sanitizers' eyes too): every
  // system is analysed and solves as the dense factorisation does.
  std::vector<int> failures(2, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 2; ++t)
    threads.emplace_back([&, t] {
      for (int round = 0; round < 50; ++round) {
        const ChainKkt& o = others[(round + t) % 6];
        KktSystem kkt(o.n, o.m, o.hs, o.js);
        kkt.assemble(o.h.data(), o.a.data(), 0.0, 1e-10);
        int pos = 0, neg = 0;
        bool exact = false;
        const Eigen::VectorXd r = test_rhs(o.n + o.m);
        if (!kkt.analysed() || !kkt.factorize(pos, neg)) {
          ++failures[t];
          continue;
        }
        if (!agrees_with_dense(o, r, kkt.solve(r, 1e-14, exact))) ++failures[t];
      }
    });
  for (auto& th : threads) th.join();
  CHECK(failures == std::vector<int>{0, 0});
}

namespace {

// A g x g grid of variables: H the 5-point stencil (diagonal 4 + shift, neighbours -1), and m sparse
// rows of A of three variables each, plus one row over every other variable, more than
// KktSystem::kDenseRowEntries, which the elimination order puts last. Its L has wide supernodes.
ChainKkt grid_kkt(int g, int m, double shift) {
  const int n = g * g;
  ChainKkt c{n, m + 1, {}, {}, {}, {}};
  for (int j = 0; j < n; ++j) {
    c.hs.push_back({j, j});
    c.h.push_back(4.0 + shift + 0.01 * j);
    if (j % g + 1 < g) c.hs.push_back({j + 1, j}), c.h.push_back(-1.0);
    if (j + g < n) c.hs.push_back({j + g, j}), c.h.push_back(-1.0);
  }
  for (int k = 0; k < m; ++k)
    for (int j : {(7 * k) % n, (7 * k + 1) % n, (13 * k + 5) % n})
      if (c.js.empty() || c.js.back().row != k || c.js.back().col != j) c.js.push_back({k, j}), c.a.push_back(1.0 + 0.1 * k);
  for (int j = 0; j < n; j += 2) c.js.push_back({m, j}), c.a.push_back(0.5 + 0.001 * j);
  return c;
}

using iss::KktFactorisation;

double largest_relative_difference(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]) / std::max(std::abs(a[i]), 1e-300));
  return worst;
}

}  // namespace

TEST_CASE("The supernodal factorisation has the simplicial one's pivots, inertia and solves", "[kkt]") {
  SECTION("a minimum: solves as the dense factorisation does") {
    const ChainKkt c = grid_kkt(14, 20, 0.0);
    KktSystem simplicial(c.n, c.m, c.hs, c.js, KktSystem::kDenseRowEntries, KktFactorisation::Simplicial);
    KktSystem supernodal(c.n, c.m, c.hs, c.js, KktSystem::kDenseRowEntries, KktFactorisation::Supernodal);
    REQUIRE(supernodal.supernodal());
    REQUIRE_FALSE(simplicial.supernodal());
    CHECK(supernodal.dense_rows() == 1);
    const Eigen::VectorXd rhs = test_rhs(c.n + c.m);
    const Eigen::VectorXd s1 = solve_with(simplicial, c, rhs), s2 = solve_with(supernodal, c, rhs);
    CHECK(agrees_with_dense(c, rhs, s2));
    // The same elimination order, other summation orders: the pivots agree to rounding. (With the
    // solves' dc = 1e-10 the variables' pivots come out of A^T A / dc, whose cancellation amplifies
    // rounding by ~1e10; compared here at a dc that does not.)
    int p = 0, n = 0;
    simplicial.assemble(c.h.data(), c.a.data(), 0.0, 1.0);
    supernodal.assemble(c.h.data(), c.a.data(), 0.0, 1.0);
    REQUIRE(simplicial.factorize(p, n));
    REQUIRE(supernodal.factorize(p, n));
    CHECK(largest_relative_difference(simplicial.pivots(), supernodal.pivots()) < 1e-13);
  }
  SECTION("a saddle: the same inertia, and the inertia search stops at the same pivot") {
    const ChainKkt c = grid_kkt(14, 20, -6.0);  // H's eigenvalues in (-2, 6)
    for (bool until_wrong_inertia : {false, true}) {
      KktSystem simplicial(c.n, c.m, c.hs, c.js, KktSystem::kDenseRowEntries, KktFactorisation::Simplicial);
      KktSystem supernodal(c.n, c.m, c.hs, c.js, KktSystem::kDenseRowEntries, KktFactorisation::Supernodal);
      int p1 = 0, n1 = 0, p2 = 0, n2 = 0;
      simplicial.assemble(c.h.data(), c.a.data(), 0.0, 1.0);
      supernodal.assemble(c.h.data(), c.a.data(), 0.0, 1.0);
      REQUIRE(simplicial.factorize(p1, n1, until_wrong_inertia));
      REQUIRE(supernodal.factorize(p2, n2, until_wrong_inertia));
      if (until_wrong_inertia) CHECK(p1 + n1 < c.n + c.m);  // stopped before the last pivot
      else CHECK(p1 + n1 == c.n + c.m);
      CHECK(n1 > c.m);  // wrong inertia
      CHECK(p2 == p1);
      CHECK(n2 == n1);
      // Rounding grows in an indefinite elimination without pivoting: a looser bound than for the
      // minimum's, still far below any difference of substance.
      if (!until_wrong_inertia) CHECK(largest_relative_difference(simplicial.pivots(), supernodal.pivots()) < 1e-10);
      // A failed inertia search is never solved with: solves give NaN.
      bool exact = true;
      if (until_wrong_inertia) CHECK(supernodal.solve(test_rhs(c.n + c.m), 1e-14, exact).hasNaN());
    }
  }
  SECTION("a zero pivot is refused, first or after updates") {
    ChainKkt c = grid_kkt(10, 5, 0.0);
    {
      KktSystem supernodal(c.n, c.m, c.hs, c.js, KktSystem::kDenseRowEntries, KktFactorisation::Supernodal);
      supernodal.assemble(c.h.data(), c.a.data(), 0.0, 0.0);  // the constraint rows' pivots are -dc = 0
      int p = 0, n = 0;
      CHECK_FALSE(supernodal.factorize(p, n));
    }
    // Two more variables coupled only to each other by [1 1; 1 1]: whichever is eliminated second
    // has the pivot 1 - 1 * 1 = 0 exactly, after the first's update.
    const int a = c.n, b = c.n + 1;
    c.n += 2;
    c.hs.push_back({a, a}), c.h.push_back(1.0);
    c.hs.push_back({b, a}), c.h.push_back(1.0);
    c.hs.push_back({b, b}), c.h.push_back(1.0);
    KktSystem supernodal(c.n, c.m, c.hs, c.js, KktSystem::kDenseRowEntries, KktFactorisation::Supernodal);
    KktSystem simplicial(c.n, c.m, c.hs, c.js, KktSystem::kDenseRowEntries, KktFactorisation::Simplicial);
    supernodal.assemble(c.h.data(), c.a.data(), 0.0, 1.0);
    simplicial.assemble(c.h.data(), c.a.data(), 0.0, 1.0);
    int p = 0, n = 0;
    CHECK_FALSE(simplicial.factorize(p, n));
    CHECK_FALSE(supernodal.factorize(p, n));
    bool exact = true;
    CHECK(supernodal.solve(test_rhs(c.n + c.m), 1e-14, exact).hasNaN());
  }
}

TEST_CASE("KktFactorisation::Automatic keeps short columns simplicial and takes long ones supernodal", "[kkt]") {
  // The rule (kkt_system.cpp, prefer_supernodal) is on the mean length of L's columns: a chain's
  // are a few entries, a 30 x 30 grid's (two-dimensional, like a weave) tens.
  const ChainKkt chain = chain_kkt(200, 50);
  CHECK_FALSE(KktSystem(chain.n, chain.m, chain.hs, chain.js).supernodal());
  const ChainKkt grid = grid_kkt(30, 40, 0.0);
  KktSystem automatic(grid.n, grid.m, grid.hs, grid.js);
  CHECK(automatic.supernodal());
  // On a grid nested dissection saves far more than the tenth of the work it must (kkt_system.cpp),
  // so the solve below checks the factorisation in that order too.
  CHECK(automatic.nested_dissection());
  const Eigen::VectorXd rhs = test_rhs(grid.n + grid.m);
  CHECK(agrees_with_dense(grid, rhs, solve_with(automatic, grid, rhs)));
}

namespace {

// The LDL^T pivots, without pivoting, of the symmetric matrix whose upper triangle is U.
std::vector<double> dense_pivots(const Eigen::SparseMatrix<double, Eigen::ColMajor, int>& U) {
  const Eigen::MatrixXd upper = Eigen::MatrixXd(U);
  Eigen::MatrixXd A = upper + upper.transpose();
  A.diagonal() = upper.diagonal();
  const int N = static_cast<int>(A.rows());
  std::vector<double> d(static_cast<size_t>(N));
  for (int k = 0; k < N; ++k) {
    d[k] = A(k, k);
    for (int i = k + 1; i < N; ++i)
      for (int j = k + 1; j <= i; ++j) A(i, j) -= A(i, k) * A(j, k) / d[k];
    for (int i = k + 1; i < N; ++i) A(i, k) /= d[k], A(k, i) = A(i, k);
    for (int i = k + 1; i < N; ++i)
      for (int j = k + 1; j < i; ++j) A(j, i) = A(i, j);
  }
  return d;
}

}  // namespace

TEST_CASE("The supernodal factorisation on random structures: pivots of a dense LDL^T in its order", "[kkt]") {
  // Random patterns of H and A (rows of 1 to 12 entries, those above 8 eliminated last as dense
  // rows), diagonally dominant values of either sign: the pivots in KktSystem's elimination order
  // against a dense elimination of the same permuted matrix, the solves against a dense LU, and
  // the inertia search's early stop against the dense pivots' running counts.
  std::mt19937 rng(20261225);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 60), m = static_cast<int>(rng() % (n / 2 + 1));
    const double density = trial % 3 == 0 ? 0.05 : trial % 3 == 1 ? 0.2 : 0.5;
    ChainKkt c{n, m, {}, {}, {}, {}};
    for (int j = 0; j < n; ++j) {
      c.hs.push_back({j, j});
      c.h.push_back((u(rng) < 0.2 ? -1.0 : 1.0) * (n + 13.0));
      for (int i = j + 1; i < n; ++i)
        if (u(rng) < density) c.hs.push_back({i, j}), c.h.push_back(u(rng) - 0.5);
    }
    for (int k = 0; k < m; ++k) {
      const int entries = 1 + static_cast<int>(rng() % 12);
      std::vector<int> cols;
      for (int e = 0; e < entries; ++e) cols.push_back(static_cast<int>(rng() % n));
      std::sort(cols.begin(), cols.end());
      cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
      for (int j : cols) c.js.push_back({k, j}), c.a.push_back(0.5 + u(rng));
    }
    INFO("trial " << trial << ": n " << n << ", m " << m);
    KktSystem kkt(c.n, c.m, c.hs, c.js, 8, KktFactorisation::Supernodal);
    REQUIRE(kkt.supernodal());
    kkt.assemble(c.h.data(), c.a.data(), 0.0, 1.0);
    int pos = 0, neg = 0;
    REQUIRE(kkt.factorize(pos, neg));
    const std::vector<double> d = dense_pivots(kkt.permuted_matrix());
    CHECK(largest_relative_difference(d, kkt.pivots()) < 1e-12);
    int dense_pos = 0, dense_neg = 0;
    for (double v : d) (v > 0 ? dense_pos : dense_neg)++;
    CHECK(pos == dense_pos);
    CHECK(neg == dense_neg);
    if (pos == n && neg == m) {
      // The right inertia with dc = 1 and A of full row rank make K0 (dc = 0) regular: its solve,
      // refined against K0, must leave a residual at rounding level.
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, n);
      for (size_t e = 0; e < c.js.size(); ++e) A(c.js[e].row, c.js[e].col) += c.a[e];
      if (m == 0 || Eigen::FullPivLU<Eigen::MatrixXd>(A).rank() == m) {
        // The refinement removes dc's effect at a rate ~ dc / (dc + sigma_min(A H^-1 A^T)): a small dc.
        kkt.assemble(c.h.data(), c.a.data(), 0.0, 1e-8);
        REQUIRE(kkt.factorize(pos, neg));
        const Eigen::VectorXd rhs = test_rhs(n + m);
        bool exact = false;
        const Eigen::VectorXd sol = kkt.solve(rhs, 1e-14, exact);
        CHECK(exact);
        CHECK((dense_kkt(c) * sol - rhs).lpNorm<Eigen::Infinity>() <= 1e-10 * rhs.lpNorm<Eigen::Infinity>());
      }
    } else {
      // The early stop: the running counts of the dense pivots, up to the first surplus.
      int p = 0, q = 0;
      for (double v : d) {
        (v > 0 ? p : q)++;
        if (p > n || q > m) break;
      }
      int p2 = 0, q2 = 0;
      REQUIRE(kkt.factorize(p2, q2, true));
      CHECK(p2 == p);
      CHECK(q2 == q);
    }
  }
}

TEST_CASE("The supernodal factorisation on several threads is the same bits as on one", "[kkt][threads]") {
  // A 40 x 40 grid (nested dissection, independent halves) and 40 random structures: pivots, solves,
  // the inertia search's early stop and a zero pivot, on 1, 2 and 3 threads.
  std::vector<ChainKkt> cases{grid_kkt(40, 60, 0.0), grid_kkt(40, 60, -6.0)};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 20 + static_cast<int>(rng() % 200), m = static_cast<int>(rng() % (n / 3 + 1));
    ChainKkt c{n, m, {}, {}, {}, {}};
    for (int j = 0; j < n; ++j) {
      c.hs.push_back({j, j});
      c.h.push_back((u(rng) < 0.1 ? -1.0 : 1.0) * 40.0);
      for (int i = j + 1; i < n; ++i)
        if (u(rng) < 4.0 / n) c.hs.push_back({i, j}), c.h.push_back(u(rng) - 0.5);
    }
    for (int k = 0; k < m; ++k) {
      std::vector<int> cols{static_cast<int>(rng() % n), static_cast<int>(rng() % n)};
      std::sort(cols.begin(), cols.end());
      cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
      for (int j : cols) c.js.push_back({k, j}), c.a.push_back(0.5 + u(rng));
    }
    cases.push_back(c);
  }
  int scheduled = 0;  // the cases whose factorisation the threads did share
  for (size_t k = 0; k < cases.size(); ++k) {
    const ChainKkt& c = cases[k];
    INFO("case " << k << ": n " << c.n << ", m " << c.m);
    KktSystem one(c.n, c.m, c.hs, c.js, KktSystem::kDenseRowEntries, KktFactorisation::Supernodal);
    int p1 = 0, n1 = 0;
    one.assemble(c.h.data(), c.a.data(), 0.0, 1e-8);
    const bool ok1 = one.factorize(p1, n1);
    bool exact = false;
    const Eigen::VectorXd s1 = ok1 ? one.solve(test_rhs(c.n + c.m), 1e-14, exact) : Eigen::VectorXd();
    int q1 = 0, r1 = 0;
    const bool stop1 = one.factorize(q1, r1, true);
    for (int threads : {2, 3}) {
      KktSystem many(c.n, c.m, c.hs, c.js, KktSystem::kDenseRowEntries, KktFactorisation::Supernodal);
      many.set_threads(threads);
      if (k < 2) CHECK(many.factorisation_threads() == threads);  // a grid's subtrees split evenly
      scheduled += many.factorisation_threads() > 1 ? 1 : 0;
      many.assemble(c.h.data(), c.a.data(), 0.0, 1e-8);
      int p2 = 0, n2 = 0;
      REQUIRE(many.factorize(p2, n2) == ok1);
      CHECK(p2 == p1);
      CHECK(n2 == n1);
      CHECK(many.pivots() == one.pivots());
      if (ok1) CHECK(many.solve(test_rhs(c.n + c.m), 1e-14, exact) == s1);
      int q2 = 0, r2 = 0;
      CHECK(many.factorize(q2, r2, true) == stop1);
      CHECK(q2 == q1);
      CHECK(r2 == r1);
    }
  }
  // Most random structures have subtrees worth splitting too, so the comparisons above are mostly of
  // factorisations the threads shared.
  CHECK(scheduled >= static_cast<int>(cases.size()));
}
