#include "telemand/daemon/config_writer.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <array>
#include <cerrno>
#include <charconv>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>
#include <vector>

namespace telemand::daemon {

std::string format_exact(double x) {
  std::array<char, 64> buf{};
  const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), x);
  std::string s(buf.data(), res.ptr);
  // "1" would read as an integer to a human; keep it visibly a real number.
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

namespace {

// ------------------------------------------------------------------ line model ----

struct Lines {
  std::vector<std::string> text;  // without the line end
  bool crlf = false;              // the file uses \r\n
  bool final_newline = true;
};

Lines split(const std::string& s) {
  Lines L;
  std::size_t pos = 0;
  while (pos < s.size()) {
    const std::size_t nl = s.find('\n', pos);
    std::string line = s.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
    if (!line.empty() && line.back() == '\r') {
      line.pop_back();
      L.crlf = true;
    }
    L.text.push_back(line);
    if (nl == std::string::npos) {
      L.final_newline = false;
      break;
    }
    pos = nl + 1;
  }
  return L;
}

std::string join(const Lines& L) {
  std::string out;
  for (std::size_t i = 0; i < L.text.size(); ++i) {
    out += L.text[i];
    if (i + 1 < L.text.size() || L.final_newline) out += L.crlf ? "\r\n" : "\n";
  }
  return out;
}

// Leading spaces, or -1 for a blank or comment-only line (it belongs to no block).
int indent_of(const std::string& line) {
  std::size_t i = 0;
  while (i < line.size() && line[i] == ' ') ++i;
  if (i == line.size() || line[i] == '#') return -1;
  return static_cast<int>(i);
}

// Position of a trailing comment ("#" at the start or after whitespace, outside quotes), or npos.
std::size_t comment_pos(const std::string& line) {
  char quote = 0;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quote) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
      return i;
    }
  }
  return std::string::npos;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

struct KeyLine {
  std::string key;
  std::string value;    // trimmed, comment excluded
  std::string comment;  // from the whitespace before '#' to the end ("" if none)
};

// "  key: value  # comment" -> key, value, comment; nullopt for sequence items, comments, blanks.
std::optional<KeyLine> parse_key(const std::string& line) {
  const int ind = indent_of(line);
  if (ind < 0) return std::nullopt;
  const std::string body = line.substr(static_cast<std::size_t>(ind));
  if (body.rfind("- ", 0) == 0 || body == "-") return std::nullopt;
  std::size_t colon = std::string::npos;
  for (std::size_t i = 0; i < body.size(); ++i) {
    if (body[i] == ':' && (i + 1 == body.size() || body[i + 1] == ' ' || body[i + 1] == '\t')) {
      colon = i;
      break;
    }
    if (body[i] == '#' || body[i] == '{' || body[i] == '[' || body[i] == '"' || body[i] == '\'') break;
  }
  if (colon == std::string::npos) return std::nullopt;
  KeyLine k;
  k.key = trim(body.substr(0, colon));
  std::string rest = body.substr(colon + 1);
  const std::size_t cp = comment_pos(rest);
  if (cp != std::string::npos) {
    std::size_t start = cp;
    while (start > 0 && (rest[start - 1] == ' ' || rest[start - 1] == '\t')) --start;
    k.comment = rest.substr(start);
    rest = rest.substr(0, start);
  }
  k.value = trim(rest);
  return k;
}

// Last content line of the block opened by the key line at `at` (indent `ind`): the following
// lines indented deeper (and "- " items at the same indent, YAML's compact sequences), stopping
// before the next line at the same or a lower indent. Trailing comments/blank lines are not part
// of it (they introduce what follows). Returns `at` for an empty block.
std::size_t block_last(const Lines& L, std::size_t at, int ind) {
  std::size_t last = at;
  for (std::size_t i = at + 1; i < L.text.size(); ++i) {
    const int d = indent_of(L.text[i]);
    if (d < 0) continue;
    const bool item = d == ind && L.text[i].compare(static_cast<std::size_t>(d), 1, "-") == 0;
    if (d <= ind && !item) break;
    last = i;
  }
  return last;
}

// The child key line `key` directly inside the block (at, last], whose children sit at `child`.
std::optional<std::size_t> find_child(const Lines& L, std::size_t at, std::size_t last, int child,
                                      const std::string& key) {
  for (std::size_t i = at + 1; i <= last && i < L.text.size(); ++i) {
    if (indent_of(L.text[i]) != child) continue;
    const auto k = parse_key(L.text[i]);
    if (k && k->key == key) return i;
  }
  return std::nullopt;
}

// Indent of the first content line after `at` within (at, last], or -1 for an empty block.
int child_indent(const Lines& L, std::size_t at, std::size_t last) {
  for (std::size_t i = at + 1; i <= last && i < L.text.size(); ++i) {
    const int d = indent_of(L.text[i]);
    if (d >= 0) return d;
  }
  return -1;
}

std::string where(const std::string& file, std::size_t line) {
  return file + ":" + std::to_string(line + 1) + ": ";
}

std::string seq3(const Eigen::Vector3d& v) {
  return "[" + format_exact(v.x()) + ", " + format_exact(v.y()) + ", " + format_exact(v.z()) + "]";
}

}  // namespace

std::string set_ft_calibration_text(const std::string& text, const std::string& arm, const rt::FtCalibration& cal,
                                    const std::string& note, const std::string& file_name) {
  Lines L = split(text);
  const std::string pad_note = note.empty() ? std::string() : "# " + note;

  // arms: at indent 0, block style.
  std::optional<std::size_t> arms_at;
  for (std::size_t i = 0; i < L.text.size(); ++i) {
    if (indent_of(L.text[i]) != 0) continue;
    const auto k = parse_key(L.text[i]);
    if (k && k->key == "arms") {
      if (!k->value.empty()) {
        throw ConfigWriteError(where(file_name, i) + "arms: a block map expected (one arm per line below), found \"" +
                               k->value + "\"; cannot edit a flow-style map");
      }
      arms_at = i;
      break;
    }
  }
  if (!arms_at)
    throw ConfigWriteError(file_name + ": no top-level key 'arms' to write arms." + arm + ".ft_calibration into");
  const std::size_t arms_last = block_last(L, *arms_at, 0);
  const int arm_ind = child_indent(L, *arms_at, arms_last);
  const auto arm_at = arm_ind > 0 ? find_child(L, *arms_at, arms_last, arm_ind, arm) : std::nullopt;
  if (!arm_at) throw ConfigWriteError(where(file_name, *arms_at) + "arms." + arm + ": not found");
  {
    const auto k = parse_key(L.text[*arm_at]);
    if (!k->value.empty()) {
      throw ConfigWriteError(where(file_name, *arm_at) + "arms." + arm + ": a block map expected, found \"" + k->value +
                             "\"; cannot edit a flow-style map");
    }
  }
  const std::size_t arm_last = block_last(L, *arm_at, arm_ind);
  int key_ind = child_indent(L, *arm_at, arm_last);
  if (key_ind <= arm_ind) key_ind = arm_ind + 2;
  const int step = std::max(key_ind - arm_ind, 1);
  const std::string field_pad(static_cast<std::size_t>(key_ind + step), ' ');

  const std::vector<std::pair<std::string, std::string>> fields = {
      {"bias_force_N", seq3(cal.bias_force_N)},
      {"bias_torque_Nm", seq3(cal.bias_torque_Nm)},
      {"mass_kg", format_exact(cal.load_mass_kg)},
      {"com_m", seq3(cal.load_com_sensor_m)},
  };
  auto fresh_block = [&](std::vector<std::string>& out) {
    if (!pad_note.empty()) out.push_back(field_pad + pad_note);
    for (const auto& [key, value] : fields) out.push_back(field_pad + key + ": " + value);
  };

  const auto ft_at = find_child(L, *arm_at, arm_last, key_ind, "ft_calibration");
  if (!ft_at) {
    // No block: append one after the arm's last line.
    std::vector<std::string> block{std::string(static_cast<std::size_t>(key_ind), ' ') + "ft_calibration:"};
    fresh_block(block);
    L.text.insert(L.text.begin() + static_cast<std::ptrdiff_t>(arm_last + 1), block.begin(), block.end());
    return join(L);
  }
  const KeyLine ft = *parse_key(L.text[*ft_at]);
  if (!ft.value.empty()) {
    if (ft.value.front() != '{' || ft.value.back() != '}') {
      throw ConfigWriteError(where(file_name, *ft_at) + "arms." + arm + ".ft_calibration: a map expected, found \"" +
                             ft.value + "\"");
    }
    // Flow style on one line: rewritten as a block (its other keys would be lost: refuse them).
    const YAML::Node n = YAML::Load(ft.value);
    for (const auto& kv : n) {
      const std::string k = kv.first.as<std::string>();
      if (k != "bias_force_N" && k != "bias_torque_Nm" && k != "mass_kg" && k != "com_m") {
        throw ConfigWriteError(where(file_name, *ft_at) + "arms." + arm + ".ft_calibration: unknown key '" + k +
                               "' in a flow-style map; write it in block style");
      }
    }
    std::vector<std::string> block{std::string(static_cast<std::size_t>(key_ind), ' ') +
                                   "ft_calibration:" + ft.comment};
    fresh_block(block);
    L.text.erase(L.text.begin() + static_cast<std::ptrdiff_t>(*ft_at));
    L.text.insert(L.text.begin() + static_cast<std::ptrdiff_t>(*ft_at), block.begin(), block.end());
    return join(L);
  }

  // Block style: replace each field's value in place (keeping its comment), add missing ones.
  std::size_t ft_last = block_last(L, *ft_at, key_ind);
  int fi = child_indent(L, *ft_at, ft_last);
  if (fi <= key_ind) fi = key_ind + step;
  const std::string pad(static_cast<std::size_t>(fi), ' ');
  for (const auto& [key, value] : fields) {
    const auto at = find_child(L, *ft_at, ft_last, fi, key);
    if (at) {
      const KeyLine k = *parse_key(L.text[*at]);
      // A block sequence below the key (one item per line) is replaced by the flow sequence.
      const std::size_t value_last = block_last(L, *at, fi);
      L.text[*at] = pad + key + ": " + value + k.comment;
      L.text.erase(L.text.begin() + static_cast<std::ptrdiff_t>(*at + 1),
                   L.text.begin() + static_cast<std::ptrdiff_t>(value_last + 1));
      ft_last -= value_last - *at;
    } else {
      L.text.insert(L.text.begin() + static_cast<std::ptrdiff_t>(ft_last + 1), pad + key + ": " + value);
      ++ft_last;
    }
  }
  if (!pad_note.empty()) {
    // Replace our previous note, else open the block with it.
    bool replaced = false;
    for (std::size_t i = *ft_at + 1; i <= ft_last; ++i) {
      if (indent_of(L.text[i]) < 0 && trim(L.text[i]).rfind("# calibrated", 0) == 0) {
        L.text[i] = pad + pad_note;
        replaced = true;
        break;
      }
    }
    if (!replaced) L.text.insert(L.text.begin() + static_cast<std::ptrdiff_t>(*ft_at + 1), pad + pad_note);
  }
  return join(L);
}

// ------------------------------------------------------------------ atomic replace ----

namespace {

std::string errno_text(const std::string& step, const std::string& path) {
  return "cannot " + step + " " + path + ": " + std::strerror(errno);
}

// Writes content to a new file (O_EXCL) with the given mode and fsyncs it.
void write_new_file(const std::string& path, const std::string& content, mode_t mode) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) throw ConfigWriteError(errno_text("create", path));
  auto fail = [&](const std::string& step) {
    const std::string msg = errno_text(step, path);
    ::close(fd);
    ::unlink(path.c_str());
    throw ConfigWriteError(msg);
  };
  if (::fchmod(fd, mode & 07777) != 0) fail("set the permissions of");
  std::size_t done = 0;
  while (done < content.size()) {
    const ssize_t w = ::write(fd, content.data() + done, content.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      fail("write");
    }
    done += static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0) fail("fsync");
  if (::close(fd) != 0) {
    const std::string msg = errno_text("close", path);
    ::unlink(path.c_str());
    throw ConfigWriteError(msg);
  }
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigWriteError("cannot read " + path + ": " + std::strerror(errno));
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

void replace_file_atomically(const std::string& path, const std::string& content, bool keep_backup) {
  std::array<char, PATH_MAX> resolved{};
  if (::realpath(path.c_str(), resolved.data()) == nullptr) throw ConfigWriteError(errno_text("resolve", path));
  const std::string target(resolved.data());
  struct stat st{};
  if (::stat(target.c_str(), &st) != 0) throw ConfigWriteError(errno_text("stat", target));
  const std::size_t slash = target.rfind('/');
  const std::string dir = slash == 0 ? "/" : target.substr(0, slash);
  const std::string name = target.substr(slash + 1);
  const std::string pid = std::to_string(::getpid());
  const std::string tmp = dir + "/." + name + ".tmp." + pid;

  write_new_file(tmp, content, st.st_mode);
  if (keep_backup) {
    const std::string bak = target + ".bak";
    const std::string bak_tmp = dir + "/." + name + ".bak.tmp." + pid;
    try {
      write_new_file(bak_tmp, read_file(target), st.st_mode);
    } catch (...) {
      ::unlink(tmp.c_str());
      throw;
    }
    if (::rename(bak_tmp.c_str(), bak.c_str()) != 0) {
      const std::string msg = errno_text("rename the backup to", bak);
      ::unlink(bak_tmp.c_str());
      ::unlink(tmp.c_str());
      throw ConfigWriteError(msg);
    }
  }
  if (::rename(tmp.c_str(), target.c_str()) != 0) {
    const std::string msg = errno_text("rename the new file over", target);
    ::unlink(tmp.c_str());
    throw ConfigWriteError(msg);
  }
  // The renames are durable once the directory entry is.
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

void write_ft_calibration(const std::string& config_file, const std::string& arm, const rt::FtCalibration& cal,
                          const std::string& note) {
  const std::string old_text = read_file(config_file);
  const std::string new_text = set_ft_calibration_text(old_text, arm, cal, note, config_file);
  // The edit must parse and read back the values exactly before it replaces anything.
  try {
    const YAML::Node n = YAML::Load(new_text)["arms"][arm]["ft_calibration"];
    const auto f = n["bias_force_N"].as<std::vector<double>>();
    const auto t = n["bias_torque_Nm"].as<std::vector<double>>();
    const auto c = n["com_m"].as<std::vector<double>>();
    const double m = n["mass_kg"].as<double>();
    bool same = f.size() == 3 && t.size() == 3 && c.size() == 3 && m == cal.load_mass_kg;
    for (int i = 0; same && i < 3; ++i) {
      same = f[static_cast<std::size_t>(i)] == cal.bias_force_N[i] &&
             t[static_cast<std::size_t>(i)] == cal.bias_torque_Nm[i] &&
             c[static_cast<std::size_t>(i)] == cal.load_com_sensor_m[i];
    }
    if (!same)
      throw ConfigWriteError(config_file + ": internal error: the edited text does not read back the calibration");
  } catch (const YAML::Exception& e) {
    throw ConfigWriteError(config_file + ": internal error: the edited text is not valid YAML (" + e.what() +
                           "); file left unchanged");
  }
  replace_file_atomically(config_file, new_text, true);
}

}  // namespace telemand::daemon
