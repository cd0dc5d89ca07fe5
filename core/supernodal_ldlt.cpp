#include "supernodal_ldlt.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace iss::supernodal {
namespace {

// The position of `row` among the sorted rows [b, e); the analysis guarantees it is there.
int position(const int* b, const int* e, int row) {
  const int* it = std::lower_bound(b, e, row);
  if (it == e || *it != row) throw std::logic_error("supernodal analysis: a row outside its supernode's structure");
  return static_cast<int>(it - b);
}

constexpr int kBlock = 4;  // the columns of a product computed together, and its rows

// U(i, j) = sum over k in [k0, k1) of L(row0 + i, k) F(k - k0, j), for i < len and j < kBlock: L
// column-major with leading dimension ld, F kBlock numbers a row, U column-major with leading
// dimension len. Rows are taken kBlock at a time, each block of U summed in registers over k in
// ascending order.
void block_product(const double* L, long ld, int row0, int len, int k0, int k1, const double* F, double* U) {
  const double* L0 = L + row0;
  int i = 0;
  for (; i + kBlock <= len; i += kBlock) {
    double acc[kBlock][kBlock] = {};
    for (int k = k0; k < k1; ++k) {
      const double* l = L0 + k * ld + i;
      const double* fk = F + (k - k0) * kBlock;
      for (int j = 0; j < kBlock; ++j)
        for (int a = 0; a < kBlock; ++a) acc[j][a] += l[a] * fk[j];
    }
    for (int j = 0; j < kBlock; ++j)
      for (int a = 0; a < kBlock; ++a) U[j * len + i + a] = acc[j][a];
  }
  for (; i < len; ++i) {
    double acc[kBlock] = {};
    for (int k = k0; k < k1; ++k) {
      const double l = L0[k * ld + i];
      for (int j = 0; j < kBlock; ++j) acc[j] += l * F[(k - k0) * kBlock + j];
    }
    for (int j = 0; j < kBlock; ++j) U[j * len + i] = acc[j];
  }
}

// F(k - k0, j) = d_k L(c0 + j, k) for k in [k0, k1), j < nc, and zero for nc <= j < kBlock.
void scaled_rows(const double* P, long r, int c0, int nc, int k0, int k1, const double* d, std::vector<double>& F) {
  F.resize(static_cast<size_t>(k1 - k0) * kBlock);
  for (int k = k0; k < k1; ++k)
    for (int j = 0; j < kBlock; ++j) F[(k - k0) * kBlock + j] = j < nc ? d[k] * P[k * r + c0 + j] : 0.0;
}

// Factorises supernode J's panel P (r rows, w columns) in place into its unit L and pivots dj:
// blocks of kBlock columns, each eliminated column by column and then subtracted from the columns
// after it. Counts the pivots' signs; false on a zero or non-finite pivot, and `stopped` once the
// counts exceed the limits with until_wrong_inertia.
bool factorize_panel(double* P, int r, int w, double* dj, int max_positive, int max_negative, bool until_wrong_inertia,
                     int& positive, int& negative, bool& stopped, std::vector<double>& U, std::vector<double>& F) {
  for (int b0 = 0; b0 < w; b0 += kBlock) {
    const int b1 = std::min(w, b0 + kBlock);
    for (int j = b0; j < b1; ++j) {
      double* col = P + static_cast<long>(j) * r;
      for (int k = b0; k < j; ++k) {
        const double* Lk = P + static_cast<long>(k) * r;
        const double fk = dj[k] * Lk[j];
        for (int i = j; i < r; ++i) col[i] -= Lk[i] * fk;
      }
      const double pivot = col[j];
      if (!std::isfinite(pivot) || pivot == 0.0) return false;
      dj[j] = pivot;
      (pivot > 0 ? positive : negative)++;
      if (until_wrong_inertia && (positive > max_positive || negative > max_negative)) {
        stopped = true;
        return true;
      }
      const double inv = 1.0 / pivot;
      for (int i = j + 1; i < r; ++i) col[i] *= inv;
      col[j] = 1.0;
    }
    for (int c0 = b1; c0 < w; c0 += kBlock) {
      const int nc = std::min(kBlock, w - c0), len = r - c0;
      scaled_rows(P, r, c0, nc, b0, b1, dj, F);
      U.resize(static_cast<size_t>(len) * kBlock);
      block_product(P, r, c0, len, b0, b1, F.data(), U.data());
      for (int j = 0; j < nc; ++j) {
        double* col = P + static_cast<long>(c0 + j) * r + c0;
        for (int q = j; q < len; ++q) col[q] -= U[j * len + q];
      }
    }
  }
  return true;
}

// Subtracts supernode J's update to one target, U = L_rows D L_cols^T, from the target's panel: J's
// panel P (r rows, w columns) factorised, dj its pivots, R its rows; kBlock columns of U at a time.
void apply_update(const Structure& s, const Structure::Update& up, const double* P, int r, int w, const double* dj,
                  const int* R, double* panels, std::vector<double>& U, std::vector<double>& F) {
  const int rT = s.row_start[up.target + 1] - s.row_start[up.target];
  double* PT = panels + s.panel_start[up.target];
  const int fT = s.first[up.target];
  for (int c0 = up.begin; c0 < up.end; c0 += kBlock) {
    const int nc = std::min(kBlock, up.end - c0), len = r - c0;
    scaled_rows(P, r, c0, nc, 0, w, dj, F);
    U.resize(static_cast<size_t>(len) * kBlock);
    block_product(P, r, c0, len, 0, w, F.data(), U.data());
    // Column c0 + j of U from its diagonal down, to the target's rows.
    for (int j = 0; j < nc; ++j) {
      const int c = c0 + j;
      double* colT = PT + static_cast<long>(R[c] - fT) * rT;
      const int* to = s.target_row.data() + up.offset + (c - up.begin);
      const double* x = U.data() + j * len + j;
      for (int q = 0; q < r - c; ++q) colT[to[q]] -= x[q];
    }
  }
}

}  // namespace

Structure analyse(int N, const int* outer, const int* inner, const std::vector<int>& parent,
                  const std::vector<int>& l_start, const std::vector<int>& l_row) {
  Structure s;
  s.columns = N;
  const auto count = [&](int j) { return l_start[j + 1] - l_start[j]; };
  // Supernodes: column j continues j - 1's when its structure is that of j - 1 without j itself.
  std::vector<int> fundamental;
  for (int j = 0; j < N; ++j)
    if (j == 0 || parent[j - 1] != j || count(j - 1) != count(j) + 1) fundamental.push_back(j);
  fundamental.push_back(N);
  // Relaxed: a run of those along a chain of the tree (each one's last column the parent of the
  // next's first) stored as one panel, with explicit zeros where a column's structure is smaller
  // than the run's, when the zeros are few (under 5 %, or under 30 % in a run of at most 8 columns;
  // CHOLMOD's more generous defaults were slower on the small weaves, docs/newton-profile.md). A
  // run's rows are its columns and the structure of its last column,
  // which contains every earlier column's (the tree's nesting); the zeros stay exact zeros.
  const auto merge = [&](int f, int l) {
    const long r = (l - f) + count(l - 1);
    double stored = 0, zeros = 0;
    for (int j = f; j < l; ++j) {
      const double below_diagonal = static_cast<double>(r - (j - f));
      stored += below_diagonal;
      zeros += below_diagonal - (count(j) + 1);
    }
    const double z = zeros / stored;
    const int w = l - f;
    return z < 0.05 || (w <= 8 && z < 0.3);
  };
  std::vector<int> super_of(static_cast<size_t>(N));
  for (size_t F = 0; F + 1 < fundamental.size(); ++F) {
    const int f = fundamental[F], l = fundamental[F + 1];
    const bool continues = !s.first.empty() && parent[f - 1] == f && merge(s.first.back(), l);
    if (!continues) s.first.push_back(f);
    for (int j = f; j < l; ++j) super_of[j] = static_cast<int>(s.first.size()) - 1;
  }
  s.first.push_back(N);
  const int S = s.supernodes();
  s.row_start.assign(static_cast<size_t>(S) + 1, 0);
  s.panel_start.assign(static_cast<size_t>(S) + 1, 0);
  for (int J = 0; J < S; ++J) {
    const int f = s.first[J], w = s.first[J + 1] - f;
    const int last = s.first[J + 1] - 1;
    for (int j = f; j <= last; ++j) s.rows.push_back(j);
    s.rows.insert(s.rows.end(), l_row.begin() + l_start[last], l_row.begin() + l_start[last + 1]);
    s.row_start[J + 1] = static_cast<int>(s.rows.size());
    const int r = s.row_start[J + 1] - s.row_start[J];
    s.panel_start[J + 1] = s.panel_start[J] + static_cast<long>(r) * w;
    for (int j = 0; j < w; ++j) s.multiply_adds += static_cast<double>(j) * (r - j);
  }
  const auto rows_of = [&](int J) { return std::pair{s.rows.data() + s.row_start[J], s.rows.data() + s.row_start[J + 1]}; };
  // Entry (i, k), i <= k, of the upper triangle is L's column i, row k.
  s.entry_slot.resize(static_cast<size_t>(outer[N]));
  for (int k = 0; k < N; ++k)
    for (int q = outer[k]; q < outer[k + 1]; ++q) {
      const int i = inner[q], J = super_of[i];
      const auto [b, e] = rows_of(J);
      const long r = e - b;
      s.entry_slot[q] = s.panel_start[J] + (i - s.first[J]) * r + position(b, e, k);
    }
  // Each supernode's rows below its columns, grouped by the supernode they are columns of.
  s.update_start.assign(static_cast<size_t>(S) + 1, 0);
  for (int J = 0; J < S; ++J) {
    const auto [b, e] = rows_of(J);
    const int r = static_cast<int>(e - b), w = s.first[J + 1] - s.first[J];
    for (int g = w; g < r;) {
      const int T = super_of[b[g]];
      int g1 = g;
      while (g1 < r && super_of[b[g1]] == T) ++g1;
      s.updates.push_back({T, g, g1, static_cast<long>(s.target_row.size())});
      const auto [tb, te] = rows_of(T);
      for (int p = g; p < r; ++p) s.target_row.push_back(position(tb, te, b[p]));
      for (int c = g; c < g1; ++c) s.multiply_adds += static_cast<double>(w) * (r - c);
      g = g1;
    }
    s.update_start[J + 1] = static_cast<int>(s.updates.size());
  }
  return s;
}

bool factorize(const Structure& s, const double* values, std::vector<double>& panels, std::vector<double>& d,
               int max_positive, int max_negative, bool until_wrong_inertia, int& positive, int& negative,
               bool& complete) {
  positive = negative = 0;
  complete = false;
  panels.assign(static_cast<size_t>(s.values()), 0.0);
  d.resize(static_cast<size_t>(s.columns));
  for (size_t q = 0; q < s.entry_slot.size(); ++q) panels[s.entry_slot[q]] += values[q];
  std::vector<double> update, scaled;  // apply_update's work arrays
  for (int J = 0; J < s.supernodes(); ++J) {
    const int f = s.first[J], w = s.first[J + 1] - f;
    const int r = s.row_start[J + 1] - s.row_start[J];
    double* P = panels.data() + s.panel_start[J];
    bool stopped = false;
    if (!factorize_panel(P, r, w, d.data() + f, max_positive, max_negative, until_wrong_inertia, positive, negative,
                         stopped, update, scaled))
      return false;
    if (stopped) return true;
    // Its updates to the supernodes its rows below belong to.
    const int* R = s.rows.data() + s.row_start[J];
    for (int u = s.update_start[J]; u < s.update_start[J + 1]; ++u)
      apply_update(s, s.updates[u], P, r, w, d.data() + f, R, panels.data(), update, scaled);
  }
  complete = true;
  return true;
}

void solve(const Structure& s, const std::vector<double>& panels, const std::vector<double>& d, double* x) {
  const int S = s.supernodes();
  for (int J = 0; J < S; ++J) {  // L z = b
    const int f = s.first[J], w = s.first[J + 1] - f, r = s.row_start[J + 1] - s.row_start[J];
    const double* P = panels.data() + s.panel_start[J];
    const int* R = s.rows.data() + s.row_start[J];
    for (int j = 0; j < w; ++j) {
      const double t = x[f + j];
      if (t == 0.0) continue;
      const double* col = P + static_cast<long>(j) * r;
      for (int i = j + 1; i < r; ++i) x[R[i]] -= col[i] * t;
    }
  }
  for (int i = 0; i < s.columns; ++i) x[i] /= d[i];
  for (int J = S - 1; J >= 0; --J) {  // L^T x = z
    const int f = s.first[J], w = s.first[J + 1] - f, r = s.row_start[J + 1] - s.row_start[J];
    const double* P = panels.data() + s.panel_start[J];
    const int* R = s.rows.data() + s.row_start[J];
    for (int j = w - 1; j >= 0; --j) {
      const double* col = P + static_cast<long>(j) * r;
      double t = x[f + j];
      for (int i = j + 1; i < r; ++i) t -= col[i] * x[R[i]];
      x[f + j] = t;
    }
  }
}

}  // namespace iss::supernodal
