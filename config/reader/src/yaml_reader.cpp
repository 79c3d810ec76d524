#include "telemand/config/yaml_reader.hpp"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/parser.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <unordered_map>

namespace telemand::config {

std::string location(const std::string& file, const YAML::Mark& mark) {
  const int line = mark.line >= 0 ? mark.line + 1 : 1;
  const int column = mark.column >= 0 ? mark.column + 1 : 1;
  return file + ":" + std::to_string(line) + ":" + std::to_string(column);
}

std::string printable(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size() && i < 60; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c >= 0x7f || c == '"' || c == '\\') {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  if (s.size() > 60) out += "...";
  return out;
}

std::string one_line(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  auto escape = [&out](unsigned char c) {
    char buf[8];
    std::snprintf(buf, sizeof(buf), "\\x%02x", c);
    out += buf;
  };
  const std::size_t n = text.size();
  for (std::size_t i = 0; i < n;) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x80) {
      if (c < 0x20 || c == 0x7f) escape(c); else out += static_cast<char>(c);
      ++i;
      continue;
    }
    // A UTF-8 sequence: lead byte, length, the smallest code point of that length (no overlong
    // forms), no surrogates, nothing above U+10FFFF.
    std::size_t len = 0;
    std::uint32_t cp = 0;
    if (c >= 0xc2 && c <= 0xdf) { len = 2; cp = c & 0x1fu; }
    else if (c >= 0xe0 && c <= 0xef) { len = 3; cp = c & 0x0fu; }
    else if (c >= 0xf0 && c <= 0xf4) { len = 4; cp = c & 0x07u; }
    bool ok = len != 0 && i + len <= n;
    for (std::size_t k = 1; ok && k < len; ++k) {
      const auto cc = static_cast<unsigned char>(text[i + k]);
      ok = (cc & 0xc0u) == 0x80u;
      cp = (cp << 6) | (cc & 0x3fu);
    }
    if (ok) ok = !(len == 3 && cp < 0x800) && !(len == 4 && (cp < 0x10000 || cp > 0x10ffff)) &&
                 !(cp >= 0xd800 && cp <= 0xdfff);
    if (ok && cp >= 0x80 && cp <= 0x9f) {  // C1 controls (NEL, CSI, ...): both bytes escaped
      escape(c);
      escape(static_cast<unsigned char>(text[i + 1]));
      i += 2;
      continue;
    }
    if (!ok) {
      escape(c);
      ++i;
      continue;
    }
    out.append(text, i, len);
    i += len;
  }
  return out;
}

namespace {

// The pre-pass: yaml-cpp's event parser with a handler that tracks the key path, the nesting
// depth, the keys of every open map and the node count with aliases expanded, and throws at the
// first violation. yaml-cpp's parser recurses once per nesting level while it emits the events
// (0.7 stops itself near 500 levels with a bare "bad file"); the handler stops it at
// kMaxConfigDepth with a message that says what and where.
class PrePass : public YAML::EventHandler {
 public:
  PrePass(const std::string& file, std::size_t max_nodes) : file_(file), max_nodes_(max_nodes) {}

  std::string current_path() const {
    std::string p;
    for (const Frame& f : stack_) {
      if (f.is_map) {
        if (!f.key.empty()) p += (p.empty() ? "" : ".") + printable(f.key);
      } else {
        p += "[" + std::to_string(f.index) + "]";
      }
    }
    return p.empty() ? "(top level)" : p;
  }
  int documents() const { return documents_; }

  void OnDocumentStart(const YAML::Mark& mark) override {
    if (++documents_ > 1) {
      fail(mark, "(document)", "one YAML document", "a second document (---)");
    }
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t anchor) override { leaf(mark, anchor, "an empty key", ""); }
  // An alias counts as the node it names, expanded (its size was recorded when the anchored
  // node closed), and is a value like any other: the map expects a key after it, the list its
  // next entry.
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t anchor) override {
    const bool as_key = !stack_.empty() && stack_.back().is_map && stack_.back().expect_key;
    const auto it = anchor_sizes_.find(anchor);
    node(mark, it == anchor_sizes_.end() ? 1 : it->second, /*is_key_ok=*/false, "an alias", "");
    if (!as_key) after_value();
  }
  void OnScalar(const YAML::Mark& mark, const std::string&, YAML::anchor_t anchor, const std::string& value) override {
    leaf(mark, anchor, "", value);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t anchor,
                       YAML::EmitterStyle::value) override {
    open(mark, anchor, false);
  }
  void OnSequenceEnd() override { close(); }
  void OnMapStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t anchor, YAML::EmitterStyle::value) override {
    open(mark, anchor, true);
  }
  void OnMapEnd() override { close(); }

 private:
  struct Frame {
    bool is_map = false;
    bool expect_key = true;  // maps: the next node is a key
    std::string key;         // maps: the key whose value is being read
    std::size_t index = 0;   // sequences: entry being read
    std::size_t nodes = 1;   // nodes inside, aliases expanded
    YAML::anchor_t anchor = 0;
    std::unordered_map<std::string, int> seen;  // key -> line (1-based)
  };

  [[noreturn]] void fail(const YAML::Mark& mark, const std::string& key, const std::string& expected,
                         const std::string& found) const {
    throw ConfigError(location(file_, mark) + ": " + key + ": expected " + expected + ", found " + found);
  }

  void count(const YAML::Mark& mark, std::size_t n) {
    total_ += n;
    if (total_ > max_nodes_) {
      fail(mark, current_path(), "at most " + std::to_string(max_nodes_) + " nodes with aliases expanded",
           "more (refused before building the document)");
    }
  }

  // A node starts in the current frame: as a map key (must be a plain scalar, unique) or a value.
  void node(const YAML::Mark& mark, std::size_t n, bool is_key_ok, const char* what, const std::string& scalar) {
    count(mark, n);
    if (stack_.empty()) return;
    Frame& f = stack_.back();
    f.nodes += n;
    if (!f.is_map) {
      return;
    }
    if (f.expect_key) {
      const std::string parent = current_path();
      if (!is_key_ok || scalar.empty()) {
        fail(mark, parent == "(top level)" ? std::string("(key)") : parent + ".(key)", "a plain key name",
             std::string(*what ? what : "an empty key"));
      }
      const auto [it, inserted] = f.seen.emplace(scalar, mark.line + 1);
      if (!inserted) {
        f.key = scalar;
        fail(mark, current_path(), "each key once in a map",
             "it again (first at line " + std::to_string(it->second) + ")");
      }
      f.key = scalar;
      f.expect_key = false;
    }
  }
  void after_value() {
    if (stack_.empty()) return;
    Frame& f = stack_.back();
    if (f.is_map) {
      if (!f.expect_key) f.expect_key = true;
    } else {
      ++f.index;
    }
  }
  void leaf(const YAML::Mark& mark, YAML::anchor_t anchor, const char* what, const std::string& value) {
    const bool as_key = !stack_.empty() && stack_.back().is_map && stack_.back().expect_key;
    node(mark, 1, *what == '\0', what, value);
    if (anchor) anchor_sizes_[anchor] = 1;
    if (!as_key) after_value();
  }
  void open(const YAML::Mark& mark, YAML::anchor_t anchor, bool is_map) {
    if (!stack_.empty() && stack_.back().is_map && stack_.back().expect_key) {
      node(mark, 1, false, is_map ? "a map" : "a list", "");
    }
    count(mark, 1);
    if (static_cast<int>(stack_.size()) >= kMaxConfigDepth) {
      fail(mark, current_path(), "at most " + std::to_string(kMaxConfigDepth) + " levels of nested maps and lists",
           "deeper nesting (refused before building the document)");
    }
    Frame f;
    f.is_map = is_map;
    f.anchor = anchor;
    stack_.push_back(std::move(f));
  }
  void close() {
    const Frame f = std::move(stack_.back());
    stack_.pop_back();
    if (f.anchor) anchor_sizes_[f.anchor] = f.nodes;
    if (!stack_.empty()) {
      stack_.back().nodes += f.nodes;
      after_value();
    }
  }

  const std::string& file_;
  std::size_t max_nodes_;
  std::vector<Frame> stack_;
  std::unordered_map<YAML::anchor_t, std::size_t> anchor_sizes_;
  std::size_t total_ = 0;
  int documents_ = 0;
};

}  // namespace

namespace {

// The pre-pass, then YAML::Load; `documents` receives how many documents the text holds (0 or 1).
YAML::Node parse_checked(const std::string& text, const std::string& file, std::size_t max_bytes, int& documents) {
  if (text.size() > max_bytes) {
    throw ConfigError(file + ":1:1: (file): expected at most " + std::to_string(max_bytes) + " bytes, found " +
                      std::to_string(text.size()) + "; the file is larger than the " + std::to_string(max_bytes) +
                      " byte limit, refusing to parse it");
  }
  PrePass pre(file, kMaxConfigNodes);
  try {
    std::istringstream in(text);
    YAML::Parser parser(in);
    while (parser.HandleNextDocument(pre)) {
    }
  } catch (const YAML::ParserException& e) {
    throw YamlSyntaxError(location(file, e.mark) + ": " + pre.current_path() +
                              ": expected valid YAML, found a syntax error: " + e.msg,
                          e.mark, e.msg);
  } catch (const YAML::Exception& e) {
    throw ConfigError(location(file, e.mark) + ": " + pre.current_path() + ": YAML error: " + e.msg);
  }
  documents = pre.documents();
  if (documents == 0) return YAML::Node();
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(location(file, e.mark) + ": (top level): YAML error: " + e.msg);
  }
}

}  // namespace

YAML::Node load_yaml_text(const std::string& text, const std::string& file, std::size_t max_bytes) {
  int documents = 0;
  YAML::Node root = parse_checked(text, file, max_bytes, documents);
  if (documents == 0) {
    throw ConfigError(file + ":1:1: (top level): expected a map of configuration keys, found an empty document");
  }
  return root;
}

YAML::Node parse_yaml_text(const std::string& text, const std::string& file, std::size_t max_bytes) {
  int documents = 0;
  return parse_checked(text, file, max_bytes, documents);
}

namespace {

// The value of `key` in map `map` (undefined when absent), without yaml-cpp's operator[].
YAML::Node node_at_path_key(const YAML::Node& map, const std::string& key) {
  for (auto it = map.begin(); it != map.end(); ++it) {
    if (it->first.IsScalar() && it->first.Scalar() == key) return it->second;
  }
  return YAML::Node(YAML::NodeType::Undefined);
}

}  // namespace

YAML::Node node_at_path(const YAML::Node& root, const std::string& key_path) {
  YAML::Node n(root);
  std::size_t start = 0;
  while (start < key_path.size()) {
    const std::size_t dot = key_path.find('.', start);
    const std::string key = key_path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!n.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    bool found = false;
    for (auto it = n.begin(); it != n.end() && !found; ++it) {
      if (it->first.IsScalar() && it->first.Scalar() == key) {
        n.reset(it->second);  // reset(), not operator= (which would overwrite the node in the tree)
        found = true;
      }
    }
    if (!found) return YAML::Node(YAML::NodeType::Undefined);
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return n;
}

bool same_content(const YAML::Node& a, const YAML::Node& b) {
  const bool a_empty = !a.IsDefined() || a.IsNull(), b_empty = !b.IsDefined() || b.IsNull();
  if (a_empty || b_empty) return a_empty == b_empty;
  if (a.Type() != b.Type()) return false;
  switch (a.Type()) {
    case YAML::NodeType::Scalar:
      return a.Scalar() == b.Scalar();
    case YAML::NodeType::Sequence:
      if (a.size() != b.size()) return false;
      for (std::size_t i = 0; i < a.size(); ++i) {
        if (!same_content(a[i], b[i])) return false;
      }
      return true;
    case YAML::NodeType::Map:
      if (a.size() != b.size()) return false;
      for (auto it = a.begin(); it != a.end(); ++it) {
        if (!it->first.IsScalar()) return false;
        const YAML::Node other = node_at_path_key(b, it->first.Scalar());
        if (!other.IsDefined() || !same_content(it->second, other)) return false;
      }
      return true;
    default:
      return false;
  }
}

OptionsNode read_options_node(const char* source_text, const char* source_name, const char* key_path,
                              const char* options_text, const std::string& own_name) {
  OptionsNode own{parse_yaml_text(options_text != nullptr ? options_text : "", own_name), own_name, "", false};
  if (source_text == nullptr || source_name == nullptr || key_path == nullptr) return own;
  OptionsNode in_file{node_at_path(parse_yaml_text(source_text, source_name), key_path), source_name, key_path, true};
  return options_text == nullptr || same_content(in_file.node, own.node) ? in_file : own;
}

std::string read_config_file(const std::string& path, std::size_t max_bytes) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ConfigError(path + ": cannot open: is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open: " + std::strerror(errno));
  auto too_large = [&] {
    return ConfigError(path + ":1:1: (file): expected at most " + std::to_string(max_bytes) +
                       " bytes, found more; the file is larger than the " + std::to_string(max_bytes) +
                       " byte limit, refusing to parse it");
  };
  // The size as the file system reports it first (a cheap refusal), then at most max_bytes + 1
  // bytes are read whatever it says (a file growing meanwhile, or /proc-like files reporting 0).
  const auto reported = std::filesystem::file_size(path, ec);
  if (!ec && reported > max_bytes) throw too_large();
  std::string text;
  text.resize(std::min<std::size_t>(ec ? max_bytes : static_cast<std::size_t>(reported), max_bytes) + 1);
  std::size_t got = 0;
  while (in && got < text.size()) {
    in.read(text.data() + got, static_cast<std::streamsize>(text.size() - got));
    got += static_cast<std::size_t>(in.gcount());
    if (got == text.size() && got <= max_bytes) text.resize(std::min(text.size() * 2, max_bytes + 1));
  }
  if (in.bad()) throw ConfigError(path + ": cannot read: " + std::strerror(errno));
  if (got > max_bytes) throw too_large();
  text.resize(got);
  return text;
}

YAML::Node load_yaml_file(const std::string& path, std::size_t max_bytes) {
  return load_yaml_text(read_config_file(path, max_bytes), path, max_bytes);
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
      return (node.Tag() == "!" ? "the quoted string \"" : "\"") + printable(node.Scalar()) + "\"";
    case YAML::NodeType::Sequence:
      return "a list of " + std::to_string(node.size()) + " entries";
    case YAML::NodeType::Map:
      return "a map";
    default:
      return "an undefined value";
  }
}

MapReader::MapReader(std::string file, YAML::Node node, std::string path, KeyTable* table)
    : file_(std::move(file)), node_(std::move(node)), path_(std::move(path)), table_(table) {
  if (node_.IsDefined()) mark_ = node_.Mark();
  if (node_.IsDefined() && !node_.IsNull() && !node_.IsMap()) {
    throw ConfigError(location(file_, mark_) + ": " + (path_.empty() ? std::string("(top level)") : path_) +
                      ": expected a map of keys, found " + describe(node_));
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

std::string MapReader::location_of(const std::string& key) const {
  if (node_.IsDefined() && node_.IsMap()) {
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      if (!it->first.IsScalar() || it->first.Scalar() != key) continue;
      // An empty value has no position of its own (yaml-cpp marks where the next token starts):
      // cite its key.
      return location(file_, it->second.IsNull() ? it->first.Mark() : it->second.Mark());
    }
  }
  return location(file_, mark_);
}

std::string MapReader::where(const std::string& key) const { return location_of(key) + ": " + key_path(printable(key)); }

void MapReader::fail(const std::string& key, const std::string& expected, const std::string& found) const {
  throw ConfigError(where(key) + ": expected " + expected + ", found " + found);
}

void MapReader::record(const std::string& key, std::string value) {
  if (table_) (*table_)[key_path(key)] = KeyInfo{std::move(value), location_of(key), has(key)};
}

namespace {

// Plain decimal numbers only: digits, sign, point, exponent. YAML's .nan/.inf (which yaml-cpp
// would convert) and hex are refused, so the message quotes what the file says.
bool parse_double(const std::string& s, double& out) {
  if (s.empty() || s.find_first_not_of("0123456789+-.eE") != std::string::npos) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && errno == 0;
}

bool quoted(const YAML::Node& n) { return n.Tag() == "!"; }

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

std::string canonical(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

std::string canonical(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + canonical(v[i]);
  return s + "]";
}

}  // namespace

double MapReader::number(const std::string& key, std::optional<double> fallback, double min, double max,
                         const std::string& note) {
  known_.push_back(key);
  YAML::Node n = get(key);
  const std::string expected = "a finite number" + range_text(min, max) + (note.empty() ? "" : " (" + note + ")");
  double v = 0.0;
  if (!n.IsDefined()) {
    if (!fallback) fail(key, expected, "nothing (required key missing)");
    v = *fallback;
  } else {
    if (!n.IsScalar() || quoted(n) || !parse_double(n.Scalar(), v)) fail(key, expected, describe(n));
    if (!std::isfinite(v) || v < min || v > max) fail(key, expected, describe(n));
  }
  record(key, canonical(v));
  return v;
}

long MapReader::integer(const std::string& key, std::optional<long> fallback, long min, long max) {
  known_.push_back(key);
  YAML::Node n = get(key);
  // The default bounds (+-2^62) mean "no bound" in the message.
  const std::string expected = "an integer" + range_text(min <= -(1L << 62) ? -1e300 : static_cast<double>(min),
                                                         max >= (1L << 62) ? 1e300 : static_cast<double>(max));
  long v = 0;
  if (!n.IsDefined()) {
    if (!fallback) fail(key, expected, "nothing (required key missing)");
    v = *fallback;
  } else {
    if (!n.IsScalar() || quoted(n)) fail(key, expected, describe(n));
    const std::string& s = n.Scalar();
    char* end = nullptr;
    errno = 0;
    v = std::strtol(s.c_str(), &end, 10);
    if (s.empty() || s.find_first_not_of("0123456789+-") != std::string::npos || end != s.c_str() + s.size() ||
        errno != 0 || v < min || v > max) {
      fail(key, expected, describe(n));
    }
  }
  record(key, std::to_string(v));
  return v;
}

bool MapReader::boolean(const std::string& key, std::optional<bool> fallback) {
  known_.push_back(key);
  YAML::Node n = get(key);
  bool v = false;
  if (!n.IsDefined()) {
    if (!fallback) fail(key, "true or false", "nothing (required key missing)");
    v = *fallback;
  } else {
    const std::string s = n.IsScalar() && !quoted(n) ? n.Scalar() : std::string();
    if (s == "true" || s == "True" || s == "yes" || s == "on") {
      v = true;
    } else if (s == "false" || s == "False" || s == "no" || s == "off") {
      v = false;
    } else {
      fail(key, "true or false", describe(n));
    }
  }
  record(key, v ? "true" : "false");
  return v;
}

std::string MapReader::string(const std::string& key, std::optional<std::string> fallback) {
  known_.push_back(key);
  YAML::Node n = get(key);
  std::string v;
  if (!n.IsDefined()) {
    if (!fallback) fail(key, "a string", "nothing (required key missing)");
    v = *fallback;
  } else {
    if (!n.IsScalar()) fail(key, "a string", describe(n));
    v = n.Scalar();
  }
  record(key, "\"" + v + "\"");
  return v;
}

std::string MapReader::choice(const std::string& key, const std::vector<std::string>& choices,
                              std::optional<std::string> fallback) {
  const std::string v = string(key, fallback);
  if (std::find(choices.begin(), choices.end(), v) != choices.end()) return v;
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
  fail(key, "one of " + list, "\"" + printable(v) + "\"");
}

std::vector<double> MapReader::numbers(const std::string& key, std::size_t size,
                                       std::optional<std::vector<double>> fallback, double min, double max,
                                       const std::string& note) {
  known_.push_back(key);
  YAML::Node n = get(key);
  const std::string suffix = note.empty() ? std::string() : " (" + note + ")";
  const std::string expected = (size ? "a list of " + std::to_string(size) : std::string("a non-empty list of")) +
                               " finite numbers" + range_text(min, max) + suffix;
  std::vector<double> out;
  if (!n.IsDefined()) {
    if (!fallback) fail(key, expected, "nothing (required key missing)");
    out = *fallback;
  } else {
    if (!n.IsSequence() || (size && n.size() != size) || n.size() == 0) fail(key, expected, describe(n));
    for (std::size_t i = 0; i < n.size(); ++i) {
      double v = 0.0;
      const YAML::Node e = n[i];
      if (!e.IsScalar() || quoted(e) || !parse_double(e.Scalar(), v) || !std::isfinite(v) || v < min || v > max) {
        throw ConfigError(location(file_, e.Mark()) + ": " + key_path(key) + "[" + std::to_string(i) +
                          "]: expected a finite number" + range_text(min, max) + suffix + ", found " + describe(e));
      }
      out.push_back(v);
    }
  }
  record(key, canonical(out));
  return out;
}

std::vector<std::string> MapReader::strings(const std::string& key, std::optional<std::vector<std::string>> fallback) {
  known_.push_back(key);
  YAML::Node n = get(key);
  std::vector<std::string> out;
  if (!n.IsDefined()) {
    if (!fallback) fail(key, "a list of strings", "nothing (required key missing)");
    out = *fallback;
  } else {
    if (!n.IsSequence()) fail(key, "a list of strings", describe(n));
    for (std::size_t i = 0; i < n.size(); ++i) {
      const YAML::Node e = n[i];
      if (!e.IsScalar()) {
        throw ConfigError(location(file_, e.Mark()) + ": " + key_path(key) + "[" + std::to_string(i) +
                          "]: expected a string, found " + describe(e));
      }
      out.push_back(e.Scalar());
    }
  }
  std::string text = "[";
  for (const auto& s : out) text += (text.size() > 1 ? ", \"" : "\"") + s + "\"";
  record(key, text + "]");
  return out;
}

MapReader MapReader::map(const std::string& key) {
  known_.push_back(key);
  MapReader sub(file_, get(key), key_path(key), table_);
  if (!sub.node_.IsDefined()) sub.mark_ = mark_;
  return sub;
}

std::vector<MapReader> MapReader::maps(const std::string& key, std::size_t min_entries) {
  known_.push_back(key);
  const YAML::Node n = get(key);
  const std::string expected = min_entries > 1    ? "a list of at least " + std::to_string(min_entries) + " maps"
                               : min_entries == 1 ? std::string("a non-empty list of maps")
                                                  : std::string("a list of maps");
  std::vector<MapReader> out;
  if (!n.IsDefined()) {
    if (min_entries > 0) fail(key, expected, "nothing (required key missing)");
    return out;
  }
  if (!n.IsSequence() || n.size() < min_entries) fail(key, expected, describe(n));
  for (std::size_t i = 0; i < n.size(); ++i) {
    const YAML::Node e = n[i];
    const std::string path = key_path(printable(key)) + "[" + std::to_string(i) + "]";
    if (!e.IsMap()) {
      throw ConfigError(location(file_, e.Mark()) + ": " + path + ": expected a map of keys, found " + describe(e));
    }
    out.emplace_back(file_, e, path, table_);
  }
  return out;
}

std::string MapReader::found(const std::string& key) const {
  const YAML::Node n = get(key);
  return n.IsDefined() ? describe(n) : std::string("nothing (required key missing)");
}

YAML::Node MapReader::raw(const std::string& key) {
  known_.push_back(key);
  YAML::Node n = get(key);
  if (table_) {
    std::string text;
    if (n.IsDefined()) {
      YAML::Emitter e;
      e << YAML::Flow << n;
      text = e.c_str();
    }
    record(key, text);
  }
  return n;
}

std::vector<std::string> MapReader::keys() const {
  std::vector<std::string> out;
  if (!node_.IsDefined() || node_.IsNull()) return out;
  for (auto it = node_.begin(); it != node_.end(); ++it) out.push_back(it->first.IsScalar() ? it->first.Scalar() : "");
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
    std::string msg = location(file_, it->first.Mark()) + ": " + key_path(printable(key)) + ": unknown key";
    if (!best.empty() && best_d <= std::max<std::size_t>(2, key.size() / 3)) msg += "; did you mean '" + best + "'?";
    if (best.empty() || best_d > 2) {
      std::set<std::string> unique(known_.begin(), known_.end());
      std::string list;
      for (const auto& k : unique) list += (list.empty() ? "" : ", ") + k;
      msg += " (expected one of: " + (list.empty() ? std::string("no keys here") : list) + ")";
    }
    throw ConfigError(msg);
  }
}

}  // namespace telemand::config
