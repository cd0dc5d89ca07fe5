#pragma once
// Shapes carried from one edge count to another, for warm starts and nested iteration
// (docs/accuracy.md): a strand's vertices and directors resampled at the rest arc lengths of another
// discretisation of the same strand.
#include <vector>

#include "iss/free_energy.hpp"

namespace iss {

// The strand resampled with `edges` edges: vertices at arc lengths i L / edges, directors at the edge
// midpoints, both by cubic Lagrange interpolation in the rest arc length of the given shape (the four
// nearest samples), directors then made perpendicular to their new edge and unit. With as many edges
// as the shape has it is returned unchanged. Throws std::invalid_argument for fewer than 3 edges on
// either side.
StrandGeometry resample_strand(const StrandGeometry& shape, int edges);

// Edge counts of nested iteration towards `edges`, coarsest first, ending with `edges`: halvings
// (rounded up) while they stay at or above `coarsest`. A single level when edges / 2 < coarsest.
std::vector<int> nested_levels(int edges, int coarsest);

}  // namespace iss
