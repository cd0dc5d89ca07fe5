#pragma once
// The words that stand for the project's enums in files and on the command line (stage names,
// statuses, frames, overlap forms, solver exits). Each enum lists its words once, next to its
// definition, as a specialisation of EnumWords; to_string and parse_word below are the only
// conversions, so a writer and its reader cannot drift apart.
#include <array>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

namespace iss {

// Specialise with
//   static constexpr const char* what = "stage";                        // for messages
//   static constexpr std::array<std::pair<E, const char*>, N> words{...};  // every value, in order
template <class E>
struct EnumWords;

template <class E>
concept WordEnum = requires {
  EnumWords<E>::what;
  EnumWords<E>::words;
};

template <WordEnum E>
const char* to_string(E value) {
  for (const auto& [v, w] : EnumWords<E>::words)
    if (v == value) return w;
  return "?";  // unreachable for a value of the enum: every value has its word
}

template <WordEnum E>
std::optional<E> from_string(std::string_view word) {
  for (const auto& [v, w] : EnumWords<E>::words)
    if (word == w) return v;
  return std::nullopt;
}

// "a", "b" or "c": the accepted words, for messages.
template <WordEnum E>
std::string expected_words() {
  const auto& ws = EnumWords<E>::words;
  std::string out;
  for (size_t k = 0; k < ws.size(); ++k)
    out += std::string(k == 0 ? "" : k + 1 == ws.size() ? " or " : ", ") + "\"" + ws[k].second + "\"";
  return out;
}

// The word's value, or std::invalid_argument "unknown stage 'foo' (expected "elastica", "twisted" or
// "interlaced")"; callers put the file and field in front.
template <WordEnum E>
E parse_word(std::string_view word) {
  if (const auto v = from_string<E>(word)) return *v;
  throw std::invalid_argument("unknown " + std::string(EnumWords<E>::what) + " '" + std::string(word) +
                              "' (expected " + expected_words<E>() + ")");
}

}  // namespace iss
