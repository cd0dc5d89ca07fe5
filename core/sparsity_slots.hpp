#pragma once
// Distinct entries of a sparse structure from the calls of a pass that writes them.
//
// A pass over stencils and constraints writes each derivative entry once per call; a value pass
// then adds every call's value into its entry's slot. The slots are the distinct (row, col) in the
// order of their first call, so the structure does not depend on how it is computed (a hash table
// gave the same order). Bucketed by row, with a marker per column: linear in the number of calls.

#include "iss/problem.hpp"

#include <vector>

namespace iss {

// calls[k] = (row, col) of call k, or a negative col for a call into a fixed variable (slot -1).
// Rows lie in [0, rows), cols in [0, cols). Appends the distinct entries to `structure` and gives
// each call its slot in slot_of_call.
void assign_first_call_slots(const std::vector<SparsityEntry>& calls, int rows, int cols,
                             std::vector<SparsityEntry>& structure, std::vector<int>& slot_of_call);

}  // namespace iss
