#include "experiments/report/html_report.h"
#include "experiments/io/interrupt.h"

#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "cost/metric_table.h"
#include "experiments/config/config.h"
#include "experiments/config/json_input.h"
#include "experiments/config/safe_text.h"
#include "experiments/io/output.h"
#include "experiments/io/output_set.h"
#include "experiments/report/figures.h"

#ifndef DDTUNE_VERSION
#error "DDTUNE_VERSION is set by CMakeLists.txt for this file"
#endif

namespace ddtune {

namespace fs = std::filesystem;
using nlohmann::json;

std::string html_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size() + text.size() / 8);
  for (char c : text) {
    const auto u = static_cast<unsigned char>(c);
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default:
        if ((u < 0x20 && c != '\t' && c != '\n') || u == 0x7f)
          out += "\xEF\xBF\xBD";  // U+FFFD
        else
          out += c;
    }
  }
  return out;
}

namespace {

constexpr std::size_t kMaxCsvBytes = std::size_t{16} << 20;

std::string esc(const std::string& s) { return html_escape(s); }

// A JSON value as table text: numbers with `f`, null as "-", strings escaped.
std::string cell(const json* v, const char* f = "%.4g") {
  if (!v || v->is_null()) return "-";
  if (v->is_boolean()) return v->get<bool>() ? "yes" : "no";
  if (v->is_number()) {
    const double x = v->get<double>();
    if (!std::isfinite(x)) return "-";
    if (v->is_number_integer() || v->is_number_unsigned()) return esc(v->dump());
    char buf[64];
    std::snprintf(buf, sizeof buf, f, x);
    return buf;
  }
  if (v->is_string()) return esc(v->get<std::string>());
  std::string d = v->dump();
  if (d.size() > 300) d = d.substr(0, 300) + "...";
  return esc(d);
}

const json* at(const json* j, const std::string& key) {
  if (!j || !j->is_object()) return nullptr;
  const auto it = j->find(key);
  return it == j->end() ? nullptr : &*it;
}
const json* at(const json& j, const std::string& key) { return at(&j, key); }

std::optional<double> number(const json* v) {
  if (!v || !v->is_number()) return std::nullopt;
  const double x = v->get<double>();
  if (!std::isfinite(x)) return std::nullopt;
  return x;
}

std::string text(const json* v) {
  if (!v) return "";
  if (v->is_string()) return v->get<std::string>();
  return v->is_null() ? "" : v->dump();
}

// A label for a gnuplot script: control characters become '?' (gp_string
// refuses them), at most 80 characters.
std::string gp_label(std::string s) {
  if (s.size() > 80) s = s.substr(0, 80);
  for (char& c : s)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  return gp_string(s);
}

// Hover text for a figure point: only characters that need no escaping anywhere.
std::string hover_text(std::string s) {
  for (char& c : s) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                    std::string_view(" _.,:=+-()%").find(c) != std::string_view::npos;
    if (!ok) c = '?';
  }
  return s;
}

std::string fmt(double x, const char* f = "%.6g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

// At most `max` bytes of file `p`.
std::string read_prefix(const fs::path& p, std::size_t max) {
  std::ifstream in(p, std::ios::binary);
  std::string s;
  char buf[65536];
  while (s.size() < max) {
    in.read(buf, static_cast<std::streamsize>(std::min(sizeof buf, max - s.size())));
    if (in.gcount() <= 0) break;
    s.append(buf, static_cast<std::size_t>(in.gcount()));
  }
  return s;
}

// A hover text (hover_text: no quotes) as a double-quoted data column.
std::string dat_label_long(const std::string& s) { return "\"" + hover_text(s) + "\""; }

// A string column of a gnuplot data file: double-quoted, with nothing in it
// that could end the quote or the line.
std::string dat_label(std::string s) {
  if (s.size() > 40) s = s.substr(0, 40);
  for (char& c : s)
    if (static_cast<unsigned char>(c) <= 0x20 || c == '"' || c == '\\' || c == 0x7f) c = '_';
  return "\"" + s + "\"";
}

// The folder being reported on; files of the run being published (its output
// set's staging folder) are read first. Remembers every file read, for the
// provenance.
class Folder {
 public:
  Folder(fs::path dir, fs::path staging) : dir_(std::move(dir)), staging_(std::move(staging)) {}
  fs::path path(const std::string& rel) const {
    std::error_code ec;
    if (!staging_.empty() && fs::is_regular_file(staging_ / rel, ec)) return staging_ / rel;
    return dir_ / rel;
  }
  // True for a regular file (or a link to one); absent is false; anything else
  // of that name (a folder, a FIFO, a device, a dangling or looping link) is an
  // error naming it, not a section silently left out.
  bool has(const std::string& rel) const {
    std::error_code ec;
    const fs::path p = path(rel);
    if (fs::is_regular_file(p, ec)) return true;
    std::error_code el;
    const fs::file_status link = fs::symlink_status(p, el);
    if (el || link.type() == fs::file_type::not_found) return false;
    throw ConfigError(p.string(), link.type() == fs::file_type::symlink
                                      ? "a symbolic link that does not lead to a regular file"
                                      : "not a regular file");
  }
  std::optional<json> read(const std::string& rel) {
    if (!has(rel)) return std::nullopt;
    json j = read_json_file(path(rel));
    note(rel);
    return j;
  }
  // Raw text (a CSV or the journal), at most `max` bytes; nullopt if absent or larger.
  std::optional<std::string> raw(const std::string& rel, std::size_t max) {
    if (!has(rel)) return std::nullopt;
    std::error_code ec;
    const auto size = fs::file_size(path(rel), ec);
    if (ec || size > max) return std::nullopt;
    std::string s = read_prefix(path(rel), max);
    read_.push_back({rel, s.size(), fnv1a64_hex(s)});
    return s;
  }
  // The first line of a file (at most 4 KiB), recorded with the file's size and no hash.
  std::optional<std::string> first_line(const std::string& rel) {
    if (!has(rel)) return std::nullopt;
    std::error_code ec;
    const auto size = fs::file_size(path(rel), ec);
    std::string s = read_prefix(path(rel), 4096);
    s = s.substr(0, s.find('\n'));
    read_.push_back({rel, ec ? 0 : static_cast<std::size_t>(size), "(first line only)"});
    return s;
  }
  struct Read {
    std::string rel;
    std::size_t size;
    std::string hash;
  };
  const std::vector<Read>& files_read() const { return read_; }
  /// The files `sub` (the folder NAME/ in this one) read, as NAME/FILE.
  void absorb(const Folder& sub, const std::string& name) {
    for (const Read& r : sub.read_) read_.push_back({name + r.rel, r.size, r.hash});
  }
  const fs::path& dir() const { return dir_; }

 private:
  void note(const std::string& rel) {
    const std::string s = read_prefix(path(rel), kMaxInputBytes);
    read_.push_back({rel, s.size(), fnv1a64_hex(s)});
  }
  fs::path dir_, staging_;
  std::vector<Read> read_;
};

// Figures drawn by gnuplot's svg terminal in a private temporary folder.
class Figures {
 public:
  explicit Figures(bool enabled) : enabled_(enabled && gnuplot_available()) {}
  bool enabled() const { return enabled_; }
  int drawn = 0, missing = 0;

  /// `body` plots from the files `data` (name, content) in the current folder;
  /// returns a <figure> with the inline SVG, or a note that it is missing.
  std::string draw(const std::string& id, const std::string& caption, int w, int h, const std::string& body,
                   const std::vector<std::pair<std::string, std::string>>& data) {
    std::optional<std::string> svg;
    if (enabled_) svg = render(w, h, body, data, id, caption);
    if (!svg) {
      ++missing;
      return "<p class=\"missing\" data-figure=\"" + esc(id) + "\">Figure missing (" + esc(caption) + "): " +
             (enabled_ ? "gnuplot failed to draw it" : "gnuplot is not installed") + ".</p>\n";
    }
    ++drawn;
    return "<figure id=\"" + esc(id) + "\">" + *svg + "<figcaption>" + esc(caption) + "</figcaption></figure>\n";
  }

 private:
  // One pass, into a new string: linear in the size of `s` (replacing in place
  // moved the tail at every match, quadratic for a figure of many points).
  static void replace_all(std::string& s, const std::string& from, const std::string& to) {
    std::string r;
    r.reserve(s.size());
    std::size_t done = 0;
    for (std::size_t pos; (pos = s.find(from, done)) != std::string::npos; done = pos + from.size()) {
      r.append(s, done, pos - done);
      r += to;
    }
    if (done == 0) return;
    r.append(s, done, std::string::npos);
    s = std::move(r);
  }

  // gnuplot's svg made fit for inlining: the prolog dropped, hypertext labels
  // as plain <title> hovers (gnuplot wires them to a script the page does not
  // have), ids made unique to the figure. nullopt if anything active remains.
  static std::optional<std::string> clean(std::string svg, const std::string& id, const std::string& caption) {
    const std::size_t start = svg.find("<svg");
    if (start == std::string::npos) return std::nullopt;
    svg.erase(0, start);
    const std::string ht = "<g onmousemove=\"gnuplot_svg.showHypertext(evt,'";
    const std::string ht_end = "')\" onmouseout=\"gnuplot_svg.hideHypertext()\"><title> </title>";
    {
      std::string r;
      r.reserve(svg.size());
      std::size_t done = 0;
      for (std::size_t pos; (pos = svg.find(ht, done)) != std::string::npos;) {
        const std::size_t end = svg.find(ht_end, pos);
        if (end == std::string::npos) return std::nullopt;
        r.append(svg, done, pos - done);
        r += "<g><title>" + esc(hover_text(svg.substr(pos + ht.size(), end - pos - ht.size()))) + "</title>";
        done = end + ht_end.size();
      }
      r.append(svg, done, std::string::npos);
      svg = std::move(r);
    }
    replace_all(svg, "<title>Gnuplot</title>", "<title>" + esc(caption) + "</title>");
    // gnuplot's own plot titles go, and so does a plot without a key entry,
    // titled with its command ('h.dat' using 1:2): no hover for that. One pass.
    {
      std::string r;
      r.reserve(svg.size());
      std::size_t done = 0;
      for (std::size_t pos; (pos = svg.find("<title>", done)) != std::string::npos;) {
        const std::size_t end = svg.find("</title>", pos);
        if (end == std::string::npos) break;
        const std::string t = svg.substr(pos + 7, end - pos - 7);
        const bool plot_title = t.rfind("gnuplot_plot_", 0) == 0 && t.size() > 13 &&
                                t.find_first_not_of("0123456789", 13) == std::string::npos;
        const bool command_title = !t.empty() && t[0] == '\'' &&
                                   (t.find(".dat' using") != std::string::npos || t.find(".csv' using") != std::string::npos);
        r.append(svg, done, pos - done);
        if (!plot_title && !command_title) r.append(svg, pos, end + 8 - pos);
        done = end + 8;
      }
      r.append(svg, done, std::string::npos);
      svg = std::move(r);
    }
    const std::string p = id + "_";
    replace_all(svg, "id='", "id='" + p);
    replace_all(svg, "id=\"", "id=\"" + p);
    replace_all(svg, "href='#", "href='#" + p);
    replace_all(svg, "href=\"#", "href=\"#" + p);
    replace_all(svg, "url(#", "url(#" + p);
    std::string lower = svg;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    for (const char* bad : {"<script", "javascript:", "<foreignobject", "<image", "href='http", "href=\"http", "@import"})
      if (lower.find(bad) != std::string::npos) return std::nullopt;
    for (std::size_t pos = 0; (pos = lower.find(" on", pos)) != std::string::npos; ++pos) {
      std::size_t k = pos + 3;
      while (k < lower.size() && lower[k] >= 'a' && lower[k] <= 'z') ++k;
      if (k > pos + 3 && k < lower.size() && lower[k] == '=') return std::nullopt;  // an event handler
    }
    return svg;
  }

  // After every plot command of `body` (a line starting "plot ", with its
  // continuation lines), a line printing its plot area in pixels (gnuplot's
  // GPVAL_TERM_XMIN ... YMAX, y from the bottom), unless ddtune_legend is set
  // (a legend-only plot: its key is its content).
  static std::string with_area_prints(const std::string& body) {
    std::string r;
    std::istringstream in(body);
    bool in_plot = false;
    for (std::string line; std::getline(in, line);) {
      r += line + "\n";
      if (!in_plot && line.rfind("plot ", 0) == 0) in_plot = true;
      if (in_plot && (line.empty() || line.back() != '\\')) {
        r += "if (!ddtune_legend) print sprintf('%.2f %.2f %.2f %.2f', GPVAL_TERM_XMIN, GPVAL_TERM_XMAX, "
             "GPVAL_TERM_YMIN, GPVAL_TERM_YMAX)\n";
        in_plot = false;
      }
    }
    return r;
  }

  // The plot areas as invisible rectangles at the end of the SVG (class
  // "plot-area"): what the report's browser test checks text against.
  static std::string with_plot_areas(std::string svg, const std::string& areas, int h) {
    std::string rects;
    std::istringstream in(areas);
    for (std::string line; std::getline(in, line);) {
      std::istringstream l(line);
      double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
      if (!(l >> x0 >> x1 >> y0 >> y1) || !(x1 > x0) || !(y1 > y0)) continue;
      rects += "<rect class=\"plot-area\" x=\"" + fmt(x0, "%.2f") + "\" y=\"" + fmt(h - y1, "%.2f") + "\" width=\"" +
               fmt(x1 - x0, "%.2f") + "\" height=\"" + fmt(y1 - y0, "%.2f") + "\" fill=\"none\" stroke=\"none\"/>";
    }
    const std::size_t end = svg.rfind("</svg>");
    if (end == std::string::npos || rects.empty()) return svg;
    return svg.insert(end, "<g class=\"plot-areas\">" + rects + "</g>\n");
  }

  std::optional<std::string> render(int w, int h, const std::string& body,
                                    const std::vector<std::pair<std::string, std::string>>& data, const std::string& id,
                                    const std::string& caption) {
    std::string templ = (fs::temp_directory_path() / "ddtune-report-XXXXXX").string();
    if (!::mkdtemp(templ.data())) return std::nullopt;
    const fs::path tmp = templ;
    const ExitCleanup cleanup(tmp.string());  // a forced exit removes it too
    std::optional<std::string> result;
    try {
      for (const auto& [name, content] : data) std::ofstream(tmp / name, std::ios::binary) << content;
      std::string s = "set terminal svg size " + std::to_string(w) + "," + std::to_string(h) +
                      " font 'Sans,11' background '#ffffff'\nset output 'figure.svg'\nset termoption noenhanced\n"
                      "set grid\nset print 'areas.txt'\nddtune_legend = 0\n";
      s += with_area_prints(body);
      s += "unset output\nset print\n";
      std::ofstream(tmp / "figure.gp", std::ios::binary) << s;
      const std::string cmd = "cd " + shell_quote(tmp.string()) + " && gnuplot figure.gp >/dev/null 2>&1";
      if (run_shell(cmd) == 0 && fs::exists(tmp / "figure.svg"))
        result = clean(read_prefix(tmp / "figure.svg", std::size_t{64} << 20), id, caption);
      if (result) result = with_plot_areas(std::move(*result), read_prefix(tmp / "areas.txt", 1 << 20), h);
    } catch (const std::exception&) {
      result.reset();
    }
    std::error_code ec;
    fs::remove_all(tmp, ec);
    return result;
  }

  bool enabled_;
};

class Page {
 public:
  Page(Folder& f, Figures& g) : folder(f), figures(g) {}
  Folder& folder;
  Figures& figures;
  std::string body;
  std::vector<std::pair<std::string, std::string>> toc;  // id, title

  std::string where;  ///< "NAME/" for a folder nested in the one reported on
  std::vector<std::pair<std::string, json>> provenances;  ///< (file, its "provenance" object) of every file shown
  void open(const std::string& id, const std::string& title, const std::string& sources) {
    toc.push_back({id, where + title});
    body += "<section id=\"" + id + "\">\n<h2>" + esc(where.empty() ? title : where + ": " + title) +
            "</h2>\n<p class=\"source\">From " + (where.empty() ? std::string() : "<code>" + esc(where) + "</code> ") + sources + ".</p>\n";
  }
  void close() { body += "</section>\n"; }
};

std::string code(const std::string& s) { return "<code>" + esc(s) + "</code>"; }

// ---------------------------------------------------------------- units
// From the tables the configuration and the metrics are defined by
// (core/params.cc, cost/metric_table.h): one source for the units.

template <typename S>
std::string table_unit(const std::string& key) {
  for (const auto& group : field_table<S>())
    for (const auto& f : group.fields)
      if (key == f.name) return f.unit;
  return "";
}
// A robot or motor parameter's unit ("robot" or "motor").
std::string param_unit(const std::string& part, const std::string& key) {
  return part == "robot" ? table_unit<RobotParams>(key) : part == "motor" ? table_unit<MotorParams>(key) : std::string();
}
std::string gain_unit(const std::string& name) { return table_unit<Gains>(name); }
std::string metric_unit(const std::string& name) {
  std::string unit;
  for_each_metric([&](const auto& row) {
    if (name == row.name) unit = row.unit;
  });
  return unit;
}
// "label [unit]", or the label alone for a ratio or a unitless value.
std::string with_unit(const std::string& label, const std::string& unit) {
  return unit.empty() || unit == "-" ? label : label + " [" + unit + "]";
}
// A unit for a table cell: "-" for a ratio (dimensionless), the unit otherwise.
std::string unit_cell(const std::string& unit) { return unit.empty() ? "-" : esc(unit); }

// Rows of an object of objects (key -> {scalar fields}) as a table.
std::string object_table(const json& obj, const std::string& first, const std::vector<std::string>& cols) {
  std::string s = "<table><tr><th>" + esc(first) + "</th>";
  for (const auto& c : cols) s += "<th>" + esc(c) + "</th>";
  s += "</tr>\n";
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    s += "<tr><td>" + esc(it.key()) + "</td>";
    for (const auto& c : cols) s += "<td>" + cell(at(it.value(), c)) + "</td>";
    s += "</tr>\n";
  }
  return s + "</table>\n";
}

std::string gains_row(const std::string& label, const json* g) {
  std::string s = "<tr><td>" + esc(label) + "</td>";
  for (const char* n : Gains::kNames) s += "<td>" + cell(at(g, n)) + "</td>";
  return s + "</tr>\n";
}

std::string gains_header(const std::string& first) {
  std::string s = "<tr><th>" + esc(first) + "</th>";
  for (const char* n : Gains::kNames) s += "<th>" + esc(with_unit(n, gain_unit(n))) + "</th>";
  return s + "</tr>\n";
}

// The requirements (docs/INTERFACE.md: metric, scenario, limit, value, margin, pass).
std::string requirements_html(const json* reqs, const std::string& table_id) {
  if (!reqs || !reqs->is_array() || reqs->empty()) return "<p>No requirements.</p>\n";
  std::string s = "<table id=\"" + table_id + "\" class=\"requirements\"><tr><th>metric</th><th>scenario</th>"
                  "<th>limit</th><th>value</th><th>unit</th><th>margin</th><th>verdict</th></tr>\n";
  for (const json& r : *reqs) {
    const json* p = at(r, "pass");
    const std::string verdict = p && p->is_boolean() ? (p->get<bool>() ? "pass" : "fail") : "unknown";
    // margin: (limit - value) / limit, the fraction of the limit to spare; limit - value for a zero limit.
    std::string margin = "-";
    if (const auto m = number(at(r, "margin")))
      margin = number(at(r, "limit")).value_or(0) == 0 ? fmt(*m, "%+.3g") : fmt(100 * *m, "%+.3g") + " %";
    s += "<tr class=\"req " + verdict + "\"><td>" + cell(at(r, "metric")) + "</td><td>" + cell(at(r, "scenario")) +
         "</td><td>" + cell(at(r, "limit")) + "</td><td>" + cell(at(r, "value")) + "</td><td>" +
         unit_cell(metric_unit(text(at(r, "metric")))) + "</td><td>" + margin +
         "</td><td class=\"verdict\">" + verdict + "</td></tr>\n";
  }
  return s + "</table>\n";
}

std::string verdict_cell(const json* pass) {
  if (!pass || !pass->is_boolean()) return "<td>-</td>";
  return pass->get<bool>() ? "<td class=\"pass\">all pass</td>" : "<td class=\"fail\">some fail</td>";
}

// Most points of one history drawn: a longer one is thinned evenly (its first
// and last points kept), so a figure's size does not grow with the input.
constexpr std::size_t kMaxHistoryPoints = 1500;

// A best-merit history [{evaluations, best_merit}] as gnuplot data rows.
std::string history_rows(const json* h, const json* evaluations, std::vector<std::string>* hovers,
                         const std::string& who) {
  std::string s;
  double last = NAN;
  std::vector<std::pair<double, double>> points;
  if (h && h->is_array())
    for (const json& p : *h) {
      const auto e = number(at(p, "evaluations"));
      const auto m = number(at(p, "best_merit"));
      if (!e || !m || *e < 1 || !std::isfinite(*e) || !std::isfinite(*m)) continue;
      points.emplace_back(*e, *m);
    }
  const std::size_t count = points.size(), keep = std::min(count, kMaxHistoryPoints);
  for (std::size_t k = 0; k < keep; ++k) {
    const auto [e, m] = points[keep == 1 ? 0 : k * (count - 1) / (keep - 1)];
    s += fmt(e) + " " + fmt(m, "%.10g") + "\n";
    if (hovers) hovers->push_back(hover_text(who + ": " + fmt(e, "%.0f") + " evaluations, best merit " + fmt(m, "%.5g")));
    last = m;
  }
  const auto n = number(evaluations);
  if (n && *n >= 1 && std::isfinite(last)) s += fmt(*n) + " " + fmt(last, "%.10g") + "\n";
  return s;
}

// True if every second column of the rows of `dat` is > 0 (a log y axis fits).
bool all_positive(const std::string& dat) {
  std::istringstream in(dat);
  std::string line;
  bool any = false;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::istringstream l(line);
    double x = 0, y = 0;
    if (!(l >> x >> y) || !(y > 0)) return false;
    any = true;
  }
  return any;
}

const char* const kColors = "'#1f77b4 #ff7f0e #2ca02c #d62728 #9467bd #8c564b #e377c2 #7f7f7f #bcbd22 #17becf'";

// ---------------------------------------------------------------- sections

void problem_section(Page& pg, const json* tuned_config, const std::string& robot_source, const json* problem,
                     const std::string& source) {
  std::string sources;
  if (tuned_config) sources = robot_source;
  if (problem) sources += (sources.empty() ? "" : " and ") + code(source) + " (" + code("problem") + ")";
  pg.open("problem", "Robot and problem", sources);
  if (tuned_config) {
    if (const json* d = at(tuned_config, "description")) pg.body += "<p>" + cell(d) + "</p>\n";
    for (const char* part : {"robot", "motor"}) {
      const json* r = at(tuned_config, part);
      if (!r || !r->is_object()) continue;
      pg.body += "<h3>" + std::string(part) + "</h3>\n<table class=\"kv\"><tr><th>parameter</th><th>value</th><th>unit</th></tr>";
      for (auto it = r->begin(); it != r->end(); ++it) {
        const std::string u = param_unit(part, it.key());
        pg.body += "<tr><td>" + esc(it.key()) + "</td><td>" + cell(&it.value(), "%.6g") + "</td><td>" +
                   (it.value().is_boolean() ? std::string() : unit_cell(u)) + "</td></tr>";
      }
      pg.body += "</table>\n";
    }
  }
  if (problem) {
    pg.body += "<h3>Scenarios of the tuning problem</h3>\n<table><tr><th>scenario</th><th>weight</th>"
               "<th>duration [s]</th><th>dt [s]</th><th>cost terms (weight, scale in the metric's unit)</th></tr>\n";
    if (const json* sc = at(problem, "scenarios"); sc && sc->is_array())
      for (const json& s : *sc) {
        std::string terms;
        if (const json* t = at(s, "terms"); t && t->is_object())
          for (auto it = t->begin(); it != t->end(); ++it)
            terms += (terms.empty() ? "" : ", ") + esc(it.key()) + " (" + cell(at(it.value(), "weight")) + ", " +
                     cell(at(it.value(), "scale")) +
                     (metric_unit(it.key()).empty() || metric_unit(it.key()) == "-" ? std::string() : " " + esc(metric_unit(it.key()))) + ")";
        pg.body += "<tr><td>" + cell(at(s, "name")) + "</td><td>" + cell(at(s, "weight")) + "</td><td>" +
                   cell(at(s, "duration")) + "</td><td>" + cell(at(s, "dt")) + "</td><td>" + terms + "</td></tr>\n";
      }
    pg.body += "</table>\n";
    if (const json* c = at(problem, "constraints"); c && c->is_array() && !c->empty()) {
      pg.body += "<h3>Constraints</h3>\n<table><tr><th>metric</th><th>scenario</th><th>max</th><th>unit</th></tr>\n";
      for (const json& x : *c)
        pg.body += "<tr><td>" + cell(at(x, "metric")) + "</td><td>" + cell(at(x, "scenario")) + "</td><td>" +
                   cell(at(x, "max")) + "</td><td>" + unit_cell(metric_unit(text(at(x, "metric")))) + "</td></tr>\n";
      pg.body += "</table>\n";
    }
    pg.body += "<p>Divergence penalty: " + cell(at(problem, "divergence_penalty")) + ".</p>\n";
  }
  pg.close();
}

// The responses of some runs on every scenario of `problem`: per scenario a
// figure (experiments/report/figures.h: path, e_r with the settle limit, v,
// omega, the voltages against V_max) from DIR/responses/STEM_SCENARIO.csv, one
// file per run (label, stem). A section of its own, `id`.
void responses_section(Page& pg, const std::string& id, const std::string& title, const std::string& source,
                       const json* problem, const std::string& dir,
                       const std::vector<std::pair<std::string, std::string>>& runs, const std::string& intro) {
  const json* sc = at(problem, "scenarios");
  if (!sc || !sc->is_array() || sc->empty() || runs.empty()) return;
  pg.open(id, title, source + " and " + code(dir + "responses/RUN_SCENARIO.csv"));
  pg.body += "<p>" + intro + " Per scenario: the path with the target (a marked point when it is fixed; equal axes), "
             "and against time the distance error e_r (log scale, the settle limit r dotted), the linear speed v, the "
             "yaw rate omega, and the applied voltages against +-V_max.</p>\n";
  std::size_t k = 0;
  for (const json& s : *sc) {
    const std::string sn = text(at(s, "name"));
    const std::string fig = "fig-" + id + "-" + std::to_string(k++);
    if (!is_safe_name(sn)) {
      pg.body += "<p class=\"missing\">Scenario " + esc(sn) + ": not a safe file name, so no response files.</p>\n";
      continue;
    }
    ResponseScenario row;
    row.name = sn;
    const json* st = at(s, "stationary_target");
    row.stationary = st && st->is_boolean() && st->get<bool>();
    if (const auto r = number(at(s, "arrival_radius")); r && *r > 0) row.arrival_radius = *r;
    if (const auto v = number(at(s, "V_max")); v && *v > 0) row.v_max = *v;
    std::vector<std::pair<std::string, std::string>> files;
    std::string absent;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      if (!is_safe_name(runs[i].second)) continue;
      const std::string rel = dir + "responses/" + runs[i].second + "_" + sn + ".csv";
      const auto csv = pg.folder.raw(rel, kMaxCsvBytes);
      if (!csv) {
        absent += (absent.empty() ? "" : ", ") + code(rel);
        continue;
      }
      const std::string f = "r" + std::to_string(i) + ".csv";
      files.push_back({f, *csv});
      row.runs.push_back({runs[i].first, f, i == 0});
    }
    if (row.runs.empty()) {
      pg.body += "<p class=\"missing\" data-figure=\"" + fig + "\">Scenario " + esc(sn) + ": no response file (" + absent +
                 ").</p>\n";
      continue;
    }
    std::string caption = sn + ": path, distance error, v, omega and voltages";
    if (!absent.empty()) caption += " (missing: " + absent + ")";
    pg.body += pg.figures.draw(fig, caption, kResponseFigureWidth,
                               response_figure_height(1, row.runs.size(), false), response_figure_commands({row}, ""), files);
  }
  pg.close();
}

// tuning.json (of `tune`, or own_robot/ of `reproduce`): gains, requirements, convergence.
// The gains: start and tuned, the standard errors, the warnings.
void tuning_gains_section(Page& pg, const json& t, const std::string& rel, const std::string& prefix, const std::string& what) {
  pg.open(prefix + "gains", what + "Tuned gains", code(rel));
  pg.body += "<p>Method " + cell(at(t, "method")) + ", " + cell(at(t, "evaluations")) +
             " evaluations (budget " + cell(at(t, "budget")) + ", seed " + cell(at(t, "seed")) +
             "); combined cost " + cell(at(t, "start_cost")) + " at the start gains, " + cell(at(t, "cost")) +
             " at the tuned gains.</p>\n";
  pg.body += "<table id=\"" + prefix + "gains-table\">" + gains_header("gains");
  if (const json* s = at(t, "start_gains")) pg.body += gains_row("start", s);
  pg.body += gains_row("tuned", at(t, "gains"));
  // The auto method's identifiability: relative standard errors of the fitted gains.
  const json* id = at(at(at(t, "details"), "identifiability"), "relative_standard_error");
  const json* names = at(at(at(t, "details"), "identifiability"), "gains");
  if (id && names && id->is_array() && names->is_array() && id->size() == names->size()) {
    std::string s = "<tr><td>relative standard error</td>";
    for (const char* n : Gains::kNames) {
      std::string v = "-";
      for (std::size_t i = 0; i < names->size(); ++i)
        if ((*names)[i].is_string() && (*names)[i].get<std::string>() == n)
          v = number(&(*id)[i]) ? fmt(100 * *number(&(*id)[i]), "%.3g") + " %" : "not available";
      s += "<td>" + v + "</td>";
    }
    pg.body += s + "</tr>\n";
  }
  pg.body += "</table>\n";
  if (!id)
    pg.body += "<p>No standard errors in " + code(rel) +
               " (the auto method records them in details.identifiability).</p>\n";
  if (const json* w = at(t, "warnings"); w && w->is_array() && !w->empty()) {
    pg.body += "<ul class=\"warnings\">";
    for (const json& x : *w) pg.body += "<li>" + cell(&x) + "</li>";
    pg.body += "</ul>\n";
  }
  pg.close();
}

// The verdict and the margins (tuner/analysis/margins.h): fit to deploy or not, and why.
void tuning_verdict_section(Page& pg, const json& t, const std::string& rel, const std::string& prefix, const std::string& what) {
  // The verdict and the margins (tuner/analysis/margins.h): fit to deploy or not, and why.
  if (const json* v = at(t, "verdict"); v && v->is_object()) {
    const json* deploy = at(*v, "deploy");
    const bool ok = deploy && deploy->is_boolean() && deploy->get<bool>();
    pg.open(prefix + "verdict", what + "Verdict and margins", code(rel) + " (" + code("verdict") + ", " + code("margins") + ")");
    pg.body += "<p class=\"verdict\"><span class=\"" + std::string(ok ? "pass\">fit to deploy" : "fail\">not fit to deploy") +
               "</span>: " + cell(at(*v, "text")) + "</p>\n";
    if (const json* m = at(t, "margins"); m && m->is_object()) {
      auto row = [&](const char* name, const std::string& value, const char* unit) {
        pg.body += "<tr><td>" + std::string(name) + "</td><td>" + value + "</td><td>" + unit + "</td></tr>\n";
      };
      pg.body += "<table id=\"" + prefix + "margins-table\"><tr><th>margin</th><th>value</th><th>unit</th></tr>\n";
      if (const json* d = at(*m, "deployed"); d && d->is_boolean() && d->get<bool>()) {
        const auto ms = [&](const char* key) {
          const auto x = number(at(*m, key));
          return x ? fmt(1e3 * *x, "%.3g") : std::string("fails at its own latency");
        };
        row("latency of the deployment", ms("latency_s"), "ms");
        row("delay margin (every latency up to it passes)", ms("delay_margin_s"), "ms");
        const json* twice = at(*m, "passes_at_twice_latency");
        row(("at twice the latency (" + ms("twice_latency_s") + " ms), the margin requirement").c_str(),
            twice && twice->is_boolean() ? (twice->get<bool>() ? "passes" : "fails") : "-", "");
        row("lowest passing rate (latency one period)", cell(at(*m, "lowest_passing_rate_hz")), "Hz");
        row("fresh noise streams passing", cell(at(*m, "noise_seeds_passing")) + " of " + cell(at(*m, "noise_seeds")), "-");
      }
      row("all six gains scaled up to", cell(at(*m, "gain_margin_up")), "x");
      row("all six gains scaled down to", cell(at(*m, "gain_margin_down")), "x");
      pg.body += "</table>\n";
    }
    pg.close();
  }
}

// The requirements at the tuned gains.
void tuning_requirements_section(Page& pg, const json& t, const std::string& rel, const std::string& prefix, const std::string& what) {
  pg.open(prefix + "requirements", what + "Requirements at the tuned gains", code(rel) + " (" + code("requirements") + ")");
  const json* pass = at(t, "requirements_pass");
  pg.body += "<p>Requirements: <span class=\"" +
             std::string(pass && pass->is_boolean() && pass->get<bool>() ? "pass\">all pass" : "fail\">not all pass") +
             "</span>; the margin is the fraction of the limit to spare, (limit - value) / limit (limit - value for a zero "
             "limit), negative when the requirement fails.</p>\n";
  pg.body += requirements_html(at(t, "requirements"), prefix + "requirements-table");
  pg.close();
}

// The tuned gains with the controller sampled at firmware rates (tune's rate_check).
void tuning_rate_section(Page& pg, const json& t, const std::string& rel, const std::string& prefix, const std::string& what) {
  // The tuned gains with the controller sampled at firmware rates (tune's rate_check).
  if (const json* rc = at(t, "rate_check"); rc && rc->is_object()) {
    pg.open(prefix + "rate-check", what + "Controller rate check", code(rel) + " (" + code("rate_check") + ")");
    const json* tuned_for = at(*rc, "tuned_for");
    const auto lowest = number(at(*rc, "lowest_passing_rate_hz"));
    pg.body += "<p>Tuned for " + (number(tuned_for) ? "a controller sampled at " + cell(tuned_for) + " Hz" : std::string("the continuous controller")) +
               ". The same requirements with the controller sampled (zero-order hold) at each rate: " +
               (lowest ? "<span class=\"pass\">they pass down to " + fmt(*lowest) + " Hz</span>"
                       : std::string("<span class=\"fail\">they fail at every rate checked</span>")) +
               " (docs/DEPLOY.md).</p>\n";
    pg.body += "<table id=\"" + prefix + "rate-check-table\"><tr><th>rate [Hz]</th><th>combined cost</th>"
               "<th>requirements</th><th>worst saturated fraction</th></tr>\n";
    if (const json* rates = at(*rc, "rates"); rates && rates->is_array())
      for (const json& r : *rates)
        pg.body += "<tr><td>" + cell(at(r, "rate_hz")) + "</td><td>" + cell(at(r, "cost")) + "</td>" +
                   verdict_cell(at(r, "requirements_pass")) + "<td>" + cell(at(r, "worst_saturation_fraction")) +
                   "</td></tr>\n";
    pg.body += "</table>\n";
    pg.close();
  }
}

// The convergence of the search (its history).
void tuning_convergence_section(Page& pg, const json& t, const std::string& rel, const std::string& prefix, const std::string& what) {
  pg.open(prefix + "tuning-convergence", what + "Convergence of the tuning", code(rel) + " (" + code("history") + ")");
  std::vector<std::string> hovers;
  const std::string rows = history_rows(at(t, "history"), at(t, "evaluations"), &hovers, text(at(t, "method")));
  if (rows.empty()) {
    pg.body += "<p>No history recorded.</p>\n";
  } else {
    std::string hv;
    std::istringstream in(rows);
    std::string line;
    for (std::size_t i = 0; i < hovers.size() && std::getline(in, line); ++i) hv += line + " " + dat_label_long(hovers[i]) + "\n";
    std::string s = "set logscale x\nset xlabel 'cost evaluations'\nset ylabel 'best merit so far'\nset key off\n";
    if (all_positive(rows)) s += "set logscale y\n";
    s += "plot 'h.dat' using 1:2 with steps lw 2 lc rgb '#1f77b4', "
         "'hv.dat' using 1:2:3 with labels hypertext point pt 7 ps 0.7 lc rgb '#1f77b4'\n";
    pg.body += pg.figures.draw(prefix + "fig-tuning-convergence", "Best merit against cost evaluations (hover a point for its values)",
                               900, 420, s, {{"h.dat", rows}, {"hv.dat", hv}});
  }
  pg.close();
}

void tuning_sections(Page& pg, const json& t, const std::string& rel, const std::string& prefix,
                     const std::string& what) {
  tuning_verdict_section(pg, t, rel, prefix, what);
  tuning_gains_section(pg, t, rel, prefix, what);
  const std::string dir = rel.substr(0, rel.size() - std::string("tuning.json").size());
  // The section when the folder has responses (tune writes them; reproduce's own_robot/ has none).
  std::string first;
  if (const json* sc = at(at(t, "problem"), "scenarios"); sc && sc->is_array() && !sc->empty()) first = text(at((*sc)[0], "name"));
  if (is_safe_name(first) && (pg.folder.has(dir + "responses/tuned_" + first + ".csv") ||
                              pg.folder.has(dir + "responses/start_" + first + ".csv")))
    responses_section(pg, prefix + "tuning-responses", what + "Responses: start gains against tuned gains", code(rel),
                      at(t, "problem"), dir, {{"start gains", "start"}, {"tuned gains", "tuned"}},
                      "The start gains (thick grey) and the tuned gains on every scenario of the tuning problem.");
  tuning_requirements_section(pg, t, rel, prefix, what);
  tuning_rate_section(pg, t, rel, prefix, what);
}

// The methods' table; returns their names in order.
std::vector<std::string> comparison_table(Page& pg, const json& c) {
  const json* methods = at(c, "methods");
  pg.open("comparison", "Comparison of methods", code("comparison.json"));
  pg.body += "<p>Every method on the same problem and budget (" + cell(at(c, "budget")) + " evaluations, seed " +
             cell(at(c, "seed")) + "); best: <strong>" + cell(at(c, "best_method")) + "</strong>.</p>\n";
  pg.body += "<table id=\"comparison-table\"><tr><th>method</th><th>combined cost</th><th>merit</th>"
             "<th>evaluations</th><th>evaluations to within 1 % of the best</th><th>requirements</th>";
  for (const char* n : Gains::kNames) pg.body += "<th>" + esc(with_unit(n, gain_unit(n))) + "</th>";
  pg.body += "</tr>\n";
  std::vector<std::string> names;
  if (methods && methods->is_array())
    for (const json& m : *methods) {
      names.push_back(text(at(m, "method")));
      pg.body += "<tr><td>" + cell(at(m, "method")) + "</td><td>" + cell(at(m, "cost")) + "</td><td>" +
                 cell(at(m, "merit")) + "</td><td>" + cell(at(m, "evaluations")) + "</td><td>" +
                 (number(at(m, "evaluations_to_within_1pct")).value_or(-1) < 0 ? std::string("never")
                                                                                : cell(at(m, "evaluations_to_within_1pct"))) +
                 "</td>" + verdict_cell(at(m, "requirements_pass"));
      for (const char* n : Gains::kNames) pg.body += "<td>" + cell(at(at(m, "gains"), n)) + "</td>";
      pg.body += "</tr>\n";
    }
  pg.body += "</table>\n";
  return names;
}

// Convergence and the race, in the open section.
void comparison_convergence(Page& pg, const json& c) {
  const json* methods = at(c, "methods");
  // Convergence: every method's best merit against evaluations, values as hovers.
  std::string dat, hv, titles;
  double lo = INFINITY, start = NAN;
  int blocks = 0;
  if (methods && methods->is_array())
    for (const json& m : *methods) {
      const std::string name = text(at(m, "method"));
      std::vector<std::string> hovers;
      const std::string rows = history_rows(at(m, "history"), at(m, "evaluations"), &hovers, name);
      if (rows.empty()) continue;
      if (const auto x = number(at(m, "merit"))) {
        lo = std::min(lo, *x);
        if (blocks == 0) start = *x;
      }
      dat += rows + "\n\n";
      std::istringstream in(rows);
      std::string line;
      for (std::size_t i = 0; i < hovers.size() && std::getline(in, line); ++i) hv += line + " " + dat_label_long(hovers[i]) + "\n";
      hv += "\n\n";
      titles += (titles.empty() ? "" : ", ") + gp_label(name);
      ++blocks;
    }
  if (blocks > 0) {
    std::string s = "set logscale x\nset key outside right\nset xlabel 'cost evaluations'\n"
                    "set ylabel 'best merit (combined cost) so far'\n";
    if (all_positive(dat))
      s += "set logscale y\n";
    else if (std::isfinite(lo) && std::isfinite(start) && lo > 0 && start > lo)
      s += "set yrange [" + fmt(0.95 * lo) + ":" + fmt(1.5 * start) + "]\n";
    s += "array names[" + std::to_string(blocks) + "] = [" + titles + "]\ncolors = " + kColors + "\n";
    s += "plot for [i=0:" + std::to_string(blocks - 1) +
         "] 'c.dat' index i using 1:2 with steps lw 2 lc rgb word(colors, i % 10 + 1) title names[i+1], \\\n"
         "     for [i=0:" + std::to_string(blocks - 1) +
         "] 'hv.dat' index i using 1:2:3 with labels hypertext point pt 7 ps 0.6 lc rgb word(colors, i % 10 + 1) "
         "notitle\n";
    pg.body += pg.figures.draw("fig-comparison-convergence",
                               "Convergence: best combined cost against evaluations, every method (hover a point for its values)",
                               1000, 480, s, {{"c.dat", dat}, {"hv.dat", hv}});
    // The race: evaluations each method needed to come within 1 % of its best.
    std::string race;
    int k = 0;
    for (const json& m : *methods)
      if (const auto e = number(at(m, "evaluations_to_within_1pct")); e && *e >= 1)
        race += std::to_string(k++) + " " + fmt(*e) + " " + dat_label(text(at(m, "method"))) + "\n";
    if (k > 0) {
      std::string r = "set style fill solid 0.7\nset boxwidth 0.6\nset logscale y\nset key off\n"
                      "set ylabel 'evaluations to within 1 % of the best'\nset xrange [-0.6:" +
                      fmt(k - 0.4) + "]\nset xtics rotate by -30\n";
      r += "plot 'r.dat' using 1:2:xtic(3) with boxes lc rgb '#2ca02c'\n";
      pg.body += pg.figures.draw("fig-comparison-race", "Race: evaluations each method needed to come within 1 % of the best cost of all (methods that never did are left out)",
                                 1000, 380, r, {{"r.dat", race}});
    }
  }
}

void comparison_sections(Page& pg, const json& c) {
  const std::vector<std::string> names = comparison_table(pg, c);
  comparison_convergence(pg, c);
  pg.close();
  std::vector<std::pair<std::string, std::string>> runs;
  for (const std::string& n : names) runs.push_back({n, n});
  responses_section(pg, "responses", "Responses of every method", code("comparison.json"), at(c, "problem"), "", runs,
                    "Every method's gains on every scenario; the first method (" + esc(names.empty() ? "" : names[0]) +
                        ", thick grey) holds the start gains.");
}

void staircase_section(Page& pg, const json& st) {
  pg.open("staircase", "Automated staircase", code("staircase.json"));
  pg.body += "<p>" + std::string(at(st, "literal") && at(st, "literal")->is_boolean() && at(st, "literal")->get<bool>()
                                     ? "The paper's one pass (literal)"
                                     : "Guarded sweeps") +
             "; " + cell(at(st, "evaluations")) + " evaluations; combined cost " + cell(at(st, "start_cost")) +
             " at the start gains, " + cell(at(st, "final_cost")) + " at the final gains.</p>\n";
  pg.body += "<table id=\"staircase-table\"><tr><th>sweep.step</th><th>title</th><th>gains tuned</th>"
             "<th>criterion</th><th>accepted</th><th>cost before</th><th>cost after</th><th>evaluations</th></tr>\n";
  std::string dat;
  int k = 0;
  if (const json* steps = at(st, "steps"); steps && steps->is_array())
    for (const json& s : *steps) {
      std::string gains;
      if (const json* g = at(s, "gains_tuned"); g && g->is_array())
        for (const json& x : *g) gains += (gains.empty() ? "" : ", ") + cell(&x);
      const std::string label = cell(at(s, "sweep")) + "." + cell(at(s, "step"));
      pg.body += "<tr><td>" + label + "</td><td>" + cell(at(s, "title")) + "</td><td>" + gains + "</td><td>" +
                 cell(at(s, "criterion")) + "</td><td>" + cell(at(s, "accepted")) +
                 (at(s, "accepted_because") ? " (" + cell(at(s, "accepted_because")) + ")" : std::string()) + "</td><td>" +
                 cell(at(s, "cost_before")) + "</td><td>" + cell(at(s, "cost_after")) + "</td><td>" +
                 cell(at(s, "evaluations")) + "</td></tr>\n";
      ++k;
      const auto b = number(at(s, "cost_before")), a = number(at(s, "cost_after"));
      if (b && a && *b > 0 && *a > 0)
        dat += std::to_string(k) + " " + dat_label(text(at(s, "sweep")) + "." + text(at(s, "step"))) + " " + fmt(*b, "%.10g") +
               " " + fmt(*a, "%.10g") + "\n";
    }
  pg.body += "</table>\n";
  pg.body += "<table>" + gains_header("gains") + gains_row("start", at(st, "start_gains")) +
             gains_row("final", at(st, "final_gains")) + "</table>\n";
  if (!dat.empty()) {
    std::string s = "set logscale y\nset style fill solid 0.6\nset boxwidth 0.35\nset key outside top center horizontal\n"
                    "set xlabel 'sweep.step'\nset ylabel 'cost of the step''s own criterion'\n"
                    "set xrange [0.5:" + std::to_string(k) + ".5]\n";
    s += "plot 's.dat' using ($1-0.18):3:xtic(2) with boxes title 'before', 's.dat' using ($1+0.18):4 with boxes "
         "title 'after'\n";
    pg.body += pg.figures.draw("fig-staircase", "Each step's criterion before and after its search", 1000, 420, s,
                               {{"s.dat", dat}});
  }
  pg.body += "<h3>Requirements at the final gains</h3>\n" + requirements_html(at(st, "requirements"), "staircase-requirements-table");
  pg.close();
  if (const json* sc = at(at(st, "problem"), "scenarios"); sc && sc->is_array() && !sc->empty() &&
                                                           is_safe_name(text(at((*sc)[0], "name"))) &&
                                                           pg.folder.has("responses/staircase_final_" + text(at((*sc)[0], "name")) + ".csv"))
    responses_section(pg, "staircase-responses", "Responses: start gains against the staircase's final gains",
                      code("staircase.json"), at(st, "problem"), "", {{"start gains", "staircase_start"}, {"final gains", "staircase_final"}},
                      "The start gains (thick grey) and the staircase's final gains on every scenario of the tuning problem.");
}

// Local elasticities, with their figure.
void sensitivity_elasticity(Page& pg, const json* local) {
  // Local elasticities.
  if (const json* el = at(local, "elasticity"); el && el->is_object()) {
    pg.body += "<p>Combined cost " + cell(at(local, "cost")) + " at these gains.</p>\n";
    std::string dat;
    int k = 0;
    for (const char* n : Gains::kNames)
      if (const auto x = number(at(el, n))) dat += std::to_string(k++) + " " + fmt(*x, "%.10g") + " " + dat_label(n) + "\n";
    if (k > 0) {
      std::string s = "set style fill solid 0.7\nset boxwidth 0.6\nset key off\nset xrange [-0.6:" + fmt(k - 0.4) +
                      "]\nset ylabel 'elasticity d ln J / d ln k'\nset xzeroaxis lt -1\n";
      s += "plot 'e.dat' using 1:2:xtic(3) with boxes lc rgb '#1f77b4'\n";
      pg.body += pg.figures.draw("fig-elasticity", "Local elasticity of the combined cost to each gain", 800, 360, s, {{"e.dat", dat}});
    }
    if (const json* na = at(local, "not_available"); na && na->is_object() && !na->empty()) {
      pg.body += "<p>Not available (forward-mode derivatives contradicted by central differences):</p>\n<ul>\n";
      for (const auto& [gain, why] : na->items())
        pg.body += "<li>" + html_escape(gain) + ": " + (why.is_string() ? html_escape(why.get<std::string>()) : "") +
                   "</li>\n";
      pg.body += "</ul>\n";
    }
  }
}

// Gauss-Newton standard errors.
void sensitivity_identifiability(Page& pg, const json* local) {
  // Gauss-Newton standard errors.
  const json* gn = at(local, "gauss_newton");
  if (const json* why = at(gn, "not_available"); why && why->is_string()) {
    pg.body += "<h3>Identifiability (Gauss-Newton)</h3>\n<p>Not available: " + html_escape(why->get<std::string>()) +
               "</p>\n";
    return;
  }
  if (const json* rse = at(gn, "relative_standard_error"); rse && rse->is_array()) {
    const json* g = at(gn, "gains");
    pg.body += "<h3>Identifiability (Gauss-Newton)</h3>\n<table><tr><th>gain</th><th>relative standard error</th></tr>\n";
    for (std::size_t i = 0; i < rse->size(); ++i) {
      const auto x = number(&(*rse)[i]);
      pg.body += "<tr><td>" + (g && g->is_array() && i < g->size() ? cell(&(*g)[i]) : std::to_string(i)) + "</td><td>" +
                 (x ? fmt(100 * *x, "%.3g") + " %" : std::string("not available (not identifiable)")) + "</td></tr>\n";
    }
    pg.body += "</table>\n<p>Condition number " + cell(at(gn, "condition_number")) + ".</p>\n";
  }
}

// One-at-a-time sweeps, with their figure.
void sensitivity_sweeps(Page& pg, const json& sj) {
  // One-at-a-time sweeps.
  if (const json* sw = at(sj, "sweeps"); sw && sw->is_array() && !sw->empty()) {
    std::string dat, titles;
    int blocks = 0;
    for (const json& s : *sw) {
      const json* f = at(s, "factor");
      const json* c = at(s, "cost");
      if (!f || !c || !f->is_array() || !c->is_array() || f->size() != c->size()) continue;
      std::string rows;
      for (std::size_t i = 0; i < f->size(); ++i) {
        const auto x = number(&(*f)[i]), y = number(&(*c)[i]);
        if (x && y && *x > 0 && *y > 0) rows += fmt(*x, "%.10g") + " " + fmt(*y, "%.10g") + "\n";
      }
      if (rows.empty()) continue;
      dat += rows + "\n\n";
      titles += (titles.empty() ? "" : ", ") + gp_label(text(at(s, "gain")));
      ++blocks;
    }
    if (blocks > 0) {
      std::string s = "set logscale xy\nset key outside right\nset xlabel 'gain / analysed gain'\n"
                      "set ylabel 'combined cost'\narray names[" + std::to_string(blocks) + "] = [" + titles + "]\n";
      s += "plot for [i=0:" + std::to_string(blocks - 1) + "] 'w.dat' index i using 1:2 with linespoints lw 2 pt 7 ps 0.5 "
           "title names[i+1]\n";
      pg.body += pg.figures.draw("fig-sweeps", "One-at-a-time sweeps: combined cost against each gain's factor", 900, 420, s,
                                 {{"w.dat", dat}});
    }
  }
}

// Sobol indices with their bootstrap intervals, and Morris.
void sensitivity_global(Page& pg, const json& sj) {
  // Sobol indices with their bootstrap intervals, and Morris.
  const json* global = at(sj, "global");
  if (const json* ind = at(at(global, "sobol"), "indices"); ind && ind->is_object()) {
    pg.body += "<h3>Sobol indices</h3>\n<p>Output " + cell(at(global, "output")) + " on scenario " +
               cell(at(global, "scenario")) + "; sampling " + cell(at(global, "sampling")) + ".</p>\n";
    pg.body += "<table id=\"sobol-table\"><tr><th>gain</th><th>first order</th><th>interval</th><th>total</th><th>interval</th></tr>\n";
    std::string dat;
    int k = 0;
    for (auto it = ind->begin(); it != ind->end(); ++it) {
      const json& v = it.value();
      const json* fi = at(v, "first_interval");
      const json* ti = at(v, "total_interval");
      pg.body += "<tr><td>" + esc(it.key()) + "</td><td>" + cell(at(v, "first"), "%.3g") + "</td><td>" + cell(fi, "%.3g") +
                 "</td><td>" + cell(at(v, "total"), "%.3g") + "</td><td>" + cell(ti, "%.3g") + "</td></tr>\n";
      const auto f = number(at(v, "first")), t = number(at(v, "total"));
      const auto lohi = [](const json* iv, double x) {
        if (iv && iv->is_array() && iv->size() == 2) {
          const auto a = number(&(*iv)[0]), b = number(&(*iv)[1]);
          if (a && b) return fmt(*a, "%.6g") + " " + fmt(*b, "%.6g");
        }
        return fmt(x, "%.6g") + " " + fmt(x, "%.6g");
      };
      if (f && t)
        dat += std::to_string(k++) + " " + fmt(*f, "%.6g") + " " + lohi(fi, *f) + " " + fmt(*t, "%.6g") + " " + lohi(ti, *t) +
               " " + dat_label(it.key()) + "\n";
    }
    pg.body += "</table>\n";
    if (k > 0) {
      std::string s = "set style fill solid 0.6\nset boxwidth 0.35\nset key outside top center horizontal\nset xrange [-0.6:" +
                      fmt(k - 0.4) + "]\nset ylabel 'Sobol index'\nset xzeroaxis lt -1\n";
      s += "plot 'b.dat' using ($1-0.18):2:xtic(9) with boxes lc rgb '#1f77b4' title 'first order', \\\n"
           "     'b.dat' using ($1-0.18):2:3:4 with yerrorbars lc rgb 'black' pt 0 notitle, \\\n"
           "     'b.dat' using ($1+0.18):5 with boxes lc rgb '#ff7f0e' title 'total', \\\n"
           "     'b.dat' using ($1+0.18):5:6:7 with yerrorbars lc rgb 'black' pt 0 notitle\n";
      pg.body += pg.figures.draw("fig-sobol", "Sobol first-order and total indices with bootstrap intervals", 900, 400, s,
                                 {{"b.dat", dat}});
    }
  }
  if (const json* mo = at(at(global, "morris"), "effects"); mo && mo->is_object()) {
    std::vector<std::string> cols;
    for (auto it = mo->begin(); it != mo->end(); ++it)
      if (it.value().is_object())
        for (auto f = it.value().begin(); f != it.value().end(); ++f)
          if (std::find(cols.begin(), cols.end(), f.key()) == cols.end()) cols.push_back(f.key());
    pg.body += "<h3>Morris elementary effects</h3>\n" + object_table(*mo, "gain", cols);
  }
}

// Robustness over robot-parameter samples, with the histogram of costs.
void sensitivity_robustness(Page& pg, const json& sj) {
  // Robustness over robot-parameter samples.
  if (const json* r = at(sj, "robustness"); r && r->is_object()) {
    pg.body += "<h3>Robustness over " + cell(at(r, "samples")) + " robot-parameter samples</h3>\n<table class=\"kv\">";
    for (const char* k : {"nominal_cost", "mean", "stddev", "worst", "cvar_alpha", "cvar", "diverged_fraction",
                          "missed_arrival_fraction", "main_driver"})
      if (const json* v = at(r, k)) pg.body += "<tr><td>" + std::string(k) + "</td><td>" + cell(v) + "</td></tr>";
    if (const json* q = at(r, "quantiles"); q && q->is_object()) {
      std::vector<std::pair<double, std::string>> keys;  // p5, p25, ... in numeric order
      for (auto it = q->begin(); it != q->end(); ++it)
        keys.push_back({std::strtod(it.key().c_str() + (it.key().empty() ? 0 : 1), nullptr), it.key()});
      std::sort(keys.begin(), keys.end());
      for (const auto& [n, k] : keys)
        pg.body += "<tr><td>quantile " + esc(k) + "</td><td>" + cell(at(q, k)) + "</td></tr>";
    }
    pg.body += "</table>\n";
    std::vector<double> costs;
    if (const json* cs = at(r, "cost_samples"); cs && cs->is_array())
      for (const json& c : *cs)
        if (const auto x = number(&c)) costs.push_back(*x);
    if (costs.size() >= 2) {
      const auto [lo, hi] = std::minmax_element(costs.begin(), costs.end());
      const double w = *hi > *lo ? (*hi - *lo) / 20 : 1;
      std::string dat;
      for (double c : costs) dat += fmt(c, "%.10g") + "\n";
      std::string s = "set style fill solid 0.6\nset key off\nset xlabel 'combined cost'\nset ylabel 'samples'\n";
      s += "w = " + fmt(w, "%.10g") + "\nlo = " + fmt(*lo, "%.10g") + "\nbin(x) = lo + w * (floor((x - lo) / w) + 0.5)\n";
      s += "set boxwidth w * 0.9\nplot 'r.dat' using (bin($1)):(1.0) smooth frequency with boxes lc rgb '#9467bd'\n";
      pg.body += pg.figures.draw("fig-robustness", "Combined cost over the robot-parameter samples", 800, 360, s,
                                 {{"r.dat", dat}});
    }
  }
}

void sensitivity_section(Page& pg, const json& sj) {
  pg.open("sensitivity", "Sensitivity", code("sensitivity.json"));
  pg.body += "<table>" + gains_header("gains") + gains_row("analysed", at(sj, "gains")) + "</table>\n";
  const json* local = at(sj, "local");
  sensitivity_elasticity(pg, local);
  sensitivity_identifiability(pg, local);
  sensitivity_sweeps(pg, sj);
  sensitivity_global(pg, sj);
  sensitivity_robustness(pg, sj);
  pg.close();
}

void pareto_section(Page& pg, const json& p) {
  pg.open("pareto", "Pareto front", code("pareto.json"));
  const json* front = at(p, "front");
  if (!front || !front->is_array() || front->empty() || !(*front)[0].is_object()) {
    pg.body += "<p>" + code("pareto.json") + " holds no " + code("front") +
               " array of points that this version of the report can show.</p>\n";
    pg.close();
    return;
  }
  std::vector<std::string> cols, numeric;
  for (auto it = (*front)[0].begin(); it != (*front)[0].end(); ++it) {
    if (it.value().is_object() || it.value().is_array()) continue;
    cols.push_back(it.key());
    if (it.value().is_number()) numeric.push_back(it.key());
  }
  std::string s = "<table id=\"pareto-table\"><tr>";
  for (const auto& c : cols) s += "<th>" + esc(c) + "</th>";
  s += "</tr>\n";
  std::string dat, hv;
  std::size_t n = 0;
  for (const json& pt : *front) {
    if (++n > 500) break;
    s += "<tr>";
    for (const auto& c : cols) s += "<td>" + cell(at(pt, c)) + "</td>";
    s += "</tr>\n";
    if (numeric.size() >= 2) {
      const auto x = number(at(pt, numeric[0])), y = number(at(pt, numeric[1]));
      if (x && y) hv += fmt(*x, "%.10g") + " " + fmt(*y, "%.10g") + " " +
                        dat_label_long(hover_text(numeric[0] + " " + fmt(*x, "%.5g") + ", " + numeric[1] + " " + fmt(*y, "%.5g"))) + "\n";
    }
  }
  pg.body += s + "</table>\n";
  if (!hv.empty()) {
    std::string g = "set key off\nset xlabel " + gp_label(numeric[0]) + "\nset ylabel " + gp_label(numeric[1]) + "\n";
    g += "plot 'p.dat' using 1:2:3 with labels hypertext point pt 7 ps 1 lc rgb '#d62728'\n";
    pg.body += pg.figures.draw("fig-pareto", "Pareto front (hover a point for its values)", 800, 500, g, {{"p.dat", hv}});
  }
  pg.close();
}

// `ddtune identify`'s identification.json: whether it converged, the
// warnings, the estimates with their standard errors (or why not), what the
// log cannot pin down, and the errors per signal.
void identification_section(Page& pg, const json& id) {
  pg.open("identification", "Identified robot parameters", code("identification.json"));
  const json* conv = at(id, "converged");
  const bool ok = conv && conv->is_boolean() && conv->get<bool>();
  pg.body += "<p class=\"verdict\"><span class=\"" + std::string(ok ? "pass\">converged" : "fail\">did not converge") +
             "</span>: " +
             (ok ? std::string("identified_robot.json in this folder is ready for ") + code("ddtune tune")
                 : esc(text(at(id, "message"))) + "; no identified_robot.json was written") +
             "</p>\n";
  if (const json* w = at(id, "warnings"); w && w->is_array() && !w->empty()) {
    pg.body += "<ul class=\"warnings\">\n";
    for (const json& x : *w) pg.body += "<li class=\"fail\">" + esc(text(&x)) + "</li>\n";
    pg.body += "</ul>\n";
  }
  if (const json* est = at(id, "estimates"); est && est->is_object()) {
    pg.body += "<table id=\"identification-table\"><tr><th>parameter</th><th>estimate</th><th>standard error</th>"
               "<th>unit</th><th>guess</th><th>95 % interval</th><th>identifiable</th></tr>\n";
    for (auto it = est->begin(); it != est->end(); ++it) {
      const json& e = it.value();
      const json* se = at(e, "standard_error");
      std::string why = text(at(e, "standard_error_not_available"));
      if (why.empty()) why = "see below";
      const std::string se_cell = number(se) ? cell(se) : "not available: " + esc(why);
      std::string interval = "-";
      if (const json* iv = at(e, "interval_95"); iv && iv->is_array() && iv->size() == 2)
        interval = cell(&(*iv)[0], "%.6g") + " to " + cell(&(*iv)[1], "%.6g");
      pg.body += "<tr><td>" + esc(it.key()) + "</td><td>" + cell(at(e, "value"), "%.6g") + "</td><td>" + se_cell +
                 "</td><td>" + cell(at(e, "unit")) + "</td><td>" + cell(at(e, "guess"), "%.6g") + "</td><td>" + interval +
                 "</td><td>" + cell(at(e, "identifiable")) + "</td></tr>\n";
    }
    pg.body += "</table>\n";
    for (auto it = est->begin(); it != est->end(); ++it)
      if (const json* note = at(it.value(), "note"); note && note->is_string())
        pg.body += "<p>" + esc(it.key()) + ": " + esc(note->get<std::string>()) + ".</p>\n";
  }
  if (const json* un = at(id, "not_identifiable"); un && un->is_array() && !un->empty()) {
    pg.body += "<h3>What the log cannot pin down</h3>\n<ul>\n";
    for (const json& u : *un) pg.body += "<li>" + esc(text(at(u, "why"))) + "</li>\n";
    pg.body += "</ul>\n";
  }
  if (const json* noise = at(id, "noise"); noise && noise->is_object()) {
    pg.body += "<table id=\"identification-signals\"><tr><th>signal</th><th>noise level</th><th>RMS error, fitted</th>"
               "<th>RMS error, the guess</th><th>RMS error, held out</th></tr>\n";
    for (auto it = noise->begin(); it != noise->end(); ++it)
      pg.body += "<tr><td>" + esc(it.key()) + "</td><td>" + cell(&it.value()) + "</td><td>" +
                 cell(at(at(id, "residual_rms"), it.key())) + "</td><td>" + cell(at(at(id, "residual_rms_guess"), it.key())) +
                 "</td><td>" + cell(at(at(id, "holdout_rms"), it.key())) + "</td></tr>\n";
    pg.body += "</table>\n<p>The figures " + code("identification.png") + " and " + code("identification_residuals.png") +
               " in this folder show each signal measured against the model.</p>\n";
  }
  // Each logged signal measured against the identified model, from identification.csv.
  if (const auto csv = pg.folder.raw("identification.csv", kMaxCsvBytes)) {
    const std::string header = csv->substr(0, csv->find('\n'));
    static const std::pair<const char*, const char*> kSignals[] = {
        {"x", "m"}, {"y", "m"}, {"phi", "rad"}, {"v", "m/s"}, {"omega", "rad/s"},
        {"i_r", "A"}, {"i_l", "A"}, {"w_r", "rad/s"}, {"w_l", "rad/s"}};
    std::vector<std::pair<std::string, std::string>> present;
    for (const auto& [name, unit] : kSignals)
      if (("," + header + ",").find("," + std::string(name) + "_measured,") != std::string::npos) present.push_back({name, unit});
    if (!present.empty()) {
      const int cols = present.size() > 4 ? 3 : present.size() > 1 ? 2 : 1;
      const int rows = static_cast<int>((present.size() + static_cast<std::size_t>(cols) - 1) / static_cast<std::size_t>(cols));
      std::string g = "set datafile separator ','\nunset key\nset xlabel 't [s]'\n";
      if (const auto h = number(at(at(id, "log"), "holdout_from_s")))
        g += "set arrow 1 from " + fmt(*h) + ", graph 0 to " + fmt(*h) + ", graph 1 nohead dt 3 lw 2 lc rgb '#d62728'\n";
      g += "set multiplot layout " + std::to_string(rows) + "," + std::to_string(cols) + "\n";
      for (const auto& [name, unit] : present)
        g += "set title " + gp_string(name) + "\nset ylabel " + gp_string(name + " [" + unit + "]") + "\nplot 'i.csv' using 't':'" +
             name + "_measured' with lines lw 1 lc rgb '#8c8c8c', 'i.csv' using 't':'" + name +
             "_simulated' with lines lw 1.5 lc rgb '#1f77b4'\n";
      g += "unset multiplot\n";
      pg.body += pg.figures.draw("fig-identification",
                                 "Each logged signal: measured (grey) against the identified model (blue); the held-out part "
                                 "starts at the dotted red line",
                                 1200, 300 * rows, g, {{"i.csv", *csv}});
    }
  }
  pg.close();
}

// `ddtune identify --design`'s design.json: the predicted standard errors.
void design_section(Page& pg, const json& d) {
  pg.open("design", "Excitation to record", code("design.json"));
  pg.body += "<p>" + cell(at(d, "seconds")) + " s at " + cell(at(d, "rate_hz")) + " Hz (" + code("excitation.csv") +
             "), the best of " + cell(at(d, "candidates")) + " candidates; peak speed " + cell(at(d, "peak_speed")) +
             " m/s, peak yaw rate " + cell(at(d, "peak_yaw_rate")) + " rad/s.</p>\n";
  if (const json* pr = at(d, "predicted"); pr && pr->is_object()) {
    pg.body += "<table id=\"design-table\"><tr><th>parameter</th><th>value</th><th>predicted standard error</th>"
               "<th>unit</th></tr>\n";
    for (auto it = pr->begin(); it != pr->end(); ++it) {
      const json* se = at(it.value(), "standard_error");
      pg.body += "<tr><td>" + esc(it.key()) + "</td><td>" + cell(at(it.value(), "value"), "%.6g") + "</td><td>" +
                 (number(se) ? cell(se) : std::string("not available: the excitation does not excite it")) + "</td><td>" +
                 cell(at(it.value(), "unit")) + "</td></tr>\n";
    }
    pg.body += "</table>\n";
  }
  if (const json* un = at(d, "not_identifiable"); un && un->is_array() && !un->empty()) {
    pg.body += "<ul>\n";
    for (const json& u : *un) pg.body += "<li>" + esc(text(at(u, "why"))) + "</li>\n";
    pg.body += "</ul>\n";
  }
  pg.close();
}

void paper_section(Page& pg, const std::optional<json>& pe, const std::optional<json>& cal) {
  std::string sources;
  if (pe) sources = code("paper_experiments.json") + " (and " + code("NAME/trajectory.csv") + " for the paths)";
  if (cal) sources += (sources.empty() ? "" : " and ") + code("calibration.json");
  pg.open("paper", "The paper's experiments", sources);
  if (pe) {
    if (const json* all = at(*pe, "paper_experiments"); all && all->is_object()) {
      pg.body += "<table id=\"paper-table\"><tr><th>experiment</th><th>description</th><th>arrival [s]</th>"
                 "<th>final error [m]</th><th>RMS error [m]</th><th>peak v [m/s]</th><th>peak omega [rad/s]</th>"
                 "<th>peak torque [N m]</th><th>saturated fraction</th></tr>\n";
      for (auto it = all->begin(); it != all->end(); ++it) {
        const json* m = at(it.value(), "metrics");
        pg.body += "<tr><td>" + esc(it.key()) + "</td><td>" + cell(at(it.value(), "description")) + "</td>";
        for (const char* k : {"arrival_time", "final_error", "rms_error", "peak_speed", "peak_yaw_rate", "peak_torque",
                              "saturation_fraction"})
          pg.body += "<td>" + cell(at(m, k), "%.3g") + "</td>";
        pg.body += "</tr>\n";
      }
      pg.body += "</table>\n";
    }
    if (const json* ic = at(*pe, "integrator_init_check"); ic && ic->is_object()) {
      pg.body += "<p>" + cell(at(ic, "description")) + "</p>\n<table><tr><th>integrator_init</th><th>pairs that arrive</th>"
                 "<th>best final error [m]</th></tr>\n";
      for (const char* k : {"zero", "derivative_consistent"})
        if (const json* v = at(ic, k))
          pg.body += "<tr><td>" + std::string(k) + "</td><td>" + cell(at(v, "arrived")) + "</td><td>" +
                     cell(at(v, "best_final_error"), "%.3g") + "</td></tr>\n";
      pg.body += "</table>\n";
    }
  }
  // Paths of the three experiments, from NAME/trajectory.csv.
  if (const json* all = pe ? at(*pe, "paper_experiments") : nullptr; all && all->is_object()) {
    std::vector<std::pair<std::string, std::string>> files;
    std::string plots;
    for (auto it = all->begin(); it != all->end(); ++it) {
      if (!is_safe_name(it.key())) continue;
      const auto csv = pg.folder.raw(it.key() + "/trajectory.csv", kMaxCsvBytes);
      if (!csv) continue;
      const std::string f = "p" + std::to_string(files.size()) + ".csv";
      files.push_back({f, *csv});
      plots += "set title " + gp_label(it.key()) + "\nplot " + gp_string(f) +
               " using 'x_T':'y_T' with lines dt 2 lw 2 lc rgb '#d62728' title 'target', " + gp_string(f) +
               " using 'x':'y' with lines lw 2 lc rgb '#1f77b4' title 'robot'\n";
    }
    if (!files.empty()) {
      std::string s = "set datafile separator ','\nset key below\nset xlabel 'x [m]'\nset ylabel 'y [m]'\n"
                      "set multiplot layout 1," + std::to_string(files.size()) + "\n" + plots + "unset multiplot\n";
      pg.body += pg.figures.draw("fig-paper-paths", "Paths of the paper's experiments (from NAME/trajectory.csv)",
                                 1200, 420, s, files);
    }
  }
  if (cal && cal->is_object()) {
    // One row per integrator_init fitted, and the paper's reported values.
    json rows = json::object();
    for (auto it = cal->begin(); it != cal->end(); ++it)
      if (it.value().is_object() && (at(it.value(), "KP_tau") || it.key() == "targets"))
        rows[it.key() == "targets" ? std::string("paper's report (targets)") : it.key()] = it.value();
    if (!rows.empty())
      pg.body += "<h3>Calibration of KP_tau, KI_tau against the paper's report</h3>\n" +
                 object_table(rows, "integrator_init",
                              {"KP_tau", "KI_tau", "arrival_time", "final_error", "peak_speed", "peak_yaw_rate",
                               "peak_torque", "misfit"});
    if (const json* n = at(*cal, "notes"); n && n->is_string()) pg.body += "<p>" + cell(n) + "</p>\n";
  }
  pg.close();
}

// metrics.json and trajectory.csv of `ddtune simulate`: the run's metrics with
// their units and its response figure.
void simulate_section(Page& pg, const json& m) {
  pg.open("simulation", "Simulated run", code("metrics.json") + " and " + code("trajectory.csv"));
  pg.body += "<table id=\"simulation-table\"><tr><th>metric</th><th>value</th><th>unit</th></tr>\n";
  for_each_metric([&](const auto& row) {
    if (const json* v = at(m, row.name))
      pg.body += "<tr><td>" + std::string(row.name) + "</td><td>" + (v->is_null() ? std::string("null (does not apply, or never)") : cell(v, "%.6g")) +
                 "</td><td>" + unit_cell(row.unit) + "</td></tr>\n";
  });
  if (const json* d = at(m, "diverged")) pg.body += "<tr><td>diverged</td><td>" + cell(d) + "</td><td></td></tr>\n";
  pg.body += "</table>\n";
  if (const auto csv = pg.folder.raw("trajectory.csv", kMaxCsvBytes)) {
    // A fixed target: x_T and y_T the same on the first and the last row.
    bool stationary = false;
    {
      std::istringstream in(*csv);
      std::string header, first, line, last;
      std::getline(in, header);
      std::getline(in, first);
      while (std::getline(in, line))
        if (!line.empty()) last = line;
      const auto cols = [](const std::string& l) {
        std::vector<std::string> c;
        std::string x;
        std::istringstream ls(l);
        while (std::getline(ls, x, ',')) c.push_back(x);
        return c;
      };
      const auto h = cols(header), a = cols(first), b = cols(last.empty() ? first : last);
      const auto ix = std::find(h.begin(), h.end(), "x_T"), iy = std::find(h.begin(), h.end(), "y_T");
      if (ix != h.end() && iy != h.end()) {
        const auto i = static_cast<std::size_t>(ix - h.begin()), j = static_cast<std::size_t>(iy - h.begin());
        stationary = i < a.size() && j < a.size() && i < b.size() && j < b.size() && a[i] == b[i] && a[j] == b[j];
      }
    }
    ResponseScenario row;
    row.name = "the run";
    row.stationary = stationary;
    row.runs = {{"robot", "t.csv", false}};
    pg.body += pg.figures.draw("fig-simulation", "The run: path, distance error, v, omega and voltages (trajectory.csv)",
                               kResponseFigureWidth, response_figure_height(1, 1, false), response_figure_commands({row}, ""),
                               {{"t.csv", *csv}});
  }
  pg.close();
}

// rate_check.json of `ddtune rate-check` or `ddtune export`.
void rate_check_file_section(Page& pg, const json& rc) {
  pg.open("rate-check-file", "Rate check of the gains", code("rate_check.json"));
  const auto lowest = number(at(rc, "lowest_passing_rate_hz"));
  pg.body += "<p>The tuning problem's requirements with the controller sampled (zero-order hold) at each rate: " +
             (lowest ? "<span class=\"pass\">they pass down to " + fmt(*lowest) + " Hz</span>"
                     : std::string("<span class=\"fail\">they fail at every rate checked</span>")) +
             " (docs/DEPLOY.md).</p>\n";
  pg.body += "<table><tr>" + gains_header("gains").substr(4) + gains_row("checked", at(rc, "gains")) + "</table>\n";
  pg.body += "<table id=\"rate-check-file-table\"><tr><th>rate [Hz]</th><th>combined cost</th><th>requirements</th>"
             "<th>worst saturated fraction</th><th>peak command [V]</th></tr>\n";
  const auto row = [&](const std::string& label, const json& r) {
    pg.body += "<tr><td>" + label + "</td><td>" + cell(at(r, "cost")) + "</td>" + verdict_cell(at(r, "requirements_pass")) +
               "<td>" + cell(at(r, "worst_saturation_fraction")) + "</td><td>" + cell(at(r, "peak_command")) + "</td></tr>\n";
  };
  if (const json* c = at(rc, "configured"); c && c->is_object()) row("as configured", *c);
  if (const json* rates = at(rc, "rates"); rates && rates->is_array())
    for (const json& r : *rates) row(cell(at(r, "rate_hz")), r);
  pg.body += "</table>\n";
  pg.close();
}

// export_report.json of `ddtune export`.
void export_section(Page& pg, const json& e) {
  pg.open("export", "Exported controller", code("export_report.json"));
  pg.body += "<p>Generated for " + cell(at(e, "rate_hz")) + " Hz (period " + cell(at(e, "period_s")) +
             " s); at that rate the requirements " +
             (at(e, "passes_at_rate") && at(e, "passes_at_rate")->is_boolean() && at(e, "passes_at_rate")->get<bool>()
                  ? std::string("<span class=\"pass\">pass</span>")
                  : std::string("<span class=\"fail\">fail</span>")) +
             "; peak command " + cell(at(e, "peak_command")) + " V, saturated fraction " + cell(at(e, "saturated_fraction")) +
             ".</p>\n";
  pg.body += "<table>" + gains_header("gains") + gains_row("exported", at(e, "gains")) + "</table>\n";
  if (const json* f = at(e, "files"); f && f->is_array()) {
    pg.body += "<p>Files:";
    for (const json& x : *f) pg.body += " " + code(text(&x));
    pg.body += " (node " + cell(at(e, "node_name")) + ").</p>\n";
  }
  if (const json* w = at(e, "warnings"); w && w->is_array() && !w->empty()) {
    pg.body += "<ul class=\"warnings\">";
    for (const json& x : *w) pg.body += "<li>" + cell(&x) + "</li>";
    pg.body += "</ul>\n";
  }
  pg.close();
}

// ---------------------------------------------------------------- verdicts

struct Verdict {
  std::string source;  ///< the file it comes from
  std::string label;   ///< "Fit to deploy", "Not fit to deploy", "Not judged", ...
  std::string cls;     ///< "pass", "fail" or "neutral"
  std::string text;    ///< why
};

// A verdict object {deploy, text} (tuning.json, staircase.json, comparison.json, rate_check.json, export_report.json).
std::optional<Verdict> verdict_object(const json& j, const std::string& source) {
  const json* v = at(j, "verdict");
  if (!v || !v->is_object()) return std::nullopt;
  const json* d = at(*v, "deploy");
  const bool fit = d && d->is_boolean() && d->get<bool>();
  const std::string t = text(at(*v, "text"));
  const bool judged = t.find("NOT judged") == std::string::npos && t.find("NOT decided") == std::string::npos;
  return Verdict{source, fit ? "Fit to deploy" : judged ? "Not fit to deploy" : "Not judged fit to deploy",
                 fit ? "pass" : judged ? "fail" : "neutral", t};
}

// From the requirements alone (a file without a verdict: reproduce's own robot, older files).
Verdict requirements_verdict(const json* pass, const std::string& source, const std::string& what) {
  const bool ok = pass && pass->is_boolean() && pass->get<bool>();
  if (!ok) return {source, "Not fit to deploy", "fail", what + ": some requirements fail"};
  return {source, "Not judged fit to deploy", "neutral",
          what + ": the requirements pass, but no margins were checked (tune judges them for the robot's deployment)"};
}

}  // namespace

std::string identification_verdict(const nlohmann::json& id, bool& fit) {
  const json* conv = at(id, "converged");
  fit = conv && conv->is_boolean() && conv->get<bool>();
  if (!fit) return "NOT fit for tuning: the fit did not converge (" + text(at(id, "message")) + "); no identified_robot.json";
  std::size_t determined = 0, all = 0;
  if (const json* est = at(id, "estimates"); est && est->is_object())
    for (auto it = est->begin(); it != est->end(); ++it) {
      ++all;
      if (number(at(it.value(), "standard_error"))) ++determined;
    }
  std::string s = "identified_robot.json is fit for tuning: the fit converged; " + std::to_string(determined) + " of " +
                  std::to_string(all) + " parameters determined by the log";
  if (determined < all) s += " (the others stay at the guess: see not_identifiable)";
  const json* w = at(id, "warnings");
  if (w && w->is_array() && !w->empty()) {
    fit = false;
    s += "; but " + std::to_string(w->size()) + " warning" + (w->size() == 1 ? "" : "s") + " (" + text(&(*w)[0]) + (w->size() > 1 ? "; ..." : "") + ")";
  }
  return s;
}

namespace {

// The verdicts of the files of one folder, most decisive first.
std::vector<Verdict> folder_verdicts(Folder& f, const std::string& where) {
  std::vector<Verdict> out;
  const auto src = [&](const std::string& rel) { return where + rel; };
  const auto read = [&](const std::string& rel) -> std::optional<json> {
    try {
      return f.has(rel) ? std::optional<json>(read_json_file(f.path(rel))) : std::nullopt;
    } catch (const ConfigError&) {
      return std::nullopt;  // the section reports the error
    }
  };
  if (const auto t = read("tuning.json")) {
    if (auto v = verdict_object(*t, src("tuning.json")))
      out.push_back(*v);
    else
      out.push_back(requirements_verdict(at(*t, "requirements_pass"), src("tuning.json"), "the tuned gains"));
  }
  if (const auto c = read("comparison.json")) {
    if (auto v = verdict_object(*c, src("comparison.json"))) {
      out.push_back(*v);
    } else {
      const json* pass = nullptr;
      if (const json* m = at(*c, "methods"); m && m->is_array())
        for (const json& x : *m)
          if (text(at(x, "method")) == text(at(*c, "best_method"))) pass = at(x, "requirements_pass");
      out.push_back(requirements_verdict(pass, src("comparison.json"), "the best method (" + text(at(*c, "best_method")) + ")"));
    }
  }
  if (const auto st = read("staircase.json")) {
    if (auto v = verdict_object(*st, src("staircase.json")))
      out.push_back(*v);
    else
      out.push_back(requirements_verdict(at(*st, "requirements_pass"), src("staircase.json"), "the staircase's final gains"));
  }
  if (const auto e = read("export_report.json"))
    if (auto v = verdict_object(*e, src("export_report.json"))) out.push_back(*v);
  if (!f.has("export_report.json"))
    if (const auto rc = read("rate_check.json")) {
      if (auto v = verdict_object(*rc, src("rate_check.json"))) {
        out.push_back(*v);
      } else {
        const auto lowest = number(at(*rc, "lowest_passing_rate_hz"));
        out.push_back(lowest ? Verdict{src("rate_check.json"), "Not judged fit to deploy", "neutral",
                                       "the requirements pass sampled down to " + fmt(*lowest) + " Hz; no margins were checked"}
                             : Verdict{src("rate_check.json"), "Not fit to deploy", "fail", "the requirements fail at every rate checked"});
      }
    }
  if (const auto id = read("identification.json")) {
    bool fit = false;
    const std::string t = identification_verdict(*id, fit);
    const json* conv = at(*id, "converged");
    const bool converged = conv && conv->is_boolean() && conv->get<bool>();
    out.push_back({src("identification.json"), fit ? "Model fit for tuning" : converged ? "Model fit for tuning, with warnings" : "Model NOT fit for tuning",
                   fit ? "pass" : converged ? "neutral" : "fail", t});
  }
  if (const auto d = read("design.json")) {
    std::string worst;
    double largest = -1;
    if (const json* pr = at(*d, "predicted"); pr && pr->is_object())
      for (auto it = pr->begin(); it != pr->end(); ++it)
        if (const auto r = number(at(it.value(), "relative_standard_error")); r && *r > largest) {
          largest = *r;
          worst = it.key();
        }
    const json* ni = at(*d, "not_identifiable");
    const bool gaps = ni && ni->is_array() && !ni->empty();
    out.push_back({src("design.json"), gaps ? "Excitation with gaps" : "Excitation ready to record", gaps ? "neutral" : "pass",
                   (largest >= 0 ? "the largest predicted relative standard error is " + fmt(100 * largest, "%.3g") + " % (" + worst + ")"
                                 : std::string("no predicted standard errors")) +
                       (gaps ? "; some parameters are not excited (see the section)" : std::string())});
  }
  if (f.has("sensitivity.json"))
    out.push_back({src("sensitivity.json"), "Not judged fit to deploy", "neutral",
                   "a sensitivity study describes how the cost moves with the gains and the robot's parameters; it does not judge the gains"});
  if (const auto pa = read("pareto.json")) {
    const json* front = at(*pa, "front");
    out.push_back({src("pareto.json"), "Not judged fit to deploy", "neutral",
                   "a Pareto front of " + std::to_string(front && front->is_array() ? front->size() : 0) +
                       " trade-offs, each a candidate; rate-check or export the gains you pick to judge them"});
  }
  if (const auto m = read("metrics.json")) {
    std::string t = "one simulated run checks no requirements; this run ";
    const json* d = at(*m, "diverged");
    if (d && d->is_boolean() && d->get<bool>()) {
      t += "diverged";
    } else {
      const auto st = number(at(*m, "settling_time"));
      t += st ? "settled at " + fmt(*st, "%.3g") + " s" : std::string("did not settle");
      if (const auto r = number(at(*m, "rms_error"))) t += ", RMS error " + fmt(*r, "%.4g") + " m";
      if (const auto sat = number(at(*m, "saturation_fraction"))) t += ", saturated " + fmt(100 * *sat, "%.3g") + " % of the time";
    }
    out.push_back({src("metrics.json"), "Not judged fit to deploy", "neutral", t});
  }
  return out;
}

// The page's first lines: the headline verdict, then the others of the folder and its subfolders.
std::string verdict_banner(const std::vector<Verdict>& vs) {
  if (vs.empty()) return "<p id=\"page-verdict\" class=\"verdict-line neutral\"><strong>Not judged</strong>: this folder holds no "
                         "file that judges gains or a model.</p>\n";
  const Verdict& h = vs.front();
  std::string s = "<p id=\"page-verdict\" class=\"verdict-line " + h.cls + "\"><strong>" + esc(h.label) + "</strong> (" +
                  code(h.source) + "): " + esc(h.text) + "</p>\n";
  if (vs.size() > 1) {
    s += "<ul id=\"other-verdicts\" class=\"verdicts\">\n";
    for (std::size_t i = 1; i < vs.size(); ++i)
      s += "<li><span class=\"" + vs[i].cls + "\">" + esc(vs[i].label) + "</span> (" + code(vs[i].source) + "): " +
           esc(vs[i].text) + "</li>\n";
    s += "</ul>\n";
  }
  return s;
}

void provenance_section(Page& pg, const std::string& date, bool in_set, const std::vector<const json*>& runs) {
  Folder& f = pg.folder;
  pg.open("provenance", "Provenance",
          code(".ddtune-journal") + " (its header line), " + code(OutputSet::kManifest) + " and the files listed below");
  pg.body += "<table class=\"kv\"><tr><td>report written by</td><td>ddtune " + esc(DDTUNE_VERSION) +
             "</td></tr><tr><td>report generated</td><td>" + esc(date) + "</td></tr>";
  pg.body += "<tr><td>figures</td><td>" +
             (pg.figures.enabled() ? std::to_string(pg.figures.drawn) + " drawn by gnuplot (svg terminal)" +
                                         (pg.figures.missing ? ", " + std::to_string(pg.figures.missing) + " failed" : "")
                                   : std::string("missing: gnuplot is not installed")) +
             "</td></tr>";
  for (const json* r : runs) {
    for (const char* k : {"method", "budget", "seed", "evaluations", "wall_time_s"})
      if (const json* v = at(r, k))
        pg.body += "<tr><td>" + esc(text(at(r, "_source"))) + ": " + k + "</td><td>" + cell(v) + "</td></tr>";
  }
  pg.body += "</table>\n";
  if (!pg.provenances.empty()) {
    pg.body += "<h3>Provenance of each file</h3>\n<table id=\"provenance-table\"><tr><th>file</th><th>output of</th>"
               "<th>ddtune version</th><th>config hash</th><th>seed</th></tr>\n";
    for (const auto& [rel, pj] : pg.provenances)
      pg.body += "<tr><td>" + code(rel) + "</td><td>" + cell(at(pj, "output")) + "</td><td>" + cell(at(pj, "ddtune_version")) +
                 "</td><td>" + cell(at(pj, "config_hash")) + "</td><td>" + cell(at(pj, "seed")) + "</td></tr>\n";
    pg.body += "</table>\n";
  }
  if (const auto line = f.first_line(".ddtune-journal")) {
    pg.body += "<p>Journal header (ddtune version, command, config hash, method, budget, seed, problem fingerprint):</p>"
               "<pre>" + esc(*line) + "</pre>\n";
  }
  if (in_set) {
    pg.body += "<p>This page is part of the output set it reports on; " + code(OutputSet::kManifest) +
               " lists it with the other files.</p>\n";
  } else if (f.has(OutputSet::kManifest)) {
    std::optional<json> m;
    try {
      m = read_json_file(f.path(OutputSet::kManifest));
    } catch (const ConfigError&) {
    }
    const json* files = m ? at(*m, "files") : nullptr;
    if (files && files->is_array()) {
      std::vector<std::string> changed;
      for (const json& e : *files) {
        const std::string rel = text(at(e, "path"));
        if (rel == "report.html") continue;  // this page replaces it
        std::error_code ec;
        const fs::path p = f.dir() / rel;
        std::string hash;
        if (fs::is_regular_file(p, ec) && fs::file_size(p, ec) <= kMaxInputBytes * 4) hash = fnv1a64_hex(read_prefix(p, kMaxInputBytes * 4));
        if (hash.empty() || hash != text(at(e, "fnv1a64"))) changed.push_back(rel);
      }
      pg.body += "<p>Output set of the last run in this folder: " + std::to_string(files->size()) + " files listed in " +
                 code(OutputSet::kManifest) + "; ";
      if (changed.empty()) {
        pg.body += "<span class=\"pass\">every one matches its size and hash</span>.</p>\n";
      } else {
        pg.body += "<span class=\"fail\">" + std::to_string(changed.size()) +
                   " missing or changed since the run</span>:";
        for (std::size_t i = 0; i < changed.size() && i < 50; ++i) pg.body += " " + code(changed[i]);
        pg.body += "</p>\n";
      }
    }
  }
  pg.body += "<h3>Files this page comes from</h3>\n<table><tr><th>file</th><th>bytes</th><th>FNV-1a 64</th></tr>\n";
  for (const auto& r : f.files_read())
    pg.body += "<tr><td>" + code(r.rel) + "</td><td>" + std::to_string(r.size) + "</td><td><code>" + esc(r.hash) +
               "</code></td></tr>\n";
  pg.body += "</table>\n";
  pg.close();
}

const char* const kStyle = R"(body{font-family:sans-serif;max-width:1250px;margin:1em auto;padding:0 1em;color:#222}
h1{font-size:1.6em}h2{border-bottom:2px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}td,th{border:1px solid #ccc;padding:.2em .5em;text-align:left}
th{background:#f0f0f0}.pass{background:#d7f5d7;color:#0a5a0a}.fail{background:#f8d4d4;color:#8a0d0d}
tr.req.pass td,tr.req.fail td{background:inherit}.source{color:#666;font-size:.85em}.missing{color:#8a5a00;font-style:italic}
figure{margin:1em 0}svg{max-width:100%;height:auto}figcaption{color:#555;font-size:.9em}
nav a{margin-right:.8em}pre{white-space:pre-wrap;background:#f6f6f6;padding:.4em}
.verdict-line{font-size:1.15em;padding:.5em .7em;border-radius:4px;margin:.6em 0}.neutral{background:#fff1cc;color:#6b4a00}
#other-verdicts{font-size:.9em}
)";

// Now, or SOURCE_DATE_EPOCH (seconds since 1970) when set, for a page that is
// the same bytes on every run (reproducible-builds.org's convention).
std::string now_utc() { return utc_now("%Y-%m-%d %H:%M:%S UTC"); }

}  // namespace

namespace {

// The runs the provenance section lists: method, budget, seed, evaluations, wall time.
std::vector<json> report_runs(const std::optional<json>& tuning, const std::optional<json>& comparison) {
  std::vector<json> runs;
  for (const auto& [j, name] : {std::pair{&tuning, "tuning.json"}, std::pair{&comparison, "comparison.json"}}) {
    if (!*j || !(*j)->is_object()) continue;
    json r = json::object();
    for (const char* k : {"method", "budget", "seed", "evaluations", "wall_time_s"})
      if (const json* v = at(**j, k)) r[k] = *v;
    r["_source"] = name;
    runs.push_back(r);
  }
  return runs;
}

// The page around the sections: head, title, the table of contents.
std::string page_html(const fs::path& dir, const std::string& date, const Figures& figures, const Page& pg,
                      ReportResult& res, const std::string& banner) {
  fs::path abs = fs::absolute(dir).lexically_normal();
  if (abs.filename().empty()) abs = abs.parent_path();  // "study/"
  const std::string name = abs.filename().string();
  std::string h = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
                  "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; style-src 'unsafe-inline'; "
                  "img-src data:\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
                  "<title>ddtune report: " + esc(name) + "</title>\n<style>\n" + kStyle + "</style>\n</head>\n<body>\n";
  // The verdict first: can these gains be deployed, and why (then the title).
  h += "<div id=\"verdict-banner\">\n" + banner + "</div>\n";
  h += "<header><h1>ddtune report: " + esc(name) + "</h1>\n<p class=\"source\">Written by ddtune " + esc(DDTUNE_VERSION) +
       " on " + esc(date) + " from the files of this folder; every section names the file it comes from. "
       "A self-contained page: no scripts, nothing loaded from elsewhere.</p>\n";
  if (!figures.enabled())
    h += "<p class=\"missing\" id=\"figures-missing\">Figures are missing: gnuplot is not installed (or figures were "
         "turned off); the tables are complete.</p>\n";
  h += "<nav>";
  for (const auto& [id, title] : pg.toc) {
    h += "<a href=\"#" + id + "\">" + esc(title) + "</a>";
    res.sections.push_back(id);
  }
  h += "</nav></header>\n<main>\n" + pg.body + "</main>\n</body>\n</html>\n";
  return h;
}

}  // namespace

namespace {

const std::vector<std::string> kReportFiles = {
    "tuning.json",         "comparison.json", "staircase.json",     "sensitivity.json", "pareto.json",
    "paper_experiments.json", "calibration.json", "tuned_config.json", "identification.json", "design.json",
    "rate_check.json",     "export_report.json", "metrics.json"};

bool has_report_file(const Folder& f) {
  return std::any_of(kReportFiles.begin(), kReportFiles.end(), [&](const std::string& k) { return f.has(k); });
}

// The sections of one folder's files: what the gains do first (the verdict,
// the gains, the responses, the requirements), then the studies, the robot and
// problem, the search's convergence. Returns the runs for the provenance.
std::vector<json> folder_sections(Page& pg) {
  Folder& folder = pg.folder;
  const auto read = [&](const std::string& rel) {
    std::optional<json> j = folder.read(rel);
    if (j && j->is_object())
      if (const json* p = at(*j, "provenance"); p && p->is_object()) pg.provenances.push_back({pg.where + rel, *p});
    return j;
  };
  const std::optional<json> tuning = read("tuning.json");
  const std::optional<json> comparison = read("comparison.json");
  const std::optional<json> staircase = read("staircase.json");
  const std::optional<json> sensitivity = read("sensitivity.json");
  const std::optional<json> pareto = read("pareto.json");
  const std::optional<json> paper = read("paper_experiments.json");
  const std::optional<json> calibration = read("calibration.json");
  const std::optional<json> tuned_config = read("tuned_config.json");
  const std::optional<json> identification = read("identification.json");
  const std::optional<json> design = read("design.json");
  const std::optional<json> export_report = read("export_report.json");
  const std::optional<json> rate_check = read("rate_check.json");
  const std::optional<json> metrics = read("metrics.json");

  if (tuning) tuning_sections(pg, *tuning, "tuning.json", "", "");
  if (comparison) comparison_sections(pg, *comparison);
  if (staircase) staircase_section(pg, *staircase);
  if (export_report) export_section(pg, *export_report);
  if (rate_check) rate_check_file_section(pg, *rate_check);
  if (metrics) simulate_section(pg, *metrics);
  if (identification) identification_section(pg, *identification);
  if (design) design_section(pg, *design);
  if (sensitivity) sensitivity_section(pg, *sensitivity);
  if (pareto) pareto_section(pg, *pareto);
  if (paper || calibration) paper_section(pg, paper, calibration);

  const json* problem = nullptr;
  std::string problem_source;
  for (const auto& [j, name] : {std::pair{&tuning, "tuning.json"}, std::pair{&comparison, "comparison.json"},
                                std::pair{&staircase, "staircase.json"}, std::pair{&sensitivity, "sensitivity.json"}})
    if (!problem && *j && at(**j, "problem") && at(**j, "problem")->is_object()) {
      problem = at(**j, "problem");
      problem_source = name;
    }
  // The robot: tuned_config.json, else (a reproduce folder) the paper experiments' config.
  const json* robot = tuned_config ? &*tuned_config : nullptr;
  std::string robot_source = code("tuned_config.json");
  if (!robot && paper)
    if (const json* c = at(at(at(*paper, "paper_experiments"), "fixed_target"), "config"); c && c->is_object()) {
      robot = c;
      robot_source = code("paper_experiments.json") + " (" + code("paper_experiments.fixed_target.config") + ")";
    }
  if (robot || problem) problem_section(pg, robot, robot_source, problem, problem_source);
  if (tuning) tuning_convergence_section(pg, *tuning, "tuning.json", "", "");
  return report_runs(tuning, comparison);
}

// An id prefix from a folder name: letters, digits and '-' kept, the rest '-'.
std::string id_prefix(const std::string& name) {
  std::string p;
  for (char c : name) p += std::isalnum(static_cast<unsigned char>(c)) ? c : '-';
  return p + "-";
}

// Every id of `html`, and every reference to one, prefixed: a nested folder's
// sections keep ids unique on the page (the figures' own ids included).
std::string prefixed_ids(std::string html, const std::string& p) {
  std::string r;
  r.reserve(html.size() + html.size() / 16);
  static const char* const kMarks[] = {"id=\"", "id='", "href=\"#", "href='#", "url(#", "data-figure=\""};
  for (std::size_t i = 0; i < html.size();) {
    bool hit = false;
    for (const char* m : kMarks) {
      const std::size_t n = std::char_traits<char>::length(m);
      if (html.compare(i, n, m) == 0 && (i == 0 || !std::isalnum(static_cast<unsigned char>(html[i - 1])))) {
        r.append(m, n);
        r += p;
        i += n;
        hit = true;
        break;
      }
    }
    if (!hit) r += html[i++];
  }
  return r;
}

}  // namespace

ReportResult build_report(const fs::path& dir, const std::string& option, const ReportOptions& o) {
  std::error_code ec;
  const bool in_set = !o.staging.empty();
  if (!fs::is_directory(dir, ec) && !(in_set && fs::is_directory(o.staging, ec)))
    throw ConfigError(option, "not a folder (or does not exist)");
  Folder folder(dir, o.staging);
  // The folders nested one level down (a study folder's runs), in name order:
  // real folders only (no links), none hidden, not responses/.
  // The run being published (o.staging) has its own, read first.
  const auto sub_staging = [&](const std::string& name) {
    std::error_code es;
    return in_set && fs::is_directory(fs::symlink_status(o.staging / name, es)) ? o.staging / name : fs::path();
  };
  std::vector<std::string> nested;
  for (const fs::path& root : {dir, in_set ? o.staging : fs::path()}) {
    if (root.empty() || !fs::is_directory(root, ec)) continue;
    for (const auto& e : fs::directory_iterator(root, ec)) {
      const std::string name = e.path().filename().string();
      std::error_code es;
      if (name.empty() || name[0] == '.' || name == "responses" || !fs::is_directory(fs::symlink_status(e.path(), es))) continue;
      if (std::find(nested.begin(), nested.end(), name) == nested.end() && has_report_file(Folder(dir / name, sub_staging(name))))
        nested.push_back(name);
    }
  }
  std::sort(nested.begin(), nested.end());
  if (!has_report_file(folder) && nested.empty())
    throw ConfigError(option, "holds none of tuning.json, comparison.json, staircase.json, sensitivity.json, pareto.json, "
                              "paper_experiments.json, identification.json, design.json, rate_check.json, "
                              "export_report.json, metrics.json, nor does any folder in it: nothing to report");

  Figures figures(o.figures);
  Page pg(folder, figures);
  std::vector<Verdict> verdicts = folder_verdicts(folder, "");
  const std::vector<json> runs = folder_sections(pg);
  for (const std::string& name : nested) {
    Folder sub(dir / name, sub_staging(name));
    Page spg(sub, figures);
    spg.where = name + "/";
    for (Verdict& v : folder_verdicts(sub, spg.where)) verdicts.push_back(std::move(v));
    (void)folder_sections(spg);
    const std::string p = id_prefix(name);
    pg.body += prefixed_ids(spg.body, p);
    for (const auto& [id, title] : spg.toc) pg.toc.push_back({p + id, title});
    for (auto& pr : spg.provenances) pg.provenances.push_back(std::move(pr));
    folder.absorb(sub, spg.where);
  }

  std::vector<const json*> run_ptrs;
  for (const json& r : runs) run_ptrs.push_back(&r);
  const std::string date = o.date.empty() ? now_utc() : o.date;
  provenance_section(pg, date, in_set, run_ptrs);

  ReportResult res;
  const std::string banner = verdict_banner(verdicts);
  if (!verdicts.empty()) res.verdict = verdicts.front().label + " (" + verdicts.front().source + "): " + verdicts.front().text;
  std::string h = page_html(dir, date, figures, pg, res, banner);
  res.html = std::move(h);
  res.figures = figures.drawn;
  res.figures_missing = figures.missing;
  return res;
}

ReportResult write_report(const fs::path& dir, const std::string& option, const ReportOptions& o) {
  ReportResult r = build_report(dir, option, o);
  write_file_atomic((o.staging.empty() ? dir : o.staging) / "report.html", r.html);
  return r;
}

}  // namespace ddtune
