#pragma once
// Reads a back-end's own options from SolverOptions::extra (strings by name) into typed fields, the
// way each back-end's options struct (`FromSolverOptions`) fills itself: every key must be one the
// back-end reads, every value must parse and lie in its documented range, or the back-end refuses
// to run with a message naming the option. A misspelt option silently ignored would make a study
// compare a configuration nobody asked for.
#include <initializer_list>
#include <map>
#include <set>
#include <string>
#include <utility>

namespace iss {

class OptionReader {
 public:
  // `backend` names the back-end in messages ("nlopt-slsqp: option 'ftol' is unknown ...").
  OptionReader(const std::map<std::string, std::string>& extra, std::string backend);

  // Each reads `key` if present, leaving `out` at its default otherwise. Numbers must be finite and
  // in [lo, hi]; integers likewise; flags are 0/1/true/false; choices one of the listed names.
  void number(const std::string& key, double& out, double lo, double hi);
  void integer(const std::string& key, int& out, int lo, int hi);
  void flag(const std::string& key, bool& out);
  template <class E>
  void choice(const std::string& key, E& out, std::initializer_list<std::pair<const char*, E>> names) {
    const std::string* v = take(key);
    if (!v) return;
    std::string known;
    for (const auto& [name, value] : names) {
      if (*v == name) {
        out = value;
        return;
      }
      known += (known.empty() ? "" : ", ") + std::string(name);
    }
    error(key, "'" + *v + "' is not one of " + known);
  }
  // A key this back-end passes on unread (e.g. to a library that checks it itself).
  bool has(const std::string& key) const { return extra_.count(key) > 0; }
  bool has_been_read(const std::string& key) const { return read_.count(key) > 0; }
  void mark_read(const std::string& key) { read_.insert(key); }

  // Every problem found: malformed values, then keys nobody read. Empty when all is well.
  std::string errors() const;

 private:
  const std::string* take(const std::string& key);
  void error(const std::string& key, const std::string& why);
  const std::map<std::string, std::string>& extra_;
  std::string backend_;
  std::set<std::string> read_;
  std::string errors_;
};

}  // namespace iss
