// telemandctl plot: time series of a recorded CSV or MCAP file (telemandctl record) drawn by
// gnuplot into a PNG. No daemon needed. An MCAP file is read linearly (mcap_reader.hpp) and its
// cdr messages decoded per their ros2msg schema. The CSV is streamed once; only the chosen columns are kept, long
// series are reduced to a min/max envelope per bucket so spikes survive, and gnuplot reads the points from a temporary
// file with a generated script on its stdin.
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "channels.hpp"
#include "common.hpp"
#include "format.hpp"
#include "mcap_reader.hpp"
#include "mcap_writer.hpp"
#include "record_types.hpp"

namespace telemandctl {

namespace {

struct PlotOptions {
  std::string csv;
  std::string out;
  std::vector<std::string> columns;  // empty: the default choice (docs/telemandctl.md)
  std::string x = "stamp_ns";        // x axis column; stamp_ns is shown as seconds from the first row
  std::vector<std::string> rings;    // only rows of these rings (empty: every ring)
  std::string title;
  long width = 1200, height = 700;
  long max_points = 20000;  // per series; 0 = every point
};

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t comma = s.find(',', start);
    std::string item = s.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!item.empty()) out.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

PlotOptions parse(const Options& opt) {
  PlotOptions p;
  ArgCursor args("plot", opt.args);
  while (!args.done()) {
    if (auto o = args.option("--out")) {
      p.out = *o;
    } else if (auto c = args.option("--columns")) {
      p.columns = split_list(*c);
      if (p.columns.empty()) throw CtlError(kExitUsage, "plot: --columns needs at least one column name");
    } else if (auto x = args.option("--x")) {
      p.x = *x;
    } else if (auto r = args.option("--rings")) {
      p.rings = split_list(*r);
    } else if (auto t = args.option("--title")) {
      p.title = *t;
    } else if (auto s = args.option("--size")) {
      const std::size_t cross = s->find('x');
      if (cross == std::string::npos) throw CtlError(kExitUsage, "plot: --size expects WIDTHxHEIGHT, got '" + *s + "'");
      p.width = parse_long("plot", "--size", s->substr(0, cross), 200, 10000);
      p.height = parse_long("plot", "--size", s->substr(cross + 1), 200, 10000);
    } else if (auto m = args.option("--max-points")) {
      p.max_points = parse_long("plot", "--max-points", *m, 0, 100'000'000);
      if (p.max_points != 0 && p.max_points < 4) p.max_points = 4;
    } else if (!args.peek().empty() && args.peek()[0] != '-' && p.csv.empty()) {
      p.csv = args.positional();
    } else {
      args.unexpected();
    }
  }
  if (p.csv.empty()) throw CtlError(kExitUsage, "plot: which CSV file? (telemandctl plot FILE.csv --out FILE.png)");
  if (p.out.empty()) throw CtlError(kExitUsage, "plot: --out FILE.png is required");
  return p;
}

/// Splits one CSV line (RFC 4180 quoting, as record writes it) into cells.
void split_csv(const std::string& line, std::vector<std::string>& cells) {
  cells.clear();
  std::string cell;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cell += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cell += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      cells.push_back(std::move(cell));
      cell.clear();
    } else if (c != '\r') {
      cell += c;
    }
  }
  cells.push_back(std::move(cell));
}

std::optional<double> number(const std::string& s) {
  double v = 0.0;
  const char* end = s.data() + s.size();
  const auto res = std::from_chars(s.data(), end, v);
  if (res.ec != std::errc() || res.ptr != end) return std::nullopt;
  return v;
}

/// Finds an executable on $PATH.
std::optional<std::string> find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return std::nullopt;
  for (const std::string& dir : [&] {
         std::vector<std::string> dirs;
         std::string p(path);
         std::size_t start = 0;
         while (start <= p.size()) {
           const std::size_t colon = p.find(':', start);
           dirs.push_back(p.substr(start, colon == std::string::npos ? std::string::npos : colon - start));
           if (colon == std::string::npos) break;
           start = colon + 1;
         }
         return dirs;
       }()) {
    std::string candidate = (dir.empty() ? std::string(".") : dir) + "/" + name;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return std::nullopt;
}

/// Runs argv with `input` on its stdin; returns the exit status and what it wrote to stderr.
int run_with_input(const std::vector<std::string>& argv_s, const std::string& input, std::string& output) {
  int in_pipe[2], out_pipe[2];
  if (::pipe2(in_pipe, O_CLOEXEC) != 0 || ::pipe2(out_pipe, O_CLOEXEC) != 0) {
    throw CtlError(kExitFailure, std::string("plot: pipe: ") + std::strerror(errno));
  }
  std::vector<std::string> copy = argv_s;
  std::vector<char*> argv;
  argv.reserve(copy.size() + 1);
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) throw CtlError(kExitFailure, std::string("plot: fork: ") + std::strerror(errno));
  if (pid == 0) {
    ::dup2(in_pipe[0], 0);
    ::dup2(out_pipe[1], 1);
    ::dup2(out_pipe[1], 2);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  ::close(in_pipe[0]);
  ::close(out_pipe[1]);
  std::size_t written = 0;
  while (written < input.size()) {
    const ssize_t n = ::write(in_pipe[1], input.data() + written, input.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // gnuplot exited early; its message tells why
    written += static_cast<std::size_t>(n);
  }
  ::close(in_pipe[1]);
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(out_pipe[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    output.append(buf, static_cast<std::size_t>(n));
  }
  ::close(out_pipe[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// gnuplot string literal (single quotes; a quote is doubled).
std::string gp_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    out += c;
    if (c == '\'') out += '\'';
  }
  return out + "'";
}

struct Series {
  std::string title;
  std::vector<std::pair<double, double>> points;
};

/// Keeps at most max_points points: per bucket of consecutive points its minimum and maximum,
/// in time order, so a one-sample spike is still drawn.
void decimate(std::vector<std::pair<double, double>>& pts, long max_points) {
  if (max_points == 0 || pts.size() <= static_cast<std::size_t>(max_points)) return;
  const std::size_t buckets = static_cast<std::size_t>(max_points) / 2;
  const std::size_t per = (pts.size() + buckets - 1) / buckets;
  std::vector<std::pair<double, double>> out;
  out.reserve(2 * buckets);
  for (std::size_t b = 0; b < pts.size(); b += per) {
    const std::size_t e = std::min(pts.size(), b + per);
    std::size_t lo = b, hi = b;
    for (std::size_t i = b; i < e; ++i) {
      if (pts[i].second < pts[lo].second) lo = i;
      if (pts[i].second > pts[hi].second) hi = i;
    }
    out.push_back(pts[std::min(lo, hi)]);
    if (lo != hi) out.push_back(pts[std::max(lo, hi)]);
  }
  pts.swap(out);
}

/// A temporary file removed at scope end.
struct TempFile {
  std::string path;
  TempFile() {
    std::string tmpl = "/tmp/telemandctl_plot_XXXXXX";
    const int fd = ::mkstemp(tmpl.data());
    if (fd < 0)
      throw CtlError(kExitFailure, std::string("plot: cannot create a temporary file: ") + std::strerror(errno));
    ::close(fd);
    path = tmpl;
  }
  ~TempFile() { ::unlink(path.c_str()); }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
};

bool is_time_or_counter(const std::string& name) {
  return name == "stamp_ns" || name == "cycle" || name == "seq" || name == "sim_time_ns" || name == "wall_time_ns";
}

/// Draws the series into p.out with gnuplot and reports on stderr.
int draw(const PlotOptions& p, const std::string& gnuplot_path, std::vector<Series>& drawn, std::size_t rows,
         const char* rows_word) {
  const std::optional<std::string> gnuplot = gnuplot_path;
  // Points: one block per series, separated by two blank lines (gnuplot's `index`).
  TempFile data;
  {
    std::string text;
    for (auto& s : drawn) {
      decimate(s.points, p.max_points);
      for (const auto& [x, y] : s.points) {
        char buf[80];
        auto r = std::to_chars(buf, buf + 38, x);
        *r.ptr++ = ' ';
        r = std::to_chars(r.ptr, buf + sizeof buf - 1, y);
        *r.ptr++ = '\n';
        text.append(buf, r.ptr);
      }
      text += "\n\n";
    }
    std::ofstream f(data.path);
    f << text;
    if (!f) throw CtlError(kExitFailure, "plot: cannot write the temporary data file " + data.path);
  }

  // pngcairo (anti-aliased) when this gnuplot has it, else the libgd png terminal.
  std::string terminals;
  (void)run_with_input({*gnuplot, "-e", "set terminal"}, "", terminals);
  const std::string terminal = terminals.find("pngcairo") != std::string::npos ? "pngcairo" : "png";
  std::string script;
  script += strf("set terminal %s size %ld,%ld\n", terminal.c_str(), p.width, p.height);
  script += "set output " + gp_quote(p.out) + "\n";
  script += "set title " + gp_quote(p.title.empty() ? p.csv : p.title) + " noenhanced\n";
  script += "set xlabel " + gp_quote(p.x == "stamp_ns" ? "t (s, from the first row)" : p.x) + " noenhanced\n";
  script += "set grid\nset key outside right top noenhanced\n";
  script += "plot ";
  for (std::size_t i = 0; i < drawn.size(); ++i) {
    script += strf("%s%s index %zu using 1:2 with lines title %s", i ? ", \\\n     " : "", gp_quote(data.path).c_str(),
                   i, gp_quote(drawn[i].title).c_str());
  }
  script += "\nset output\n";
  std::string output;
  const int status = run_with_input({*gnuplot}, script, output);
  if (status != 0) {
    throw CtlError(kExitFailure, strf("plot: gnuplot (%s) failed with status %d: %s", gnuplot->c_str(), status,
                                      output.empty() ? "no message" : output.c_str()));
  }
  struct stat st{};
  if (::stat(p.out.c_str(), &st) != 0 || st.st_size == 0) {
    throw CtlError(kExitFailure, "plot: gnuplot wrote no image to '" + p.out + "'" +
                                     (output.empty() ? std::string() : ": " + output));
  }
  std::size_t points = 0;
  for (const auto& s : drawn) points += s.points.size();
  std::fprintf(stderr, "plotted %zu series (%zu points) from %zu %s of %s into %s (gnuplot %s terminal)\n",
               drawn.size(), points, rows, rows_word, p.csv.c_str(), p.out.c_str(), terminal.c_str());
  return kExitOk;
}

/// True when the file is named *.mcap or starts with the MCAP magic.
bool is_mcap_file(const std::string& path) {
  if (path.size() >= 5 && path.compare(path.size() - 5, 5, ".mcap") == 0) return true;
  std::ifstream f(path, std::ios::binary);
  char head[sizeof mcap::kMagic] = {};
  f.read(head, sizeof head);
  return f.gcount() == static_cast<std::streamsize>(sizeof head) && std::memcmp(head, mcap::kMagic, sizeof head) == 0;
}

/// Column names of one flat ros2msg schema: the CSV columns of that record type when the schema
/// is the one this build writes (telemand_shm/msg/<Type>), else <name> and <name>_<i> for arrays.
std::vector<std::string> mcap_columns(const mcap::ReadSchema& schema, const std::vector<mcap::MsgField>& fields) {
  std::size_t values = 0;
  for (const auto& f : fields) values += f.count == 0 ? 1 : f.count;
  const std::string prefix = "telemand_shm/msg/";
  if (schema.name.rfind(prefix, 0) == 0) {
    const std::string type = schema.name.substr(prefix.size());
    const channels::Schema* ours = channels::schema_of(type, channels::Encoding::kCdr);
    if (ours != nullptr && ours->data == schema.data) {
      for (const RecordType& t : known_record_types()) {
        if (type != t.name) continue;
        std::vector<std::string> cols = split_list(t.csv_header);
        if (!cols.empty()) cols.erase(cols.begin());  // "ring"
        if (cols.size() == values) return cols;
      }
    }
  }
  std::vector<std::string> cols;
  for (const auto& f : fields) {
    if (f.count == 0) {
      cols.push_back(f.name);
    } else {
      for (std::uint32_t i = 0; i < f.count; ++i) cols.push_back(f.name + "_" + std::to_string(i));
    }
  }
  return cols;
}

/// plot of an MCAP file (record --format mcap): ring = the topic without "/telemand/", '/' as '.'.
int plot_mcap(const PlotOptions& p, const std::string& gnuplot) {
  struct Plan {
    bool skip = false;
    std::string ring;
    std::vector<mcap::MsgField> fields;
    std::size_t x = 0;
    std::vector<std::pair<std::size_t, std::size_t>> ys;  // (value index, series index)
  };
  const bool default_columns = p.columns.empty();
  std::map<std::uint16_t, Plan> plans;
  std::vector<Series> series;
  std::vector<bool> nonzero;
  std::map<std::string, bool> found;  // requested column -> seen in a plotted channel
  std::vector<std::string> topics, not_cdr;
  std::vector<mcap::Value> values;
  std::optional<double> x0;
  std::size_t rows = 0;
  mcap::read_messages(p.csv, "plot", [&](const auto& schemas, const auto& chans, const mcap::ReadMessage& m) {
    auto it = plans.find(m.channel_id);
    if (it == plans.end()) {
      Plan plan;
      const mcap::ReadChannel& ch = chans.at(m.channel_id);
      topics.push_back(ch.topic);
      plan.ring = ch.topic;
      const std::string root = "/telemand/";
      if (plan.ring.rfind(root, 0) == 0) {
        plan.ring = plan.ring.substr(root.size());
        std::replace(plan.ring.begin(), plan.ring.end(), '/', '.');
      }
      const auto sc = schemas.find(ch.schema_id);
      if (!p.rings.empty() && std::find(p.rings.begin(), p.rings.end(), plan.ring) == p.rings.end()) {
        plan.skip = true;
      } else if (ch.message_encoding != "cdr" || sc == schemas.end() || sc->second.encoding != "ros2msg") {
        plan.skip = true;
        not_cdr.push_back(ch.topic);
      } else {
        plan.fields = mcap::parse_ros2msg(sc->second.data, "plot: " + p.csv + ": schema " + sc->second.name);
        const std::vector<std::string> cols = mcap_columns(sc->second, plan.fields);
        std::map<std::string, std::size_t> col;
        for (std::size_t i = 0; i < cols.size(); ++i) col.emplace(cols[i], i);
        const auto xi = col.find(p.x);
        std::vector<std::string> wanted;
        if (default_columns) {
          for (const auto& c : cols) {
            if (c.rfind("q_rad_", 0) == 0) wanted.push_back(c);
          }
        } else {
          wanted = p.columns;
        }
        if (xi == col.end()) {
          plan.skip = true;
        } else {
          plan.x = xi->second;
          for (const auto& w : wanted) {
            const auto ci = col.find(w);
            if (ci == col.end()) continue;
            found[w] = true;
            plan.ys.emplace_back(ci->second, series.size());
            series.push_back({plan.ring + " " + w, {}});
            nonzero.push_back(false);
          }
          plan.skip = plan.ys.empty();
        }
      }
      it = plans.emplace(m.channel_id, std::move(plan)).first;
    }
    Plan& plan = it->second;
    if (plan.skip) return;
    mcap::decode_cdr(plan.fields, m.data, values,
                     strf("plot: %s: message %u of %s", p.csv.c_str(), m.sequence, plan.ring.c_str()));
    if (!values[plan.x].numeric) {
      throw CtlError(kExitUsage, "plot: " + p.csv + ": x column '" + p.x + "' of " + plan.ring + " is not a number");
    }
    const double xv = values[plan.x].number;
    if (!x0) x0 = xv;
    const double x = p.x == "stamp_ns" ? (xv - *x0) * 1e-9 : xv;
    ++rows;
    for (const auto& [vi, si] : plan.ys) {
      if (!values[vi].numeric) {
        throw CtlError(kExitUsage, "plot: " + p.csv + ": column '" + series[si].title.substr(plan.ring.size() + 1) +
                                       "' of " + plan.ring + " is not numeric ('" + values[vi].text + "')");
      }
      nonzero[si] = nonzero[si] || values[vi].number != 0.0;
      series[si].points.emplace_back(x, values[vi].number);
    }
  });
  std::string topic_list;
  for (const auto& t : topics) topic_list += (topic_list.empty() ? "" : ", ") + t;
  if (!default_columns) {
    for (const auto& c : p.columns) {
      if (!found[c]) {
        throw CtlError(kExitUsage, "plot: column '" + c + "' is not a field of any channel of '" + p.csv +
                                       "' that has the x column '" + p.x + "' (channels: " + topic_list + ")");
      }
    }
  }
  if (rows == 0) {
    throw CtlError(kExitUsage, "plot: '" + p.csv + "' has no messages to draw" +
                                   (default_columns ? std::string(" (default: the q_rad_* fields of sample channels; "
                                                                  "name others with --columns)")
                                                    : std::string()) +
                                   (not_cdr.empty() ? std::string() : "; channels not in cdr/ros2msg are not read"));
  }
  std::vector<Series> drawn;
  for (std::size_t i = 0; i < series.size(); ++i) {
    if (default_columns && !nonzero[i]) continue;
    drawn.push_back(std::move(series[i]));
  }
  if (drawn.empty()) throw CtlError(kExitUsage, "plot: nothing to draw (every chosen column is empty or zero)");
  return draw(p, gnuplot, drawn, rows, "messages");
}

}  // namespace

int cmd_plot(const Options& opt) {
  const PlotOptions p = parse(opt);

  // gnuplot first: a missing tool is the error most worth reporting before any work.
  const std::optional<std::string> gnuplot = find_on_path("gnuplot");
  if (!gnuplot) {
    throw CtlError(kExitFailure,
                   "plot: gnuplot not found on PATH; install it (Debian: apt-get install gnuplot-nox) and try again");
  }
  if (is_mcap_file(p.csv)) return plot_mcap(p, *gnuplot);

  std::ifstream in(p.csv);
  if (!in) throw CtlError(kExitFailure, "plot: cannot read '" + p.csv + "': " + std::strerror(errno));
  std::string line;
  if (!std::getline(in, line)) throw CtlError(kExitUsage, "plot: '" + p.csv + "' is empty (no header line)");
  std::vector<std::string> header;
  split_csv(line, header);
  std::map<std::string, std::size_t> col;
  for (std::size_t i = 0; i < header.size(); ++i) col.emplace(header[i], i);
  const bool has_ring = !header.empty() && header[0] == "ring";
  auto need = [&](const std::string& name, const char* what) {
    const auto it = col.find(name);
    if (it == col.end()) {
      std::string known;
      for (std::size_t i = 0; i < header.size() && i < 12; ++i) known += (i ? ", " : "") + header[i];
      if (header.size() > 12) known += ", ...";
      throw CtlError(kExitUsage, "plot: " + std::string(what) + " '" + name + "' is not a column of '" + p.csv +
                                     "' (columns: " + known + ")");
    }
    return it->second;
  };
  const std::size_t x_col = need(p.x, "--x column");

  // Default columns: the joint angles q_rad_* of ArmSample rows, otherwise every column that is
  // neither a label, the x axis nor a time/counter; all-zero columns are dropped after reading.
  std::vector<std::string> columns = p.columns;
  const bool default_columns = columns.empty();
  if (default_columns) {
    for (const auto& h : header) {
      if (h.rfind("q_rad_", 0) == 0) columns.push_back(h);
    }
    if (columns.empty()) {
      for (std::size_t i = has_ring ? 1 : 0; i < header.size(); ++i) {
        if (i != x_col && !is_time_or_counter(header[i])) columns.push_back(header[i]);
      }
    }
  }
  std::vector<std::size_t> y_cols;
  y_cols.reserve(columns.size());
  for (const auto& c : columns) y_cols.push_back(need(c, "column"));

  // One series per (ring, column).
  std::map<std::pair<std::string, std::size_t>, std::size_t> series_index;
  std::vector<Series> series;
  std::vector<bool> numeric(columns.size(), true), nonzero(columns.size(), false);
  std::vector<std::string> cells;
  std::optional<double> x0;
  std::size_t rows = 0, line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    split_csv(line, cells);
    if (cells.size() != header.size()) {
      throw CtlError(kExitUsage, strf("plot: %s:%zu: %zu cells, the header has %zu", p.csv.c_str(), line_no,
                                      cells.size(), header.size()));
    }
    const std::string ring = has_ring ? cells[0] : std::string();
    if (!p.rings.empty() && std::find(p.rings.begin(), p.rings.end(), ring) == p.rings.end()) continue;
    const std::optional<double> xv = number(cells[x_col]);
    if (!xv)
      throw CtlError(kExitUsage, strf("plot: %s:%zu: x column '%s' is not a number ('%s')", p.csv.c_str(), line_no,
                                      p.x.c_str(), cells[x_col].c_str()));
    if (!x0) x0 = xv;
    const double x = p.x == "stamp_ns" ? (*xv - *x0) * 1e-9 : *xv;
    ++rows;
    for (std::size_t k = 0; k < y_cols.size(); ++k) {
      if (!numeric[k]) continue;
      const std::optional<double> yv = number(cells[y_cols[k]]);
      if (!yv) {
        if (!default_columns) {
          throw CtlError(kExitUsage, strf("plot: %s:%zu: column '%s' is not numeric ('%s')", p.csv.c_str(), line_no,
                                          columns[k].c_str(), cells[y_cols[k]].c_str()));
        }
        numeric[k] = false;  // a label column in the default choice: leave it out
        continue;
      }
      nonzero[k] = nonzero[k] || *yv != 0.0;
      const auto key = std::make_pair(ring, k);
      auto it = series_index.find(key);
      if (it == series_index.end()) {
        it = series_index.emplace(key, series.size()).first;
        series.push_back({ring.empty() ? columns[k] : ring + " " + columns[k], {}});
      }
      series[it->second].points.emplace_back(x, *yv);
    }
  }
  if (rows == 0) {
    throw CtlError(kExitUsage, "plot: '" + p.csv + "' has no data rows" +
                                   (p.rings.empty() ? std::string() : std::string(" of the chosen rings")));
  }
  // Drop what the default choice found unplottable or constantly zero (unused joints).
  std::vector<Series> drawn;
  for (const auto& [key, idx] : series_index) {
    const std::size_t k = key.second;
    if (!numeric[k] || (default_columns && !nonzero[k])) continue;
    drawn.push_back(std::move(series[idx]));
  }
  if (drawn.empty()) throw CtlError(kExitUsage, "plot: nothing to draw (every chosen column is empty or zero)");

  return draw(p, *gnuplot, drawn, rows, "rows");
}

}  // namespace telemandctl
