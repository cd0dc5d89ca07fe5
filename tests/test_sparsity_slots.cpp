// The distinct entries of a structure pass (core/sparsity_slots.hpp), against a map that records
// each entry's first call: the order and the slots the edge-vector problem's values are added into.
#include <catch2/catch.hpp>

#include <map>
#include <random>
#include <stdexcept>
#include <utility>
#include <vector>

#include "../core/sparsity_slots.hpp"

using namespace iss;

namespace {

void first_call_slots_by_map(const std::vector<SparsityEntry>& calls, std::vector<SparsityEntry>& structure,
                             std::vector<int>& slots) {
  std::map<std::pair<int, int>, int> slot_of;
  for (const auto& e : calls) {
    if (e.col < 0) {
      slots.push_back(-1);
      continue;
    }
    auto [it, fresh] = slot_of.try_emplace({e.row, e.col}, static_cast<int>(structure.size()));
    if (fresh) structure.push_back(e);
    slots.push_back(it->second);
  }
}

}  // namespace

TEST_CASE("sparsity slots: distinct entries in the order of their first call, fixed columns get no slot",
          "[sparsity]") {
  const std::vector<SparsityEntry> calls{{2, 1}, {0, 0}, {2, 1}, {1, -1}, {0, 0}, {2, 0}, {1, 1}, {2, 1}};
  std::vector<SparsityEntry> structure;
  std::vector<int> slots;
  assign_first_call_slots(calls, 3, 2, structure, slots);
  REQUIRE(structure.size() == 4);
  CHECK((structure[0].row == 2 && structure[0].col == 1));
  CHECK((structure[1].row == 0 && structure[1].col == 0));
  CHECK((structure[2].row == 2 && structure[2].col == 0));
  CHECK((structure[3].row == 1 && structure[3].col == 1));
  CHECK(slots == std::vector<int>{0, 1, 0, -1, 1, 2, 3, 0});

  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const int rows = 1 + static_cast<int>(rng() % 30), cols = 1 + static_cast<int>(rng() % 30);
    std::vector<SparsityEntry> random_calls(rng() % 400);
    for (auto& e : random_calls)
      e = {static_cast<int>(rng() % rows), static_cast<int>(rng() % (cols + 3)) - 3};  // some fixed
    std::vector<SparsityEntry> got, want;
    std::vector<int> got_slots, want_slots;
    assign_first_call_slots(random_calls, rows, cols, got, got_slots);
    first_call_slots_by_map(random_calls, want, want_slots);
    REQUIRE(got.size() == want.size());
    for (size_t k = 0; k < got.size(); ++k) REQUIRE((got[k].row == want[k].row && got[k].col == want[k].col));
    REQUIRE(got_slots == want_slots);
  }
}

TEST_CASE("sparsity slots: an entry outside the structure's size is a logic error", "[sparsity]") {
  std::vector<SparsityEntry> structure;
  std::vector<int> slots;
  CHECK_THROWS_AS(assign_first_call_slots({{3, 0}}, 3, 2, structure, slots), std::logic_error);
  CHECK_THROWS_AS(assign_first_call_slots({{0, 2}}, 3, 2, structure, slots), std::logic_error);
}
