#include "iss/kkt_system.hpp"

#include <Eigen/OrderingMethods>
#include <algorithm>
#include <cmath>
#include <list>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include <cholmod.h>

#include "supernodal_ldlt.hpp"

namespace iss {
namespace {

using Vec = Eigen::VectorXd;
using SpMat = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

constexpr double kEps = std::numeric_limits<double>::epsilon();
double inf_norm(const Vec& v) { return v.size() ? v.lpNorm<Eigen::Infinity>() : 0.0; }

// An N x N compressed-column matrix with the given pattern (outer: N + 1 column starts, inner: row
// indices, sorted within each column) and every stored value equal to `value`.
SpMat pattern_matrix(int N, const std::vector<int>& outer, const std::vector<int>& inner, double value) {
  SpMat M(N, N);
  M.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
  std::copy(outer.begin(), outer.end(), M.outerIndexPtr());
  std::copy(inner.begin(), inner.end(), M.innerIndexPtr());
  std::fill(M.valuePtr(), M.valuePtr() + inner.size(), value);
  return M;
}

// The compressed-column pattern (values zero, rows sorted within each column, duplicates merged) of
// an N x N matrix with entries at rc[k] = (row, col); slot[k] is the position of entry k. A counting
// sort by column, then a sort of each (short) column.
SpMat compress(int N, const std::vector<std::pair<int, int>>& rc, std::vector<int>& slot) {
  std::vector<int> start(static_cast<size_t>(N) + 1, 0), ids(rc.size());
  for (const auto& [r, c] : rc) ++start[static_cast<size_t>(c) + 1];
  for (int c = 0; c < N; ++c) start[c + 1] += start[c];
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (size_t k = 0; k < rc.size(); ++k) ids[fill[rc[k].second]++] = static_cast<int>(k);
  }
  std::vector<int> outer(static_cast<size_t>(N) + 1, 0), inner;
  inner.reserve(rc.size());
  slot.assign(rc.size(), -1);
  for (int c = 0; c < N; ++c) {
    const auto b = ids.begin() + start[c], e = ids.begin() + start[c + 1];
    std::sort(b, e, [&](int x, int y) { return rc[x].first < rc[y].first; });
    for (auto it = b; it != e; ++it) {
      if (inner.size() == static_cast<size_t>(outer[c]) || inner.back() != rc[*it].first) inner.push_back(rc[*it].first);
      slot[*it] = static_cast<int>(inner.size()) - 1;
    }
    outer[c + 1] = static_cast<int>(inner.size());
  }
  return pattern_matrix(N, outer, inner, 0.0);
}

// The symmetric pattern (both triangles and the full diagonal) of H + A^T A over the n variables, from
// the lower-triangle Hessian structure and the Jacobian's: each column j gathers its Hessian
// neighbours and the columns of every constraint row that touches j.
SpMat symmetric_pattern(int n, int m, const std::vector<SparsityEntry>& hs, const std::vector<SparsityEntry>& js) {
  // Rows of A by constraint, and the constraints of each column.
  std::vector<int> row_start(static_cast<size_t>(m) + 1, 0), col_start(static_cast<size_t>(n) + 1, 0);
  for (const auto& e : js) ++row_start[e.row + 1], ++col_start[e.col + 1];
  for (int k = 0; k < m; ++k) row_start[k + 1] += row_start[k];
  for (int j = 0; j < n; ++j) col_start[j + 1] += col_start[j];
  std::vector<int> row_cols(js.size()), col_rows(js.size());
  {
    std::vector<int> rf(row_start.begin(), row_start.end() - 1), cf(col_start.begin(), col_start.end() - 1);
    for (const auto& e : js) row_cols[rf[e.row]++] = e.col, col_rows[cf[e.col]++] = e.row;
  }
  // Hessian neighbours of each column, both triangles.
  std::vector<int> h_start(static_cast<size_t>(n) + 1, 0), h_adj(2 * hs.size());
  for (const auto& e : hs) ++h_start[e.col + 1], ++h_start[e.row + 1];
  for (int j = 0; j < n; ++j) h_start[j + 1] += h_start[j];
  {
    std::vector<int> hf(h_start.begin(), h_start.end() - 1);
    for (const auto& e : hs) h_adj[hf[e.col]++] = e.row, h_adj[hf[e.row]++] = e.col;
  }
  std::vector<int> mark(static_cast<size_t>(n), -1), outer(static_cast<size_t>(n) + 1, 0), inner;
  inner.reserve(h_adj.size() + static_cast<size_t>(n) + 4 * js.size());
  const auto add = [&](int i, int j) {
    if (mark[i] != j) mark[i] = j, inner.push_back(i);
  };
  for (int j = 0; j < n; ++j) {
    add(j, j);
    for (int q = h_start[j]; q < h_start[j + 1]; ++q) add(h_adj[q], j);
    for (int q = col_start[j]; q < col_start[j + 1]; ++q) {
      const int k = col_rows[q];
      for (int p = row_start[k]; p < row_start[k + 1]; ++p) add(row_cols[p], j);
    }
    std::sort(inner.begin() + outer[j], inner.end());
    outer[j + 1] = static_cast<int>(inner.size());
  }
  return pattern_matrix(n, outer, inner, 1.0);
}

// Whether the supernodal factorisation is the faster for a matrix whose L has these columns: where
// they are long enough for the dense panels to pay for their bookkeeping. A strand's L is banded,
// with short columns; a weave's is two-dimensional. The threshold sits at the measured crossover
// (docs/newton-profile.md, "A supernodal factorisation").
bool prefer_supernodal(const std::vector<int>& l_start) {
  constexpr long kMeanColumnEntries = 10;
  const long columns = static_cast<long>(l_start.size()) - 1;
  return columns > 0 && l_start.back() > kMeanColumnEntries * columns;
}

// A nested-dissection order of the symmetric pattern S (both triangles), CHOLMOD's. Empty if CHOLMOD
// fails.
std::vector<int> nested_dissection_of(const SpMat& S) {
  // METIS reseeds and draws from libc's one generator (srand, rand) in every call: two calls at once
  // would interleave their draws and give orders that depend on the timing.
  static std::mutex metis;
  const std::lock_guard<std::mutex> lock(metis);
  const int n = static_cast<int>(S.rows());
  cholmod_common c;
  cholmod_start(&c);
  c.print = 0;
  std::vector<int> perm(static_cast<size_t>(n)), cparent(static_cast<size_t>(n)), cmember(static_cast<size_t>(n));
  cholmod_sparse* A = cholmod_allocate_sparse(n, n, S.nonZeros(), 1, 1, 1, CHOLMOD_PATTERN, &c);
  if (A) {
    std::copy(S.outerIndexPtr(), S.outerIndexPtr() + n + 1, static_cast<int*>(A->p));
    std::copy(S.innerIndexPtr(), S.innerIndexPtr() + S.nonZeros(), static_cast<int*>(A->i));
    // Its defaults: METIS node separators applied recursively, the parts in a constrained minimum
    // degree order.
    const auto parts = cholmod_nested_dissection(A, nullptr, 0, perm.data(), cparent.data(), cmember.data(), &c);
    if (parts < 0) perm.clear();
    cholmod_free_sparse(&A, &c);
  } else {
    perm.clear();
  }
  cholmod_finish(&c);
  return perm;
}

bool same_structure(const std::vector<SparsityEntry>& a, const std::vector<SparsityEntry>& b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(),
                    [](const SparsityEntry& x, const SparsityEntry& y) { return x.row == y.row && x.col == y.col; });
}

}  // namespace

// Everything of a KktSystem that depends on the structures alone; immutable once built.
struct KktSystem::Analysis {
  // What the analysis is a function of.
  struct Key {
    int n, m, dense_row_entries;
    KktFactorisation factorisation;
    std::vector<SparsityEntry> hessian_structure, jacobian_structure;
  };
  explicit Analysis(Key of);
  bool matches(int n, int m, const std::vector<SparsityEntry>& hs, const std::vector<SparsityEntry>& js,
               int dense_row_entries, KktFactorisation factorisation) const {
    return n == key.n && m == key.m && dense_row_entries == key.dense_row_entries &&
           factorisation == key.factorisation && same_structure(hs, key.hessian_structure) &&
           same_structure(js, key.jacobian_structure);
  }
  std::pair<int, int> upper(int i, int j) const {
    const int a = pos[i], b = pos[j];
    return {std::min(a, b), std::max(a, b)};
  }
  void build();    // K's pattern and slots from pos, then analyse()
  void analyse();  // elimination tree, row patterns and slots of L from the pattern of K

  const Key key;
  int dense_rows = 0;
  std::vector<int> pos;  // original index (variables, then constraints) -> position in K
  SpMat K;               // the pattern of K's upper triangle in elimination order, values zero
  std::vector<int> h_slot, a_slot, d_slot;
  // L (unit lower, diagonal not stored) by columns: l_start (N + 1) and l_row (one per entry). Row k
  // of L in the order the elimination visits it: row_start (N + 1), row_col (the column i of each
  // entry) and row_slot (its position among L's entries).
  std::vector<int> l_start, l_row, row_start, row_col, row_slot;
  bool complete = false;
  // The supernodes of L, when the numeric factorisation is the supernodal one, and whether the
  // variables are then in a nested-dissection order instead of AMD's.
  std::optional<supernodal::Structure> supernodes;
  bool nested_dissection_order = false;
};

namespace {

// The analyses of the most recently built systems, most recent first. A handful: a stage's solve and
// its verdict, and the repeated strands of a weave, are consecutive uses of one pattern.
class AnalysisCache {
 public:
  using Ptr = std::shared_ptr<const KktSystem::Analysis>;
  template <class Build>
  Ptr get(int n, int m, const std::vector<SparsityEntry>& hs, const std::vector<SparsityEntry>& js,
          int dense_row_entries, KktFactorisation factorisation, Build&& build) {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      for (auto it = recent_.begin(); it != recent_.end(); ++it)
        if ((*it)->matches(n, m, hs, js, dense_row_entries, factorisation)) {
          recent_.splice(recent_.begin(), recent_, it);
          return recent_.front();
        }
    }
    Ptr made = build();  // outside the lock: another thread may build the same one meanwhile, harmlessly
    const std::lock_guard<std::mutex> lock(mutex_);
    recent_.push_front(made);
    if (recent_.size() > kCapacity) recent_.pop_back();
    return made;
  }

 private:
  static constexpr size_t kCapacity = 4;
  std::mutex mutex_;
  std::list<Ptr> recent_;
};

AnalysisCache& analysis_cache() {
  static AnalysisCache cache;
  return cache;
}

}  // namespace

KktSystem::KktSystem(int n, int m, const std::vector<SparsityEntry>& hs, const std::vector<SparsityEntry>& js,
                     int dense_row_entries, KktFactorisation factorisation)
    : n_(n), m_(m), hs_(hs), js_(js) {
  analysis_ = analysis_cache().get(n, m, hs, js, dense_row_entries, factorisation, [&] {
    return std::make_shared<const Analysis>(Analysis::Key{n, m, dense_row_entries, factorisation, hs, js});
  });
  K_ = analysis_->K;
  l_val_.assign(analysis_->supernodes ? static_cast<size_t>(analysis_->supernodes->values()) : analysis_->l_row.size(), 0.0);
  d_.assign(static_cast<size_t>(n + m), 0.0);
  work_.assign(static_cast<size_t>(n + m), 0.0);
}

bool KktSystem::analysed() const { return analysis_->complete; }
int KktSystem::dense_rows() const { return analysis_->dense_rows; }
bool KktSystem::supernodal() const { return analysis_->supernodes.has_value(); }
bool KktSystem::nested_dissection() const { return analysis_->nested_dissection_order; }

int KktSystem::factorisation_threads() const { return schedule_ ? static_cast<int>(schedule_->tasks.size()) : 1; }

void KktSystem::set_threads(int threads) {
  const int count = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  schedule_.reset();
  if (!analysis_->supernodes || count < 2) return;
  // The sparse constraint rows come first (Analysis: pos), their pivots exactly -dc.
  const int sparse_rows = m_ - analysis_->dense_rows;
  auto s = std::make_shared<supernodal::Schedule>(supernodal::schedule(*analysis_->supernodes, count, sparse_rows));
  if (s->tasks.size() > 1) schedule_ = std::move(s);
}

KktSystem::Analysis::Analysis(Key of) : key(std::move(of)), pos(static_cast<size_t>(key.n + key.m)) {
  const int n = key.n, m = key.m;
  const std::vector<SparsityEntry>& hs = key.hessian_structure;
  const std::vector<SparsityEntry>& js = key.jacobian_structure;
  std::vector<int> row_entries(static_cast<size_t>(m), 0);
  for (const auto& e : js) ++row_entries[e.row];
  std::vector<bool> dense(static_cast<size_t>(m), false);
  for (int k = 0; k < m; ++k) dense[k] = row_entries[k] > key.dense_row_entries, dense_rows += dense[k] ? 1 : 0;
  // AMD order of the variables on the pattern of H + A^T A over the sparse rows, built directly in
  // compressed form (both triangles, as the ordering wants them).
  std::vector<SparsityEntry> sparse_js;
  sparse_js.reserve(js.size());
  for (const auto& e : js)
    if (!dense[e.row]) sparse_js.push_back(e);
  const SpMat S = symmetric_pattern(n, m, hs, sparse_js);
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> amd;
  // AMDOrdering would first symmetrise its input (a transpose and a sum); S is symmetric already.
  {
    SpMat work = S;  // the ordering uses its argument as workspace
    Eigen::internal::minimum_degree_ordering(work, amd);  // amd.indices()[k]: the variable eliminated k-th
  }
  const int sparse_rows = m - dense_rows;
  for (int k = 0, s = 0, d = 0; k < m; ++k) pos[n + k] = dense[k] ? sparse_rows + n + d++ : s++;
  const auto place = [&](const int* order) {
    for (int k = 0; k < n; ++k) pos[order[k]] = sparse_rows + k;
    build();
  };
  place(amd.indices().data());
  // The supernodal factorisation does a weave's separators as dense blocks, where nested dissection
  // saves work that minimum degree does not (docs/newton-profile.md); it is taken when it saves at
  // least a tenth of the multiply-adds, a margin for its longer panels' other costs.
  if (supernodes) {
    const double amd_work = supernodes->multiply_adds;
    const std::vector<int> nd = nested_dissection_of(S);
    if (!nd.empty()) {
      place(nd.data());
      if (supernodes && supernodes->multiply_adds <= 0.9 * amd_work) {
        nested_dissection_order = true;
      } else {
        place(amd.indices().data());
      }
    }
  }
}

void KktSystem::Analysis::build() {
  const int n = key.n, m = key.m;
  const std::vector<SparsityEntry>& hs = key.hessian_structure;
  const std::vector<SparsityEntry>& js = key.jacobian_structure;
  // The upper triangle of the permuted K: the Hessian's entries, the Jacobian's, then the diagonal;
  // each entry's slot in the value array comes out of the compression.
  std::vector<std::pair<int, int>> rc;
  rc.reserve(hs.size() + js.size() + static_cast<size_t>(n + m));
  for (const auto& e : hs) rc.push_back(upper(e.row, e.col));
  for (const auto& e : js) rc.push_back(upper(n + e.row, e.col));
  for (int i = 0; i < n + m; ++i) rc.emplace_back(pos[i], pos[i]);
  std::vector<int> slot;
  K = compress(n + m, rc, slot);
  h_slot.assign(slot.begin(), slot.begin() + static_cast<long>(hs.size()));
  a_slot.assign(slot.begin() + static_cast<long>(hs.size()), slot.begin() + static_cast<long>(hs.size() + js.size()));
  d_slot.assign(slot.begin() + static_cast<long>(hs.size() + js.size()), slot.end());
  analyse();
}

void KktSystem::Analysis::analyse() {
  const int N = key.n + key.m;
  supernodes.reset();  // analyse() may run again on another order
  const int* outer = K.outerIndexPtr();
  const int* inner = K.innerIndexPtr();
  // The elimination tree and the count of each column of L, as Eigen's analyzePattern computes them.
  std::vector<int> parent(static_cast<size_t>(N), -1), tags(static_cast<size_t>(N)), count(static_cast<size_t>(N), 0);
  for (int k = 0; k < N; ++k) {
    tags[k] = k;
    for (int q = outer[k]; q < outer[k + 1]; ++q)
      for (int i = inner[q]; i < k && tags[i] != k; i = parent[i]) {
        if (parent[i] == -1) parent[i] = k;
        ++count[i];
        tags[i] = k;
      }
  }
  l_start.assign(static_cast<size_t>(N) + 1, 0);
  for (int k = 0; k < N; ++k) l_start[k + 1] = l_start[k] + count[k];
  const size_t nnz = static_cast<size_t>(l_start[N]);
  l_row.assign(nnz, 0);
  row_col.assign(nnz, 0);
  row_slot.assign(nnz, 0);
  row_start.assign(static_cast<size_t>(N) + 1, 0);
  // Each row's pattern in the topological order of the numeric factorisation (the reach of column k's
  // entries in the tree, each path pushed on a stack), and the slot each entry fills in its column.
  std::vector<int> pattern(static_cast<size_t>(N)), filled(static_cast<size_t>(N), 0);
  std::fill(tags.begin(), tags.end(), -1);
  size_t t = 0;
  for (int k = 0; k < N; ++k) {
    int top = N;
    tags[k] = k;
    for (int q = outer[k]; q < outer[k + 1]; ++q) {
      int i = inner[q];
      if (i > k) continue;
      int len = 0;
      for (; tags[i] != k; i = parent[i]) pattern[len++] = i, tags[i] = k;
      while (len > 0) pattern[--top] = pattern[--len];
    }
    for (; top < N; ++top, ++t) {
      const int i = pattern[top];
      const int slot = l_start[i] + filled[i]++;
      row_col[t] = i;
      row_slot[t] = slot;
      l_row[slot] = k;
    }
    row_start[k + 1] = static_cast<int>(t);
  }
  complete = t == nnz;
  if (!complete) return;
  const bool use_supernodes = key.factorisation == KktFactorisation::Supernodal ||
                              (key.factorisation == KktFactorisation::Automatic && prefer_supernodal(l_start));
  if (use_supernodes) supernodes = supernodal::analyse(N, outer, inner, parent, l_start, l_row);
}

void KktSystem::assemble(const double* h, const double* a, double dw, double dc) {
  h_ = h;
  a_ = a;
  dw_ = dw;
  const std::vector<int>& h_slot = analysis_->h_slot;
  const std::vector<int>& a_slot = analysis_->a_slot;
  const std::vector<int>& d_slot = analysis_->d_slot;
  double* v = K_.valuePtr();
  std::fill(v, v + K_.nonZeros(), 0.0);
  if (h) {
    for (size_t e = 0; e < h_slot.size(); ++e) v[h_slot[e]] += h[e];
  } else {
    for (int i = 0; i < n_; ++i) v[d_slot[i]] += 1.0;
  }
  for (int i = 0; i < n_; ++i) v[d_slot[i]] += dw;
  for (size_t e = 0; e < a_slot.size(); ++e) v[a_slot[e]] += a[e];
  for (int k = 0; k < m_; ++k) v[d_slot[n_ + k]] -= dc;
  norm_ = -1;  // computed by the first solve: most assemblies of an inertia search are never solved
}

double KktSystem::norm() {
  if (norm_ >= 0) return norm_;
  Vec rows = Vec::Zero(n_ + m_);
  const double* v = K_.valuePtr();
  const int* outer = K_.outerIndexPtr();
  const int* inner = K_.innerIndexPtr();
  for (int col = 0; col < n_ + m_; ++col)
    for (int q = outer[col]; q < outer[col + 1]; ++q) {
      rows[inner[q]] += std::abs(v[q]);
      if (inner[q] != col) rows[col] += std::abs(v[q]);
    }
  return norm_ = inf_norm(rows);
}

bool KktSystem::factorize(int& positive, int& negative, bool until_wrong_inertia) {
  const ScopedTime timed(factor_s);
  ++factorizations;
  positive = negative = 0;
  factorised_ = false;
  if (analysis_->supernodes) {
    bool complete = false;
    const bool ok = supernodal::factorize(*analysis_->supernodes, schedule_.get(), K_.valuePtr(), l_val_, d_, n_, m_,
                                          until_wrong_inertia, positive, negative, complete);
    factorised_ = ok && complete;
    return ok;
  }
  const int N = n_ + m_;
  const int* outer = K_.outerIndexPtr();
  const int* inner = K_.innerIndexPtr();
  const double* v = K_.valuePtr();
  double* y = work_.data();  // zero between rows
  double* lx = l_val_.data();
  const Analysis& an = *analysis_;
  const int* li = an.l_row.data();
  const int *row_start = an.row_start.data(), *row_col = an.row_col.data(), *row_slot = an.row_slot.data();
  const int* l_start = an.l_start.data();
  for (int k = 0; k < N; ++k) {
    for (int q = outer[k]; q < outer[k + 1]; ++q) y[inner[q]] += v[q];  // column k of the upper triangle
    double d = y[k];
    y[k] = 0.0;
    for (int t = row_start[k]; t < row_start[k + 1]; ++t) {
      const int i = row_col[t], slot = row_slot[t];
      const double yi = y[i];
      y[i] = 0.0;
      const double l_ki = yi / d_[i];
      for (int p = l_start[i]; p < slot; ++p) y[li[p]] -= lx[p] * yi;
      d -= l_ki * yi;
      lx[slot] = l_ki;
    }
    d_[k] = d;
    if (!std::isfinite(d) || d == 0.0) {
      std::fill(y, y + N, 0.0);  // rows below k may have been scattered into
      return false;
    }
    (d > 0 ? positive : negative)++;
    if (until_wrong_inertia && (positive > n_ || negative > m_)) {
      std::fill(y, y + N, 0.0);
      return true;
    }
  }
  factorised_ = true;
  return true;
}

void KktSystem::apply(const Vec& s, Vec& y) const {
  y.setZero(n_ + m_);
  if (h_) {
    for (size_t e = 0; e < hs_.size(); ++e) {
      const int r = hs_[e].row, c = hs_[e].col;
      y[r] += h_[e] * s[c];
      if (r != c) y[c] += h_[e] * s[r];
    }
  } else {
    y.head(n_) += s.head(n_);
  }
  y.head(n_) += dw_ * s.head(n_);
  for (size_t e = 0; e < js_.size(); ++e) {
    const int k = n_ + js_[e].row, j = js_[e].col;
    y[j] += a_[e] * s[k];
    y[k] += a_[e] * s[j];
  }
}

Vec KktSystem::solve(const Vec& rhs, double eta, bool& exact) {
  const ScopedTime timed(solve_s);
  Vec s = ldl_solve(rhs);
  ++solves;
  Vec y(n_ + m_);
  apply(s, y);
  Vec r = rhs - y;
  double rn = inf_norm(r);
  const double rhs_norm = inf_norm(rhs), k_norm = norm();
  for (int it = 0; it < 12; ++it) {
    if (!(rn > std::max(4 * kEps * (k_norm * inf_norm(s) + rhs_norm), eta * rhs_norm))) break;
    Vec s2 = s + ldl_solve(r);
    ++solves;
    apply(s2, y);
    Vec r2 = rhs - y;
    const double rn2 = inf_norm(r2);
    const bool better = rn2 < rn;
    if (better) {
      s.swap(s2);
      r.swap(r2);
    }
    if (!(rn2 < 0.5 * rn)) {
      if (better) rn = rn2;
      break;
    }
    rn = rn2;
  }
  exact = rn <= std::max(1e-10 * (k_norm * inf_norm(s) + rhs_norm), eta * rhs_norm);
  return s;
}

Vec KktSystem::ldl_solve(const Vec& b) const {
  if (!factorised_) return Vec::Constant(n_ + m_, std::numeric_limits<double>::quiet_NaN());
  const std::vector<int>& pos = analysis_->pos;
  Vec bp(n_ + m_);
  for (int i = 0; i < n_ + m_; ++i) bp[pos[i]] = b[i];
  if (analysis_->supernodes) {
    supernodal::solve(*analysis_->supernodes, l_val_, d_, bp.data());
    Vec out(n_ + m_);
    for (int i = 0; i < n_ + m_; ++i) out[i] = bp[pos[i]];
    return out;
  }
  // L z = b, z /= D, L^T x = z, in the order (and with the operations) of Eigen's triangular solves.
  const int N = n_ + m_;
  const double* lx = l_val_.data();
  const int* li = analysis_->l_row.data();
  const int* l_start = analysis_->l_start.data();
  for (int i = 0; i < N; ++i) {
    const double t = bp[i];
    if (t != 0.0)
      for (int p = l_start[i]; p < l_start[i + 1]; ++p) bp[li[p]] -= t * lx[p];
  }
  for (int i = 0; i < N; ++i) bp[i] = (1.0 / d_[i]) * bp[i];
  for (int i = N - 1; i >= 0; --i) {
    double t = bp[i];
    for (int p = l_start[i]; p < l_start[i + 1]; ++p) t -= lx[p] * bp[li[p]];
    bp[i] = t;
  }
  const Vec& sp = bp;
  Vec out(n_ + m_);
  for (int i = 0; i < n_ + m_; ++i) out[i] = sp[pos[i]];
  return out;
}

}  // namespace iss
