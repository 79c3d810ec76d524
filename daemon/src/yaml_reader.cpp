#include "telemand/daemon/yaml_reader.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace telemand::daemon {

YAML::Node load_yaml_file(const std::string& path, std::size_t max_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open: " + std::strerror(errno));
  std::string text;
  text.resize(max_bytes + 1);
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  const auto got = static_cast<std::size_t>(in.gcount());
  if (got > max_bytes) {
    throw ConfigError(path + ": file is larger than the " + std::to_string(max_bytes) +
                      " byte limit; refusing to parse it");
  }
  text.resize(got);
  try {
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(path + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) +
                      ": YAML syntax error: " + e.msg);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ": YAML error: " + e.what());
  }
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string describe(const YAML::Node& node) {
  if (!node.IsDefined()) return "nothing (key missing)";
  switch (node.Type()) {
    case YAML::NodeType::Null:
      return "an empty value";
    case YAML::NodeType::Scalar:
      return "\"" + node.Scalar() + "\"";
    case YAML::NodeType::Sequence:
      return "a list of " + std::to_string(node.size()) + " entries";
    case YAML::NodeType::Map:
      return "a map";
    default:
      return "an undefined value";
  }
}

MapReader::MapReader(std::string file, YAML::Node node, std::string path)
    : file_(std::move(file)), node_(std::move(node)), path_(std::move(path)) {
  if (node_.IsDefined() && !node_.IsNull() && !node_.IsMap()) {
    const auto m = node_.Mark();
    throw ConfigError(file_ + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1) + ": " +
                      (path_.empty() ? std::string("top level") : path_) + ": expected a map of keys, found " +
                      describe(node_));
  }
}

YAML::Node MapReader::get(const std::string& key) const {
  if (!node_.IsDefined() || node_.IsNull()) return YAML::Node(YAML::NodeType::Undefined);
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    if (it->first.IsScalar() && it->first.Scalar() == key) return it->second;
  }
  return YAML::Node(YAML::NodeType::Undefined);
}

bool MapReader::has(const std::string& key) const { return get(key).IsDefined(); }

std::string MapReader::where(const std::string& key) const {
  YAML::Node n = get(key);
  YAML::Mark m = n.IsDefined() ? n.Mark() : node_.Mark();
  std::string loc = file_;
  if (m.line >= 0) loc += ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
  return loc + ": " + (path_.empty() ? key : path_ + "." + key);
}

void MapReader::fail(const std::string& key, const std::string& expected, const std::string& found) const {
  throw ConfigError(where(key) + ": expected " + expected + ", found " + found);
}

namespace {
bool parse_double(const std::string& s, double& out) {
  if (s.empty()) return false;
  const std::string lower = [&] {
    std::string l = s;
    std::transform(l.begin(), l.end(), l.begin(), ::tolower);
    return l;
  }();
  if (lower == ".nan" || lower == "nan" || lower == ".inf" || lower == "-.inf" || lower == "+.inf" ||
      lower == "inf" || lower == "-inf") {
    out = std::nan("");
    return true;  // reported as not finite by the caller
  }
  char* end = nullptr;
  errno = 0;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && errno == 0;
}

std::string range_text(double min, double max) {
  std::ostringstream o;
  if (min > -1e299 && max < 1e299) {
    o << " in [" << min << ", " << max << "]";
  } else if (min > -1e299) {
    o << " >= " << min;
  } else if (max < 1e299) {
    o << " <= " << max;
  }
  return o.str();
}
}  // namespace

double MapReader::number(const std::string& key, std::optional<double> fallback, double min, double max) {
  known_.push_back(key);
  YAML::Node n = get(key);
  const std::string expected = "a finite number" + range_text(min, max);
  if (!n.IsDefined()) {
    if (fallback) return *fallback;
    fail(key, expected, "nothing (required key missing)");
  }
  double v = 0.0;
  if (!n.IsScalar() || !parse_double(n.Scalar(), v)) fail(key, expected, describe(n));
  if (!std::isfinite(v) || v < min || v > max) fail(key, expected, describe(n));
  return v;
}

long MapReader::integer(const std::string& key, std::optional<long> fallback, long min, long max) {
  known_.push_back(key);
  YAML::Node n = get(key);
  const std::string expected = "an integer" + range_text(static_cast<double>(min), static_cast<double>(max));
  if (!n.IsDefined()) {
    if (fallback) return *fallback;
    fail(key, expected, "nothing (required key missing)");
  }
  if (!n.IsScalar()) fail(key, expected, describe(n));
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(n.Scalar().c_str(), &end, 10);
  if (n.Scalar().empty() || end != n.Scalar().c_str() + n.Scalar().size() || errno != 0 || v < min || v > max) {
    fail(key, expected, describe(n));
  }
  return v;
}

bool MapReader::boolean(const std::string& key, std::optional<bool> fallback) {
  known_.push_back(key);
  YAML::Node n = get(key);
  if (!n.IsDefined()) {
    if (fallback) return *fallback;
    fail(key, "true or false", "nothing (required key missing)");
  }
  if (n.IsScalar()) {
    const std::string& s = n.Scalar();
    if (s == "true" || s == "True" || s == "yes" || s == "on") return true;
    if (s == "false" || s == "False" || s == "no" || s == "off") return false;
  }
  fail(key, "true or false", describe(n));
}

std::string MapReader::string(const std::string& key, std::optional<std::string> fallback) {
  known_.push_back(key);
  YAML::Node n = get(key);
  if (!n.IsDefined()) {
    if (fallback) return *fallback;
    fail(key, "a string", "nothing (required key missing)");
  }
  if (!n.IsScalar()) fail(key, "a string", describe(n));
  return n.Scalar();
}

std::string MapReader::choice(const std::string& key, const std::vector<std::string>& choices,
                              std::optional<std::string> fallback) {
  const std::string v = string(key, fallback);
  if (std::find(choices.begin(), choices.end(), v) != choices.end()) return v;
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
  fail(key, "one of " + list, "\"" + v + "\"");
}

std::vector<double> MapReader::numbers(const std::string& key, std::size_t size,
                                       std::optional<std::vector<double>> fallback, double min, double max) {
  known_.push_back(key);
  YAML::Node n = get(key);
  const std::string expected = (size ? "a list of " + std::to_string(size) : std::string("a non-empty list of")) +
                               " finite numbers" + range_text(min, max);
  if (!n.IsDefined()) {
    if (fallback) return *fallback;
    fail(key, expected, "nothing (required key missing)");
  }
  if (!n.IsSequence() || (size && n.size() != size) || n.size() == 0) fail(key, expected, describe(n));
  std::vector<double> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    double v = 0.0;
    if (!n[i].IsScalar() || !parse_double(n[i].Scalar(), v) || !std::isfinite(v) || v < min || v > max) {
      const auto m = n[i].Mark();
      throw ConfigError(file_ + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1) + ": " +
                        (path_.empty() ? key : path_ + "." + key) + "[" + std::to_string(i) + "]: expected a finite number" +
                        range_text(min, max) + ", found " + describe(n[i]));
    }
    out.push_back(v);
  }
  return out;
}

std::vector<std::string> MapReader::strings(const std::string& key, std::optional<std::vector<std::string>> fallback) {
  known_.push_back(key);
  YAML::Node n = get(key);
  if (!n.IsDefined()) {
    if (fallback) return *fallback;
    fail(key, "a list of strings", "nothing (required key missing)");
  }
  if (!n.IsSequence()) fail(key, "a list of strings", describe(n));
  std::vector<std::string> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsScalar()) fail(key + "[" + std::to_string(i) + "]", "a string", describe(n[i]));
    out.push_back(n[i].Scalar());
  }
  return out;
}

MapReader MapReader::map(const std::string& key) {
  known_.push_back(key);
  return MapReader(file_, get(key), path_.empty() ? key : path_ + "." + key);
}

YAML::Node MapReader::raw(const std::string& key) {
  known_.push_back(key);
  return get(key);
}

std::vector<std::string> MapReader::keys() const {
  std::vector<std::string> out;
  if (!node_.IsDefined() || node_.IsNull()) return out;
  for (auto it = node_.begin(); it != node_.end(); ++it) out.push_back(it->first.as<std::string>(""));
  return out;
}

void MapReader::finish() const {
  if (!node_.IsDefined() || node_.IsNull()) return;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const std::string key = it->first.IsScalar() ? it->first.Scalar() : "";
    if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
    std::string best;
    std::size_t best_d = 1000;
    for (const auto& k : known_) {
      const std::size_t d = edit_distance(key, k);
      if (d < best_d) {
        best_d = d;
        best = k;
      }
    }
    const auto m = it->first.Mark();
    std::string msg = file_ + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1) + ": " +
                      (path_.empty() ? key : path_ + "." + key) + ": unknown key";
    if (!best.empty() && best_d <= std::max<std::size_t>(2, key.size() / 3)) msg += "; did you mean '" + best + "'?";
    if (best.empty() || best_d > 2) {
      std::string list;
      for (const auto& k : known_) list += (list.empty() ? "" : ", ") + k;
      msg += " (known keys here: " + list + ")";
    }
    throw ConfigError(msg);
  }
}

}  // namespace telemand::daemon
