#include "iss/stage_cache.hpp"

#include <bit>
#include <cstdio>
#include <stdexcept>

namespace iss {

namespace {

// The finaliser of SplitMix64: every input bit reaches every output bit.
std::uint64_t mix(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

}  // namespace

std::string StageDigest::hex() const {
  char buf[33];
  std::snprintf(buf, sizeof buf, "%016llx%016llx", static_cast<unsigned long long>(high),
                static_cast<unsigned long long>(low));
  return buf;
}

ContentHasher& ContentHasher::add(std::uint64_t v) {
  // Two lanes with different constants and rotations: a collision needs both to collide.
  a_ = mix(a_ ^ v) + 0x9e3779b97f4a7c15ull;
  b_ = std::rotl(b_ * 0x100000001b3ull ^ mix(v + 0x632be59bd9b4e019ull), 23);
  return *this;
}

ContentHasher& ContentHasher::add(double v) { return add(std::bit_cast<std::uint64_t>(v)); }

ContentHasher& ContentHasher::add(const std::string& s) {
  add(static_cast<std::uint64_t>(s.size()));
  for (unsigned char c : s) add(static_cast<std::uint64_t>(c));
  return *this;
}

ContentHasher& ContentHasher::add(std::span<const double> v) {
  add(static_cast<std::uint64_t>(v.size()));
  for (double x : v) add(x);
  return *this;
}

StageDigest ContentHasher::digest() const { return {mix(a_ ^ 0x5851f42d4c957f2dull), mix(b_ + a_)}; }

StageCache::StageCache(StageCacheOptions options) : options_(options) {
  if (!options_.IsValid()) throw std::invalid_argument("StageCache: max_entries must be positive");
}

template <class T>
const T* StageCache::find(Level<T>& level, const StageDigest& key) {
  const auto it = level.index.find(key);
  if (it == level.index.end()) return nullptr;
  level.entries.splice(level.entries.begin(), level.entries, it->second);
  return &it->second->second;
}

template <class T>
void StageCache::store(Level<T>& level, const StageDigest& key, T value, std::size_t max_entries) {
  if (const auto it = level.index.find(key); it != level.index.end()) {
    it->second->second = std::move(value);
    level.entries.splice(level.entries.begin(), level.entries, it->second);
    return;
  }
  level.entries.emplace_front(key, std::move(value));
  level.index[key] = level.entries.begin();
  while (level.entries.size() > max_entries) {
    level.index.erase(level.entries.back().first);
    level.entries.pop_back();
  }
}

const StageCache::StageEntry* StageCache::find_stage(const StageDigest& key) {
  const StageEntry* e = find(stages_, key);
  ++(e ? counts_.stage_hits : counts_.stage_misses);
  return e;
}

void StageCache::store_stage(const StageDigest& key, const StageResult& result, const std::string& origin) {
  store(stages_, key, StageEntry{result, origin}, options_.max_entries);
}

const SubproblemSolution* StageCache::find_subproblem(const StageDigest& key) {
  const SubproblemSolution* s = find(subproblems_, key);
  ++(s ? counts_.subproblem_hits : counts_.subproblem_misses);
  return s;
}

void StageCache::store_subproblem(const StageDigest& key, SubproblemSolution solution) {
  store(subproblems_, key, std::move(solution), options_.max_entries);
}

void StageCache::clear() {
  stages_ = {};
  subproblems_ = {};
  counts_ = {};
}

}  // namespace iss
