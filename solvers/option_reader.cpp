#include "iss/solvers/option_reader.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

namespace iss {

OptionReader::OptionReader(const std::map<std::string, std::string>& extra, std::string backend)
    : extra_(extra), backend_(std::move(backend)) {}

const std::string* OptionReader::take(const std::string& key) {
  read_.insert(key);
  const auto it = extra_.find(key);
  return it == extra_.end() ? nullptr : &it->second;
}

void OptionReader::error(const std::string& key, const std::string& why) {
  errors_ += (errors_.empty() ? "" : "; ") + backend_ + ": option '" + key + "' " + why;
}

namespace {
std::string range_text(double lo, double hi) {
  std::ostringstream o;
  o << "[" << lo << ", " << hi << "]";
  return o.str();
}
}  // namespace

void OptionReader::number(const std::string& key, double& out, double lo, double hi) {
  const std::string* v = take(key);
  if (!v) return;
  errno = 0;
  char* end = nullptr;
  const double d = v->empty() ? NAN : std::strtod(v->c_str(), &end);
  if (v->empty() || errno != 0 || end != v->c_str() + v->size() || !std::isfinite(d))
    return error(key, "takes a finite number, not '" + *v + "'");
  if (d < lo || d > hi) return error(key, "= " + *v + " is outside " + range_text(lo, hi));
  out = d;
}

void OptionReader::integer(const std::string& key, int& out, int lo, int hi) {
  const std::string* v = take(key);
  if (!v) return;
  errno = 0;
  char* end = nullptr;
  const long d = v->empty() ? 0 : std::strtol(v->c_str(), &end, 10);
  if (v->empty() || errno != 0 || end != v->c_str() + v->size())
    return error(key, "takes an integer, not '" + *v + "'");
  if (d < lo || d > hi) return error(key, "= " + *v + " is outside " + range_text(lo, hi));
  out = static_cast<int>(d);
}

void OptionReader::flag(const std::string& key, bool& out) {
  const std::string* v = take(key);
  if (!v) return;
  if (*v == "1" || *v == "true") out = true;
  else if (*v == "0" || *v == "false") out = false;
  else error(key, "takes 0, 1, true or false, not '" + *v + "'");
}

std::string OptionReader::errors() const {
  std::string out = errors_;
  std::string unknown;
  for (const auto& [key, value] : extra_)
    if (!read_.count(key)) unknown += (unknown.empty() ? "'" : ", '") + key + "'";
  if (!unknown.empty()) {
    std::string known;
    for (const auto& k : read_) known += (known.empty() ? "" : ", ") + k;
    out += (out.empty() ? "" : "; ") + backend_ + ": unknown option(s) " + unknown + " (it reads: " + known + ")";
  }
  return out;
}

}  // namespace iss
