#include "sparsity_slots.hpp"

#include <stdexcept>
#include <string>

namespace iss {

void assign_first_call_slots(const std::vector<SparsityEntry>& calls, int rows, int cols,
                             std::vector<SparsityEntry>& structure, std::vector<int>& slot_of_call) {
  const size_t m = calls.size();
  std::vector<int> start(static_cast<size_t>(rows) + 1, 0);
  for (const auto& e : calls) {
    if (e.col < 0) continue;
    if (e.row < 0 || e.row >= rows || e.col >= cols)
      throw std::logic_error("assign_first_call_slots: entry (" + std::to_string(e.row) + ", " +
                             std::to_string(e.col) + ") outside " + std::to_string(rows) + " x " + std::to_string(cols));
    ++start[static_cast<size_t>(e.row) + 1];
  }
  for (int r = 0; r < rows; ++r) start[r + 1] += start[r];
  // The calls of each row, in call order.
  std::vector<int> by_row(static_cast<size_t>(start[rows]));
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (size_t k = 0; k < m; ++k)
      if (calls[k].col >= 0) by_row[fill[calls[k].row]++] = static_cast<int>(k);
  }
  // first[k]: the first call with the same entry as call k.
  std::vector<int> first(m, -1), marker(static_cast<size_t>(cols), -1);
  for (int r = 0; r < rows; ++r) {
    for (int q = start[r]; q < start[r + 1]; ++q) {
      const int k = by_row[q];
      int& seen = marker[calls[k].col];
      if (seen < 0) seen = k;
      first[k] = seen;
    }
    for (int q = start[r]; q < start[r + 1]; ++q) marker[calls[by_row[q]].col] = -1;
  }
  slot_of_call.assign(m, -1);
  for (size_t k = 0; k < m; ++k) {
    if (first[k] < 0) continue;
    if (static_cast<size_t>(first[k]) == k) {
      slot_of_call[k] = static_cast<int>(structure.size());
      structure.push_back(calls[k]);
    } else {
      slot_of_call[k] = slot_of_call[first[k]];
    }
  }
}

}  // namespace iss
