#include "supernodal_ldlt.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <stdexcept>
#include <system_error>
#include <thread>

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
// after it. Counts the pivots' signs; false on a zero or non-finite pivot (its column in `failed`),
// and `stopped` once the counts exceed the limits with until_wrong_inertia.
bool factorize_panel(double* P, int r, int w, double* dj, int max_positive, int max_negative, bool until_wrong_inertia,
                     int& positive, int& negative, bool& stopped, std::vector<double>& U, std::vector<double>& F,
                     int& failed) {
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
      if (!std::isfinite(pivot) || pivot == 0.0) {
        failed = j;
        return false;
      }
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

// Column c0 + j (j < nc) of an update block U (len rows from row c0, kBlock columns), each from its
// diagonal down, subtracted at the target's rows.
void scatter_block(const Structure& s, const Structure::Update& up, const int* R, int r, double* panels, int c0, int nc,
                   int len, const double* U) {
  const int rT = s.row_start[up.target + 1] - s.row_start[up.target];
  double* PT = panels + s.panel_start[up.target];
  const int fT = s.first[up.target];
  for (int j = 0; j < nc; ++j) {
    const int c = c0 + j;
    double* colT = PT + static_cast<long>(R[c] - fT) * rT;
    const int* to = s.target_row.data() + up.offset + (c - up.begin);
    const double* x = U + j * len + j;
    for (int q = 0; q < r - c; ++q) colT[to[q]] -= x[q];
  }
}

// Supernode J's update to one target, U = L_rows D L_cols^T, kBlock columns of U at a time: J's panel
// P (r rows, w columns) factorised, dj its pivots. Each block goes to use(c0, nc, len, U).
template <class Use>
void update_blocks(const Structure::Update& up, const double* P, int r, int w, const double* dj, std::vector<double>& U,
                   std::vector<double>& F, Use&& use) {
  for (int c0 = up.begin; c0 < up.end; c0 += kBlock) {
    const int nc = std::min(kBlock, up.end - c0), len = r - c0;
    scaled_rows(P, r, c0, nc, 0, w, dj, F);
    U.resize(static_cast<size_t>(len) * kBlock);
    block_product(P, r, c0, len, 0, w, F.data(), U.data());
    use(c0, nc, len, U.data());
  }
}

// What one thread of a scheduled factorisation leaves for the calling thread: its updates to the
// supernodes after the tasks, in the order it formed them, and the first column whose pivot was zero
// or not finite, if any.
struct TaskOutput {
  struct Block {
    int J, update, c0, nc, len;
    size_t offset;
  };
  std::vector<Block> blocks;
  std::vector<double> values;
  int failed_at = std::numeric_limits<int>::max();
};

// The counts and limits of an inertia search, and the lowest column at which some task has shown
// that one thread would have stopped: past it no task's work is needed.
struct TaskLimits {
  int positive, negative, max_positive, max_negative;
  bool until_wrong_inertia;
  std::atomic<int>* stop_bound;
};

// Factorises the supernodes of one task (ascending), applying their updates inside the task and
// keeping those to the supernodes from `serial_from` on.
void run_task(const Structure& s, const std::vector<int>& task, int serial_from, const TaskLimits& lim,
              std::vector<double>& panels, std::vector<double>& d, TaskOutput& out) {
  std::vector<double> U, F;
  int positive = lim.positive, negative = lim.negative;
  // At `column` one thread would have stopped, or earlier (the other tasks' columns only add to the
  // counts): no task's work past it is needed.
  const auto stop = [&](int column) {
    int bound = lim.stop_bound->load();
    while (column < bound && !lim.stop_bound->compare_exchange_weak(bound, column)) {
    }
  };
  for (int J : task) {
    const int f = s.first[J], w = s.first[J + 1] - f;
    if (f > lim.stop_bound->load()) return;  // one thread stops before this column
    const int r = s.row_start[J + 1] - s.row_start[J];
    double* P = panels.data() + s.panel_start[J];
    const int before_p = positive, before_n = negative;
    int failed = -1;
    bool stopped = false;
    if (!factorize_panel(P, r, w, d.data() + f, lim.max_positive, lim.max_negative, lim.until_wrong_inertia,
                         positive, negative, stopped, U, F, failed)) {
      out.failed_at = f + failed;
      stop(f + failed);
      return;
    }
    if (stopped) {  // the column: the first of the panel whose counts exceed
      int p = before_p, q = before_n, k = 0;
      for (; k < w; ++k) {
        (d[f + k] > 0 ? p : q)++;
        if (p > lim.max_positive || q > lim.max_negative) break;
      }
      stop(f + k);
      return;
    }
    const int* R = s.rows.data() + s.row_start[J];
    for (int u = s.update_start[J]; u < s.update_start[J + 1]; ++u) {
      const Structure::Update& up = s.updates[u];
      update_blocks(up, P, r, w, d.data() + f, U, F, [&](int c0, int nc, int len, const double* B) {
        if (up.target < serial_from) {
          scatter_block(s, up, R, r, panels.data(), c0, nc, len, B);
          return;
        }
        out.blocks.push_back({J, u, c0, nc, len, out.values.size()});
        out.values.insert(out.values.end(), B, B + static_cast<long>(len) * kBlock);
      });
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
  s.parent.assign(static_cast<size_t>(S), -1);
  s.work.assign(static_cast<size_t>(S), 0.0);
  for (int J = 0; J < S; ++J) {
    const int f = s.first[J], w = s.first[J + 1] - f;
    const int last = s.first[J + 1] - 1;
    for (int j = f; j <= last; ++j) s.rows.push_back(j);
    s.rows.insert(s.rows.end(), l_row.begin() + l_start[last], l_row.begin() + l_start[last + 1]);
    s.row_start[J + 1] = static_cast<int>(s.rows.size());
    const int r = s.row_start[J + 1] - s.row_start[J];
    s.panel_start[J + 1] = s.panel_start[J] + static_cast<long>(r) * w;
    for (int j = 0; j < w; ++j) s.work[J] += static_cast<double>(j) * (r - j);
    const int up = parent[s.first[J + 1] - 1];
    s.parent[J] = up < 0 ? -1 : super_of[up];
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
      for (int c = g; c < g1; ++c) s.work[J] += static_cast<double>(w) * (r - c);
      g = g1;
    }
    s.update_start[J + 1] = static_cast<int>(s.updates.size());
    s.multiply_adds += s.work[J];
  }
  return s;
}

bool factorize(const Structure& s, const Schedule* schedule, const double* values, std::vector<double>& panels,
               std::vector<double>& d, int max_positive, int max_negative, bool until_wrong_inertia, int& positive,
               int& negative, bool& complete) {
  positive = negative = 0;
  complete = false;
  panels.assign(static_cast<size_t>(s.values()), 0.0);
  d.resize(static_cast<size_t>(s.columns));
  for (size_t q = 0; q < s.entry_slot.size(); ++q) panels[s.entry_slot[q]] += values[q];
  std::vector<double> update, scaled;  // the work arrays of the calling thread
  // Supernodes [from, to) one after the other on the calling thread; false when it stops there.
  bool result = true;
  const auto serial = [&](int from, int to) {
    for (int J = from; J < to; ++J) {
      const int f = s.first[J], w = s.first[J + 1] - f;
      const int r = s.row_start[J + 1] - s.row_start[J];
      double* P = panels.data() + s.panel_start[J];
      bool stopped = false;
      int failed = -1;
      if (!factorize_panel(P, r, w, d.data() + f, max_positive, max_negative, until_wrong_inertia, positive, negative,
                           stopped, update, scaled, failed)) {
        result = false;
        return false;
      }
      if (stopped) return false;
      // Its updates to the supernodes its rows below belong to.
      const int* R = s.rows.data() + s.row_start[J];
      for (int u = s.update_start[J]; u < s.update_start[J + 1]; ++u)
        update_blocks(s.updates[u], P, r, w, d.data() + f, update, scaled, [&](int c0, int nc, int len, const double* B) {
          scatter_block(s, s.updates[u], R, r, panels.data(), c0, nc, len, B);
        });
    }
    return true;
  };
  int from = 0;  // the first supernode left to the calling thread after the tasks
  if (schedule && schedule->tasks.size() > 1) {
    if (!serial(0, schedule->tasks_from)) return result;
    // The tasks' supernodes, on a thread each. Every supernode of a task sends its updates to
    // supernodes of the same task (applied at once, in the order one thread applies them) or to
    // supernodes from serial_from on (kept, and applied below in the order of their sources): each
    // panel receives the same updates in the same order as on one thread.
    const size_t T = schedule->tasks.size();
    std::vector<TaskOutput> outputs(T);
    std::atomic<int> stop_bound{std::numeric_limits<int>::max()};
    const TaskLimits lim{positive, negative, max_positive, max_negative, until_wrong_inertia, &stop_bound};
    const int serial_from = schedule->serial_from;
    // A task that throws (out of memory) must not end the process from its thread, nor leave the
    // others running on this frame's data: every thread is joined, then the first error rethrown.
    std::vector<std::exception_ptr> errors(T);
    const auto run = [&](size_t t) {
      try {
        run_task(s, schedule->tasks[t], serial_from, lim, panels, d, outputs[t]);
      } catch (...) {
        errors[t] = std::current_exception();
      }
    };
    std::vector<std::thread> threads;
    for (size_t t = 1; t < T; ++t) {
      try {
        threads.emplace_back(run, t);
      } catch (const std::system_error&) {  // no thread to be had: the task runs here, after the others
        break;
      }
    }
    run(0);
    for (size_t t = threads.size() + 1; t < T; ++t) run(t);
    for (auto& th : threads) th.join();
    for (const auto& e : errors)
      if (e) std::rethrow_exception(e);
    // The pivots' signs in column order, stopping where one thread would have: at the first failed
    // pivot, or where the counts first exceed the limits. Every column before that was computed (a
    // task only skips columns past one where one thread would have stopped).
    const int begin = s.first[schedule->tasks_from], end = s.first[serial_from];
    int failed = end;
    for (const auto& o : outputs) failed = std::min(failed, o.failed_at);
    for (int k = begin; k < end; ++k) {
      if (k == failed) return false;
      (d[k] > 0 ? positive : negative)++;
      if (until_wrong_inertia && (positive > max_positive || negative > max_negative)) return true;
    }
    // The kept updates, by source supernode: each task's are in ascending order already.
    std::vector<size_t> next(T, 0);
    for (;;) {
      size_t pick = T;
      for (size_t t = 0; t < T; ++t)
        if (next[t] < outputs[t].blocks.size() &&
            (pick == T || outputs[t].blocks[next[t]].J < outputs[pick].blocks[next[pick]].J))
          pick = t;
      if (pick == T) break;
      const TaskOutput::Block& b = outputs[pick].blocks[next[pick]++];
      const int r = s.row_start[b.J + 1] - s.row_start[b.J];
      scatter_block(s, s.updates[b.update], s.rows.data() + s.row_start[b.J], r, panels.data(), b.c0, b.nc, b.len,
                    outputs[pick].values.data() + b.offset);
    }
    from = serial_from;
  }
  if (!serial(from, s.supernodes())) return result;
  complete = true;
  return true;
}

Schedule schedule(const Structure& s, int threads, int first_task_column) {
  Schedule out;
  const int S = s.supernodes();
  if (threads < 2 || S < 2) return out;
  int head = 0;  // the supernodes before first_task_column stay with the calling thread, first
  while (head < S && s.first[head] < first_task_column) ++head;
  std::vector<std::vector<int>> children(static_cast<size_t>(S));
  std::vector<double> subtree(s.work);  // each supernode's work and its descendants' from head on
  double total = 0, serial = 0;
  std::vector<int> roots;
  for (int J = 0; J < S; ++J) {
    total += s.work[J];
    if (J < head) {
      serial += s.work[J];
      continue;
    }
    if (s.parent[J] < 0) roots.push_back(J);
    else children[s.parent[J]].push_back(J), subtree[s.parent[J]] += subtree[J];
  }
  // Longest processing time first: the roots' subtrees by work, each to the least loaded thread.
  const auto assign = [&](std::vector<int> rs, std::vector<std::vector<int>>* to) {
    std::sort(rs.begin(), rs.end(), [&](int a, int b) { return subtree[a] > subtree[b] || (subtree[a] == subtree[b] && a < b); });
    std::vector<double> load(static_cast<size_t>(threads), 0.0);
    for (int J : rs) {
      const size_t t = static_cast<size_t>(std::min_element(load.begin(), load.end()) - load.begin());
      load[t] += subtree[J];
      if (to) (*to)[t].push_back(J);
    }
    return *std::max_element(load.begin(), load.end());
  };
  // serial_from moves down from the last supernode: each step makes the supernode just below it
  // serial (it is a root of what is left: parents come after children) and its children roots.
  double best = total;
  int best_from = S;
  constexpr size_t kMaxRoots = 256;
  for (int from = S; from > head && roots.size() <= kMaxRoots;) {
    const double cost = serial + assign(roots, nullptr);
    if (cost < best) best = cost, best_from = from;
    const int J = --from;
    roots.erase(std::find(roots.begin(), roots.end(), J));
    roots.insert(roots.end(), children[J].begin(), children[J].end());
    serial += s.work[J];
  }
  // Not worth the threads' start-up unless they take a tenth off.
  if (best_from == S || best > 0.9 * total) return out;
  std::vector<int> best_roots;
  for (int J = head; J < best_from; ++J)
    if (s.parent[J] < 0 || s.parent[J] >= best_from) best_roots.push_back(J);
  std::vector<std::vector<int>> by_thread(static_cast<size_t>(threads));
  assign(best_roots, &by_thread);
  for (const auto& rs : by_thread) {
    std::vector<int> task, stack(rs.begin(), rs.end());
    while (!stack.empty()) {
      const int J = stack.back();
      stack.pop_back();
      task.push_back(J);
      stack.insert(stack.end(), children[J].begin(), children[J].end());
    }
    std::sort(task.begin(), task.end());
    if (!task.empty()) out.tasks.push_back(std::move(task));
  }
  if (out.tasks.size() < 2) {
    out.tasks.clear();
    return out;
  }
  out.tasks_from = head;
  out.serial_from = best_from;
  return out;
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
