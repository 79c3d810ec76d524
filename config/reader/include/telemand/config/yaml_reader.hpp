// The strict YAML reader of every input file: the daemon configuration (daemon/src/config*.cpp),
// scenarios (scenario_file.hpp) and the backends' options. Every error names file, line, column
// and key, says what was expected and what was found; unknown keys are errors that suggest the
// nearest known key. A document is read as its expanded form reads (anchors and aliases, block
// and flow style); alias bombs, deep nesting, duplicate or non-scalar keys, a second document and
// oversize input are refused before any node is built. Setup code only (allocates, throws).
#pragma once

#include <yaml-cpp/yaml.h>

#include <array>
#include <cstddef>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace telemand::config {

/// Escapes what would break a one-line message: control characters (C0 including CR and LF, DEL,
/// and the C1 code points U+0080..U+009F) and bytes that are not valid UTF-8 become \xNN per
/// byte; other valid UTF-8 (a path with non-ASCII names) stays.
std::string one_line(const std::string& text);

/// Every configuration error. Its message is always one line of valid UTF-8, whatever bytes the
/// file held (keys and values come from the input): the constructor applies one_line().
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(const std::string& what) : std::runtime_error(one_line(what)) {}
};

/// A YAML syntax error (the text is not YAML at all), with its position and yaml-cpp's own
/// words, for readers that word it themselves. what(): "file:line:col: key: expected valid
/// YAML, found a syntax error: detail".
class YamlSyntaxError : public ConfigError {
 public:
  YamlSyntaxError(const std::string& what, const YAML::Mark& mark, std::string detail)
      : ConfigError(what), mark_(mark), detail_(std::move(detail)) {}
  const YAML::Mark& mark() const noexcept { return mark_; }
  const std::string& detail() const noexcept { return detail_; }

 private:
  YAML::Mark mark_;
  std::string detail_;
};

/// A scalar or key from the input as messages quote it: at most 60 characters, control,
/// non-ASCII, '"' and '\\' bytes as \xNN.
std::string printable(const std::string& s);

inline constexpr std::size_t kMaxConfigBytes = 1 << 20;
/// Maps and lists nested deeper than this are refused before YAML::Load (the shipped file uses 4).
inline constexpr int kMaxConfigDepth = 32;
/// Nodes of the document counted with every alias expanded (guards against "billion laughs").
inline constexpr std::size_t kMaxConfigNodes = 1 << 20;

/// Reads a file into memory, refusing more than max_bytes before any parsing, then
/// load_yaml_text(). Throws ConfigError.
YAML::Node load_yaml_file(const std::string& path, std::size_t max_bytes = kMaxConfigBytes);
/// The reading part of load_yaml_file(): the file's text, refused when larger than max_bytes
/// (read stops at max_bytes + 1 bytes) or not a regular file. Throws ConfigError.
std::string read_config_file(const std::string& path, std::size_t max_bytes = kMaxConfigBytes);

/// Parses one YAML document held in memory; `file` names it in errors. Refuses, before YAML::Load
/// builds any node, input over max_bytes and (in an event-only pre-pass of yaml-cpp's parser that
/// stops at the first offending event, so its recursion stays shallow) nesting deeper than
/// kMaxConfigDepth, more than kMaxConfigNodes nodes with aliases expanded, duplicate keys, keys
/// that are not plain scalars and a second document. Syntax errors name the key being read.
/// Throws ConfigError "file:line:col: key: ...".
YAML::Node load_yaml_text(const std::string& text, const std::string& file, std::size_t max_bytes = kMaxConfigBytes);
/// load_yaml_text() for inputs where an empty text means "all defaults": a text without a
/// document (empty, only comments) gives a null node instead of an error. Syntax errors throw
/// YamlSyntaxError.
YAML::Node parse_yaml_text(const std::string& text, const std::string& file, std::size_t max_bytes = kMaxConfigBytes);

/// The node at a dotted key path of maps ("backend.options"; "" is `root`); an undefined node
/// when a key on the way is missing or not a map.
YAML::Node node_at_path(const YAML::Node& root, const std::string& key_path);

/// Whether two nodes hold the same content: the same scalars (tags and quoting aside), lists
/// entry by entry, maps key by key in any order; undefined and null count as empty.
bool same_content(const YAML::Node& a, const YAML::Node& b);

/// The options a backend reads, and where they are for its messages.
struct OptionsNode {
  YAML::Node node;         // null or undefined: no options
  std::string file;        // "file" of its messages
  std::string path;        // key path of `node` ("" for options of their own)
  bool in_source = false;  // read from the source text (else from the options' own text)
};

/// The options of a backend (backend ABI 1.2, backend_abi.h): the node at `key_path` of
/// `source_text` (the configuration file), cited as `source_name` with the full key path, when
/// all three are given and that node holds the same content as `options_text` (the host's
/// options as YAML text); else `options_text` itself, cited as `own_name` (a host before 1.2, or
/// options changed after the file was read: the text is what the host runs). Null pointers mean
/// "not given". Throws ConfigError.
OptionsNode read_options_node(const char* source_text, const char* source_name, const char* key_path,
                              const char* options_text, const std::string& own_name);

/// Levenshtein distance, for "did you mean" suggestions.
std::size_t edit_distance(const std::string& a, const std::string& b);

/// "file:line:col" of a node (line and column 1-based; a null mark gives "file:1:1").
std::string location(const std::string& file, const YAML::Mark& mark);

/// Every key a MapReader read, by dotted path ("avatar.stiffness", "arms.avatar_left.q_null"):
/// its effective value as canonical text (defaults included, numbers with 17 digits) and where it
/// is in the file (the enclosing map's position for a default). Hot reload diffs two of these.
struct KeyInfo {
  std::string value;
  std::string where;     // "file:line:col"
  bool in_file = false;  // the file gives the key (false: the default applies)
};
using KeyTable = std::map<std::string, KeyInfo>;

/// A view of one YAML map with its dotted key path. Reading a key marks it as known;
/// finish() throws for every key present in the file but never read or allowed.
class MapReader {
 public:
  /// table: optional, receives every key read (sub-readers share it).
  MapReader(std::string file, YAML::Node node, std::string path, KeyTable* table = nullptr);

  bool has(const std::string& key) const;
  /// A plain decimal number within [min, max]; `note` follows the expected range in messages
  /// ("a finite number in [-2, 2] (the scenario workspace)").
  double number(const std::string& key, std::optional<double> fallback = std::nullopt, double min = -1e300,
                double max = 1e300, const std::string& note = "");
  long integer(const std::string& key, std::optional<long> fallback = std::nullopt, long min = -(1L << 62),
               long max = 1L << 62);
  bool boolean(const std::string& key, std::optional<bool> fallback = std::nullopt);
  std::string string(const std::string& key, std::optional<std::string> fallback = std::nullopt);
  std::string choice(const std::string& key, const std::vector<std::string>& choices,
                     std::optional<std::string> fallback = std::nullopt);
  /// A sequence of numbers of exactly `size` entries (size 0: any length >= 1); an entry out of
  /// [min, max] is cited as "key[i]"; `note` as for number().
  std::vector<double> numbers(const std::string& key, std::size_t size,
                              std::optional<std::vector<double>> fallback = std::nullopt, double min = -1e300,
                              double max = 1e300, const std::string& note = "");
  std::vector<std::string> strings(const std::string& key, std::optional<std::vector<std::string>> fallback);
  /// Sub-map (must be a map when present; an absent key gives an empty map).
  MapReader map(const std::string& key);
  /// A list of maps, one reader per entry with the key path "key[i]" (each entry must be a map;
  /// finish() each). An absent key gives no entries unless min_entries > 0, which makes the key
  /// required and refuses shorter lists.
  std::vector<MapReader> maps(const std::string& key, std::size_t min_entries = 0);
  /// The raw node (marks the key known without checking its content).
  YAML::Node raw(const std::string& key);
  /// Keys of this map in file order.
  std::vector<std::string> keys() const;
  void allow(const std::string& key) { known_.push_back(key); }
  void finish() const;

  [[noreturn]] void fail(const std::string& key, const std::string& expected, const std::string& found) const;
  /// What the key holds, as "found ..." words it (describe(); "nothing (required key missing)"
  /// when absent), for checks a caller makes after reading (fail(key, expected, found(key))).
  std::string found(const std::string& key) const;
  std::string where(const std::string& key) const;  // "file:line:col: path.key"
  /// "file:line:col" of the key's value (of this map when the key is absent).
  std::string location_of(const std::string& key) const;
  /// Dotted path of a key of this map.
  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }

 private:
  YAML::Node get(const std::string& key) const;
  void record(const std::string& key, std::string value);
  std::string file_;
  YAML::Node node_;
  std::string path_;
  YAML::Mark mark_;  // of this map, or of the parent map when this one is absent
  KeyTable* table_ = nullptr;
  std::vector<std::string> known_;
};

/// Describes a node's content for "found ..." messages: `"abc"`, `a list of 3 entries`, ...
/// Long or non-printable scalars are shortened and escaped.
std::string describe(const YAML::Node& node);

}  // namespace telemand::config
