#pragma once
// A supernodal LDL^T without pivoting, for KktSystem's larger systems (docs/newton-profile.md,
// "A supernodal factorisation"). Columns of L with the same structure below them (a chain in the
// elimination tree whose counts fall by one), and runs of those that leave few explicit zeros, form
// a supernode, stored as one dense column-major panel: its rows (its own columns first, then the rows below) by its columns. Each supernode is
// factorised as a dense block, then subtracts its update from the panels of the supernodes its rows
// below belong to (right-looking), with the rows' positions in those panels found once, in the
// analysis. The elimination order is the caller's; the operations, and so the bits, are the same in
// every run and on every machine.
#include <vector>

namespace iss::supernodal {

// The symbolic part: a function of the pattern of the matrix and of its simplicial analysis.
struct Structure {
  int columns = 0;
  std::vector<int> first;        // supernodes + 1: the first column of each supernode
  std::vector<int> row_start;    // supernodes + 1: where each supernode's rows begin in `rows`
  std::vector<int> rows;         // each supernode's rows, sorted: its own columns, then those below
  std::vector<long> panel_start; // supernodes + 1: where each panel begins among the values
  std::vector<long> entry_slot;  // for each stored entry of the upper triangle, its slot in a panel
  // The update of supernode J to supernode T: J's rows [begin, end) (positions among J's rows) are
  // columns of T; rows from `begin` on go to T's rows at positions target_row[offset + 0, 1, ...].
  struct Update {
    int target, begin, end;
    long offset;
  };
  std::vector<int> update_start;  // supernodes + 1
  std::vector<Update> updates;
  std::vector<int> target_row;

  std::vector<int> parent;   // each supernode's parent in the elimination tree, -1 for a root
  std::vector<double> work;  // each supernode's multiply-adds: its panel's and its updates'

  int supernodes() const { return static_cast<int>(first.size()) - 1; }
  long values() const { return panel_start.back(); }
  // Multiply-adds of one factorisation (the dense updates and the panels' own elimination).
  double multiply_adds = 0;
};

// The supernodes of the N x N matrix whose upper triangle's pattern is (outer, inner) in compressed
// columns, from its elimination tree (parent) and L's pattern by columns (l_start, l_row: the rows
// of each column below the diagonal, sorted).
Structure analyse(int N, const int* outer, const int* inner, const std::vector<int>& parent,
                  const std::vector<int>& l_start, const std::vector<int>& l_row);

// How several threads share one factorisation: the supernodes before tasks_from run first on the
// calling thread; those from tasks_from to serial_from fall into tasks, each a set of whole subtrees
// of the elimination tree whose ancestors outside it all come from serial_from on, one thread to a
// task; the calling thread does the rest after them. Chosen by the supernodes' work alone (longest
// subtree first, to the least loaded thread), so a schedule is the same on every machine; the
// factorisation's result does not depend on it at all. first_task_column keeps the columns before it
// out of the tasks: KktSystem's constraint rows, whose pivots come first and are known negative, so
// that the counts each task starts from include them and a task can often tell on its own where an
// inertia search stops.
struct Schedule {
  int tasks_from = 0, serial_from = 0;
  std::vector<std::vector<int>> tasks;  // the supernodes of each task, ascending; empty: one thread
};
Schedule schedule(const Structure& s, int threads, int first_task_column);

// The numeric factorisation of the matrix with the given values (those of the upper triangle, in
// the pattern's order) into `panels` (structure.values() of them) and the pivots d (N). Returns
// false on a zero or non-finite pivot; counts the pivots' signs, and with until_wrong_inertia stops
// (returning true, with partial counts) once more than max_positive positive or max_negative
// negative pivots are counted. `complete` says whether every pivot was computed.
// With a schedule of several tasks it runs them on threads of their own; every panel still receives
// the same updates in the same order, so the pivots, L and what the function returns are the same
// bits as without.
bool factorize(const Structure& s, const Schedule* schedule, const double* values, std::vector<double>& panels,
               std::vector<double>& d, int max_positive, int max_negative, bool until_wrong_inertia, int& positive,
               int& negative, bool& complete);

// x <- (L D L^T)^{-1} x, in the elimination order's numbering.
void solve(const Structure& s, const std::vector<double>& panels, const std::vector<double>& d, double* x);

}  // namespace iss::supernodal
