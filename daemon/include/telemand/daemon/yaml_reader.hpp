// Strict YAML reading for configuration: every error names file, line, column and key, says what
// was expected and what was found; unknown keys are errors that suggest the nearest known key.
#pragma once

#include <yaml-cpp/yaml.h>

#include <array>
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace telemand::daemon {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr std::size_t kMaxConfigBytes = 1 << 20;

/// Reads a file into memory, refusing more than max_bytes before any parsing, and parses it with
/// YAML::Load (never LoadAll). Throws ConfigError "file: ..." on I/O, size or syntax errors.
YAML::Node load_yaml_file(const std::string& path, std::size_t max_bytes = kMaxConfigBytes);

/// Levenshtein distance, for "did you mean" suggestions.
std::size_t edit_distance(const std::string& a, const std::string& b);

/// A view of one YAML map with its dotted key path. Reading a key marks it as known;
/// finish() throws for every key present in the file but never read or allowed.
class MapReader {
 public:
  MapReader(std::string file, YAML::Node node, std::string path);

  bool has(const std::string& key) const;
  double number(const std::string& key, std::optional<double> fallback = std::nullopt, double min = -1e300,
                double max = 1e300);
  long integer(const std::string& key, std::optional<long> fallback = std::nullopt, long min = -(1L << 62),
               long max = 1L << 62);
  bool boolean(const std::string& key, std::optional<bool> fallback = std::nullopt);
  std::string string(const std::string& key, std::optional<std::string> fallback = std::nullopt);
  std::string choice(const std::string& key, const std::vector<std::string>& choices,
                     std::optional<std::string> fallback = std::nullopt);
  /// A sequence of numbers of exactly `size` entries (size 0: any length >= 1).
  std::vector<double> numbers(const std::string& key, std::size_t size,
                              std::optional<std::vector<double>> fallback = std::nullopt, double min = -1e300,
                              double max = 1e300);
  std::vector<std::string> strings(const std::string& key, std::optional<std::vector<std::string>> fallback);
  /// Sub-map (must be a map when present; an absent key gives an empty map).
  MapReader map(const std::string& key);
  /// The raw node (marks the key known without checking its content).
  YAML::Node raw(const std::string& key);
  /// Keys of this map in file order.
  std::vector<std::string> keys() const;
  void allow(const std::string& key) { known_.push_back(key); }
  void finish() const;

  [[noreturn]] void fail(const std::string& key, const std::string& expected, const std::string& found) const;
  std::string where(const std::string& key) const;  // "file:line:col: path.key"
  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }

 private:
  YAML::Node get(const std::string& key) const;
  std::string file_;
  YAML::Node node_;
  std::string path_;
  std::vector<std::string> known_;
};

/// Describes a node's content for "found ..." messages: `a string "abc"`, `a sequence of 3`, ...
std::string describe(const YAML::Node& node);

}  // namespace telemand::daemon
