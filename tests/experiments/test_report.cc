// `ddtune report` (issue 14): the page of a small study, checked as a reader
// would: every section there, no reference to anything outside the page, the
// requirements' verdicts those of tuning.json, hostile text escaped; and, when
// Debian's chromium is installed, loaded in headless Chromium: the DOM has
// every section and figure, the console stays silent and the page asks for
// nothing over the network. Without chromium only the browser part is skipped.
#include <doctest/doctest.h>
#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "experiments/report/figures.h"
#include "experiments/report/html_report.h"
#include "tests/support/process.h"

using ddtune::test::count_lines;
using ddtune::test::quoted;
using ddtune::test::run_ddtune;
using ddtune::test::slurp;
using ddtune::test::TempDir;
namespace fs = std::filesystem;

namespace {

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (std::size_t p = 0; (p = s.find(what, p)) != std::string::npos; p += what.size()) ++n;
  return n;
}

// The verdict classes of a requirements table's rows, in order.
std::vector<std::string> verdicts(const std::string& html, const std::string& table_id) {
  const std::size_t start = html.find("<table id=\"" + table_id + "\"");
  REQUIRE(start != std::string::npos);
  const std::string table = html.substr(start, html.find("</table>", start) - start);
  std::vector<std::string> v;
  const std::regex row("<tr class=\"req (pass|fail|unknown)\">");
  for (auto it = std::sregex_iterator(table.begin(), table.end(), row); it != std::sregex_iterator(); ++it)
    v.push_back((*it)[1]);
  return v;
}

// References out of the page: src/href/action/srcset attributes, url() and
// @import in tags and style elements, to anything but a fragment or data:.
// (Escaped text cannot hold a tag: it has no raw '<'.)
std::vector<std::string> external_refs(const std::string& html) {
  std::vector<std::string> out;
  std::string markup;  // every tag, and the content of style elements
  const std::regex tag(R"(<style[^>]*>[^<]*</style>|<[^>]*>)", std::regex::icase);
  for (auto it = std::sregex_iterator(html.begin(), html.end(), tag); it != std::sregex_iterator(); ++it)
    markup += it->str() + "\n";
  const std::regex ref(R"re((?:src|href|action|srcset)\s*=\s*["']?\s*([^"'\s>]*)|url\(\s*["']?([^)"']*)|@import)re",
                       std::regex::icase);
  for (auto it = std::sregex_iterator(markup.begin(), markup.end(), ref); it != std::sregex_iterator(); ++it) {
    const std::string target = (*it)[1].matched ? (*it)[1].str() : (*it)[2].matched ? (*it)[2].str() : "@import";
    if (!target.empty() && target[0] == '#') continue;
    if (target.rfind("data:", 0) == 0) continue;
    out.push_back(target);
  }
  return out;
}

std::string chromium_program() {
  for (const char* p : {"chromium", "chromium-browser"})
    if (std::system(("command -v " + std::string(p) + " >/dev/null 2>&1").c_str()) == 0) return p;
  return "";
}

struct BrowserRun {
  std::string dom, console;   ///< --dump-dom output; the page's console lines (CSP violations included)
  std::vector<std::string> page_urls;  ///< URLs in the net log other than the browser's own services
};

// Headless Chromium on `page`. The browser itself talks to Google's update and
// account services even with background networking off; those hosts are left
// out of page_urls (the page can name no host: it has no scripts and a CSP of
// default-src 'none', so any load it attempted would also be a console line).
BrowserRun browse(const std::string& chromium, const TempDir& tmp, const fs::path& page) {
  const fs::path dom = tmp.path / "dom.html", log = tmp.path / "chromium.log", net = tmp.path / "net.json";
  const std::string cmd = chromium +
                          " --headless --no-sandbox --disable-gpu --enable-logging=stderr --v=0 "
                          "--disable-background-networking --disable-component-update --disable-sync --no-first-run "
                          "--disable-default-apps --disable-extensions --user-data-dir=" +
                          quoted(tmp.path / "profile") + " --log-net-log=" + quoted(net) + " --dump-dom " +
                          quoted(fs::path("file://" + fs::absolute(page).string())) + " >" + quoted(dom) + " 2>" + quoted(log);
  REQUIRE(std::system(cmd.c_str()) == 0);
  BrowserRun r;
  r.dom = slurp(dom);
  for (std::string all = slurp(log), line; !all.empty();) {
    const std::size_t nl = all.find('\n');
    line = all.substr(0, nl);
    all = nl == std::string::npos ? "" : all.substr(nl + 1);
    if (line.find(":CONSOLE") != std::string::npos) r.console += line + "\n";
  }
  const std::string n = slurp(net);
  const std::regex url("\"url\":\"([^\"]*)\"");
  for (auto it = std::sregex_iterator(n.begin(), n.end(), url); it != std::sregex_iterator(); ++it) {
    const std::string u = (*it)[1];
    // Network schemes only (file:, data:, chrome: and the like fetch nothing from elsewhere).
    const std::regex network(R"(^(https?|wss?|ftp):)", std::regex::icase);
    if (!std::regex_search(u, network)) continue;
    const std::regex own(R"(^https?://[^/]*(google\.com|googleapis\.com|gvt1\.com|gstatic\.com)(:\d+)?/)");
    if (std::regex_search(u, own)) continue;
    r.page_urls.push_back(u);
  }
  fs::remove_all(tmp.path / "profile");
  return r;
}

// The page's figures in a page of their own with a script (the report has
// none, and its CSP forbids one), laid out by Chromium: every SVG <text> whose
// box overlaps one of the figure's plot areas (rect.plot-area, the boxes
// gnuplot plotted in) by more than a pixel each way, as "FIGURE: TEXT" lines;
// and how many texts and plot areas were checked.
struct Layout {
  std::vector<std::string> overlaps;
  int texts = -1, areas = -1;
};
Layout layout_check(const std::string& chromium, const TempDir& tmp, const std::string& html) {
  std::string figures;
  for (std::size_t a = 0; (a = html.find("<figure id=", a)) != std::string::npos;) {
    const std::size_t b = html.find("</figure>", a);
    REQUIRE(b != std::string::npos);
    figures += html.substr(a, b + 9 - a) + "\n";
    a = b;
  }
  const fs::path page = tmp.path / "layout.html";
  {
    std::FILE* f = std::fopen(page.c_str(), "w");
    REQUIRE(f);
    std::fputs(("<!DOCTYPE html><html><head><meta charset=\"utf-8\"><style>body{margin:0}figure{margin:0}</style></head><body>" +
                figures +
                "<script>\nconst out = []; let texts = 0, areas = 0;\n"
                "document.querySelectorAll('figure').forEach(fig => {\n"
                "  const boxes = [...fig.querySelectorAll('rect.plot-area')].map(r => r.getBoundingClientRect());\n"
                "  areas += boxes.length;\n"
                "  fig.querySelectorAll('svg text').forEach(t => {\n"
                "    const b = t.getBoundingClientRect();\n"
                "    if (!(b.width > 0 && b.height > 0) || !t.textContent.trim()) return;\n"
                "    ++texts;\n"
                "    for (const a of boxes) {\n"
                "      const ix = Math.min(b.right, a.right) - Math.max(b.left, a.left);\n"
                "      const iy = Math.min(b.bottom, a.bottom) - Math.max(b.top, a.top);\n"
                "      if (ix > 1 && iy > 1) { out.push(fig.id + ': ' + t.textContent.trim()); break; }\n"
                "    }\n"
                "  });\n"
                "});\n"
                "const r = document.createElement('pre'); r.id = 'layout-result';\n"
                "r.textContent = 'texts ' + texts + ' areas ' + areas + '\\n' + out.join('\\n');\n"
                "document.body.appendChild(r);\n</script></body></html>\n")
                   .c_str(),
               f);
    std::fclose(f);
  }
  const fs::path dom = tmp.path / "layout_dom.html";
  const std::string cmd = chromium + " --headless --no-sandbox --disable-gpu --window-size=1600,1200 --user-data-dir=" +
                          quoted(tmp.path / "profile_layout") + " --dump-dom " +
                          quoted(fs::path("file://" + fs::absolute(page).string())) + " >" + quoted(dom) + " 2>/dev/null";
  REQUIRE(std::system(cmd.c_str()) == 0);
  const std::string d = slurp(dom);
  fs::remove_all(tmp.path / "profile_layout");
  const std::size_t a = d.find("<pre id=\"layout-result\">");
  REQUIRE(a != std::string::npos);
  std::string result = d.substr(a + 24, d.find("</pre>", a) - a - 24);
  Layout l;
  std::istringstream in(result);
  std::string line, word;
  std::getline(in, line);
  std::istringstream head(line);
  head >> word >> l.texts >> word >> l.areas;
  while (std::getline(in, line))
    if (!line.empty()) l.overlaps.push_back(line);
  return l;
}

// True if the first text of the page's body is inside the element with id `id`.
bool first_text_in(const std::string& dom, const std::string& id) {
  std::size_t i = dom.find("<body");
  REQUIRE(i != std::string::npos);
  const std::size_t target = dom.find("id=\"" + id + "\"");
  if (target == std::string::npos) return false;
  // Past tags and white space to the first character of text.
  while (i < dom.size()) {
    if (dom[i] == '<') {
      i = dom.find('>', i);
      if (i == std::string::npos) return false;
      ++i;
    } else if (std::isspace(static_cast<unsigned char>(dom[i]))) {
      ++i;
    } else {
      break;
    }
  }
  return i > target;
}

const char* const kHostile = "<script>alert(\"x\")</script> & 'q' \"<img src=https://evil.example/x>";

}  // namespace

TEST_CASE("report: the test's own check for external references finds them") {
  CHECK(external_refs("<p>src=https://x</p>").empty());  // text, not an attribute
  CHECK(external_refs("<a href=\"#gains\">x</a><img src=\"data:image/png;base64,AA\">").empty());
  CHECK(external_refs("<img src=\"https://x/y.png\">") == std::vector<std::string>{"https://x/y.png"});
  CHECK(external_refs("<style>body{background:url(http://x/y)}</style>") == std::vector<std::string>{"http://x/y"});
  CHECK(external_refs("<svg><use xlink:href='//x/y#a'/></svg>").size() == 1);
}

TEST_CASE("report: html_escape writes every markup character as a reference") {
  CHECK(ddtune::html_escape("<script>alert(\"x\")</script>") == "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt;");
  CHECK(ddtune::html_escape("a & b 'c'") == "a &amp; b &#39;c&#39;");
  CHECK(ddtune::html_escape("&amp;") == "&amp;amp;");
  CHECK(ddtune::html_escape(std::string("x\x01y\n", 4)) == "x\xEF\xBF\xBDy\n");
  CHECK(ddtune::html_escape("K\xC3\xA9 \t") == "K\xC3\xA9 \t");  // UTF-8 and tabs kept
}

TEST_CASE("report: a tune + compare study gives a page with every section, checked statically and in Chromium") {
  TempDir tmp("report_study");
  // Two short scenarios, one optimiser, small budgets (the staircase of
  // `compare` runs its steps at the config's own short simulation); one
  // requirement that passes and one that cannot (RMS error below 1 mm).
  const fs::path cfg = tmp.write("c.json", R"({"base": "paper", "deployment": "ideal", "simulation": {"duration": 1, "dt": 0.01}, "tuning": {
    "scenarios": [{"name": "line", "simulation": {"duration": 1, "dt": 0.01},
                   "target": {"type": "line", "start": [0, 1], "speed": 0.5, "heading": 0},
                   "terms": {"rms_error": 1, "control_effort": 0.01}},
                  {"name": "near", "simulation": {"duration": 1, "dt": 0.01},
                   "target": {"type": "stationary", "position": [1, 1]},
                   "terms": {"rms_error": 1}}],
    "methods": ["LN_BOBYQA"],
    "requirements": [{"metric": "rms_error", "limit": 100}, {"metric": "rms_error", "limit": 0.001, "scenario": "near"}]}})");
  const fs::path study = tmp.path / "study";
  const auto rt = run_ddtune(tmp, "tune " + quoted(cfg) + " --method LN_BOBYQA --budget 30 --report --out " + quoted(study));
  REQUIRE_MESSAGE(rt.status == 0, rt.err);
  REQUIRE(fs::exists(study / "report.html"));
  // --report is part of the output set: the manifest lists the page.
  CHECK(slurp(study / ".ddtune-manifest.json").find("\"report.html\"") != std::string::npos);
  const auto rc = run_ddtune(tmp, "compare " + quoted(cfg) + " --budget 30 --no-plots --report --out " + quoted(study));
  REQUIRE_MESSAGE(rc.status == 0, rc.err);

  // The page of `compare --report` (figures off with --no-plots) already shows both runs.
  const std::string first = slurp(study / "report.html");
  CHECK(first.find("<section id=\"gains\">") != std::string::npos);
  CHECK(first.find("<section id=\"comparison\">") != std::string::npos);
  CHECK(first.find("<svg") == std::string::npos);

  // `ddtune report`: deterministic apart from the date; the same folder, the same page.
  const auto r1 = run_ddtune(tmp, "SOURCE_DATE_EPOCH=0", "report " + quoted(study));
  REQUIRE_MESSAGE(r1.status == 0, r1.err);
  const std::string p1 = slurp(study / "report.html");
  const auto r2 = run_ddtune(tmp, "SOURCE_DATE_EPOCH=0", "report " + quoted(study));
  REQUIRE(r2.status == 0);
  CHECK(slurp(study / "report.html") == p1);
  CHECK(p1.find("1970-01-01 00:00:00 UTC") != std::string::npos);
  CHECK(p1.find("every one matches its size and hash") != std::string::npos);

  const std::string& html = p1;
  const bool gnuplot = ddtune::gnuplot_available();
  const std::vector<std::string> sections = {"problem", "gains", "requirements", "rate-check", "tuning-convergence",
                                             "comparison", "responses", "provenance"};
  for (const std::string& id : sections) {
    CAPTURE(id);
    CHECK(count(html, "<section id=\"" + id + "\">") == 1);
  }
  CHECK(count(html, "<section id=\"staircase\">") == 0);  // no staircase.json: no section, no error
  CHECK(count(html, "<section id=\"sensitivity\">") == 0);
  CHECK(html.find("From <code>comparison.json</code>") != std::string::npos);
  // Self-contained: no scripts, no style sheets or images from elsewhere, nothing but fragments and data: URIs.
  CHECK(external_refs(html).empty());
  CHECK(html.find("<script") == std::string::npos);
  CHECK(html.find("<link") == std::string::npos);
  CHECK(html.find("default-src 'none'") != std::string::npos);
  // The figures: tuning convergence, comparison convergence, race, and a
  // response figure per scenario for the tune (start against tuned) and for
  // the comparison (every method), each with five plot areas (path, e_r, v,
  // omega, voltages) and a legend that is not one.
  if (gnuplot) {
    CHECK(count(html, "<svg") == 7);
    CHECK(count(html, "<figure id=") == 7);
    for (const char* id : {"fig-tuning-responses-0", "fig-tuning-responses-1", "fig-responses-0", "fig-responses-1"}) {
      CAPTURE(id);
      const std::size_t a = html.find("<figure id=\"" + std::string(id) + "\"><svg");
      REQUIRE(a != std::string::npos);
      CHECK(count(html.substr(a, html.find("</figure>", a) - a), "class=\"plot-area\"") == 5);
    }
    CHECK(count(html, "<figure id=\"fig-tuning-responses-") == 2);
    CHECK(html.find("class=\"missing\"") == std::string::npos);
    CHECK(html.find("<title>LN_BOBYQA: ") != std::string::npos);  // hover values on the convergence points
  } else {
    MESSAGE("gnuplot is not installed: figures not checked");
  }

  // The rate check's rows are tuning.json's rate_check, rate for rate.
  {
    const nlohmann::json tjr = nlohmann::json::parse(slurp(study / "tuning.json")).at("rate_check");
    const std::size_t a = html.find("<table id=\"rate-check-table\">");
    REQUIRE(a != std::string::npos);
    const std::string table = html.substr(a, html.find("</table>", a) - a);
    CHECK(count(table, "<tr><td>") == tjr.at("rates").size());
    for (const auto& r : tjr.at("rates")) {
      char row[64];
      std::snprintf(row, sizeof row, "<tr><td>%.4g</td>", r.at("rate_hz").get<double>());
      CAPTURE(row);
      CHECK(table.find(row) != std::string::npos);
    }
  }

  // The page opens with the verdict, before the title: tuning.json's (this
  // folder's first), then compare's on its best method.
  {
    const std::size_t v = html.find("<p id=\"page-verdict\" class=\"verdict-line ");
    REQUIRE(v != std::string::npos);
    CHECK(v < html.find("<h1>"));
    const nlohmann::json tv = nlohmann::json::parse(slurp(study / "tuning.json")).at("verdict");
    const std::string line = html.substr(v, html.find("</p>", v) - v);
    CHECK(line.find(tv.at("deploy").get<bool>() ? "<strong>Fit to deploy</strong>" : "<strong>Not") != std::string::npos);
    CHECK(line.find("(<code>tuning.json</code>)") != std::string::npos);
    CHECK(html.find("(<code>comparison.json</code>): best method ") != std::string::npos);
    CHECK(r1.err.find("report: verdict: ") != std::string::npos);
  }
  // The requirements' verdicts are tuning.json's, row for row.
  const nlohmann::json tj = nlohmann::json::parse(slurp(study / "tuning.json"));
  std::vector<std::string> expected;
  for (const auto& r : tj.at("requirements")) expected.push_back(r.at("pass").get<bool>() ? "pass" : "fail");
  REQUIRE(expected.size() >= 2);
  CHECK(std::find(expected.begin(), expected.end(), "fail") != expected.end());
  CHECK(verdicts(html, "requirements-table") == expected);

  // In a browser: every section and figure in the DOM, a silent console, no network.
  const std::string chromium = chromium_program();
  if (chromium.empty()) {
    MESSAGE("chromium is not installed (experiments/setup.sh installs it): browser checks skipped");
  } else {
    // First, that the checks can fail: a page with a console error and an external image.
    const fs::path bad = tmp.write("bad.html",
                                   "<!DOCTYPE html><html><body><img src=\"http://127.0.0.1:9/x.png\">"
                                   "<script>console.error('boom')</script></body></html>");
    const BrowserRun b = browse(chromium, tmp, bad);
    CHECK(b.console.find("boom") != std::string::npos);
    CHECK(std::find(b.page_urls.begin(), b.page_urls.end(), "http://127.0.0.1:9/x.png") != b.page_urls.end());

    const BrowserRun r = browse(chromium, tmp, study / "report.html");
    for (const std::string& id : sections) {
      CAPTURE(id);
      CHECK(count(r.dom, "<section id=\"" + id + "\">") == 1);
    }
    CHECK(count(r.dom, "<svg") == count(p1, "<svg"));
    CHECK(count(r.dom, "<figure") == count(p1, "<figure"));
    CHECK(count(r.dom, "<tr class=\"req ") == count(p1, "<tr class=\"req "));
    CHECK(verdicts(r.dom, "requirements-table") == expected);
    CHECK_MESSAGE(r.console.empty(), r.console);
    CHECK(r.page_urls.empty());
    for (const auto& u : r.page_urls) MESSAGE("network request: " << u);
    // The verdict is the first text a reader sees.
    CHECK(first_text_in(r.dom, "page-verdict"));
    // No text drawn over a plot: every figure's texts against its plot areas.
    if (gnuplot) {
      const Layout l = layout_check(chromium, tmp, p1);
      CHECK(l.areas >= 2 * 5 * 2 + 2);  // two scenarios, tune and compare, five panels; the convergence figures
      CHECK(l.texts > 100);
      for (const std::string& o : l.overlaps) MESSAGE("text over a plot: " << o);
      CHECK(l.overlaps.empty());
      // The check itself finds a text drawn inside a plot area.
      std::string planted = p1;
      const std::size_t a = planted.find("<rect class=\"plot-area\" x=\"");
      REQUIRE(a != std::string::npos);
      const std::size_t xs = a + std::string("<rect class=\"plot-area\" x=\"").size(), ys = planted.find("y=\"", xs) + 3;
      const std::string x = planted.substr(xs, planted.find('"', xs) - xs), y = planted.substr(ys, planted.find('"', ys) - ys);
      planted.insert(a, "<text x=\"" + std::to_string(std::stod(x) + 20) + "\" y=\"" + std::to_string(std::stod(y) + 30) +
                            "\" font-size=\"12\">planted</text>");
      const Layout lp = layout_check(chromium, tmp, planted);
      CHECK(lp.overlaps.size() == 1);
    }
  }

  // Hostile text in the files (edited by hand): escaped on the page, never markup.
  nlohmann::json edited = tj;
  edited["method"] = kHostile;
  edited["problem"]["scenarios"][0]["name"] = kHostile;
  edited["requirements"][0]["scenario"] = kHostile;
  edited["warnings"] = {kHostile};
  nlohmann::json cj = nlohmann::json::parse(slurp(study / "comparison.json"));
  cj["methods"][1]["method"] = kHostile;
  cj["best_method"] = kHostile;
  for (const auto& [name, j] : {std::pair{"tuning.json", &edited}, std::pair{"comparison.json", &cj}}) {
    std::FILE* f = std::fopen((study / name).c_str(), "w");
    REQUIRE(f);
    std::fputs(j->dump(2).c_str(), f);
    std::fclose(f);
  }
  const auto rh = run_ddtune(tmp, "report --no-plots " + quoted(study));
  REQUIRE_MESSAGE(rh.status == 0, rh.err);
  const std::string hp = slurp(study / "report.html");
  CHECK(hp.find("<script") == std::string::npos);
  CHECK(hp.find("evil.example/x>") == std::string::npos);
  CHECK(hp.find("&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt; &amp; &#39;q&#39;") != std::string::npos);
  CHECK(external_refs(hp).empty());
  // The manifest (of the last run, compare) no longer matches the edited file, and the page says so.
  CHECK(hp.find("1 missing or changed since the run</span>: <code>comparison.json</code>") != std::string::npos);
}

TEST_CASE("report: staircase and sensitivity --report give their sections, tables matching their JSON") {
  TempDir tmp("report_sens");
  const fs::path cfg = tmp.write("c.json", R"({"base": "paper", "simulation": {"duration": 1.5, "dt": 0.005}, "tuning": {
    "scenarios": [{"name": "line", "simulation": {"duration": 1.5, "dt": 0.005},
                   "target": {"type": "line", "start": [0, 1], "speed": 0.5, "heading": 0},
                   "terms": {"rms_error": 1, "control_effort": 0.01}}]},
    "sensitivity": {"samples": 16, "sweep": {"points": 3}, "sobol": {"base_samples": 16, "bootstrap": 20},
                    "morris": {"trajectories": 4}}})");
  const fs::path study = tmp.path / "s";
  const auto rs = run_ddtune(tmp, "staircase " + quoted(cfg) + " --budget-per-step 4 --max-sweeps 1 --no-plots --report --out " +
                                      quoted(study));
  REQUIRE_MESSAGE(rs.status == 0, rs.err);
  const auto rv = run_ddtune(tmp, "sensitivity " + quoted(cfg) + " --report --out " + quoted(study));
  REQUIRE_MESSAGE(rv.status == 0, rv.err);
  const std::string html = slurp(study / "report.html");
  for (const char* id : {"problem", "staircase", "staircase-responses", "sensitivity", "provenance"}) {
    CAPTURE(id);
    CHECK(count(html, "<section id=\"" + std::string(id) + "\">") == 1);
  }
  CHECK(count(html, "<section id=\"gains\">") == 0);
  CHECK(external_refs(html).empty());
  if (ddtune::gnuplot_available()) {
    for (const char* fig : {"fig-staircase", "fig-staircase-responses-0", "fig-elasticity", "fig-sweeps", "fig-sobol"}) {
      CAPTURE(fig);
      CHECK(html.find("<figure id=\"" + std::string(fig) + "\"><svg") != std::string::npos);
    }
  }
  // The staircase's final verdicts and the Sobol table are those of the files.
  const nlohmann::json st = nlohmann::json::parse(slurp(study / "staircase.json"));
  std::vector<std::string> expected;
  for (const auto& r : st.at("requirements")) expected.push_back(r.at("pass").get<bool>() ? "pass" : "fail");
  CHECK(verdicts(html, "staircase-requirements-table") == expected);
  const nlohmann::json sj = nlohmann::json::parse(slurp(study / "sensitivity.json"));
  const std::size_t t = html.find("<table id=\"sobol-table\">");
  REQUIRE(t != std::string::npos);
  const std::string sobol = html.substr(t, html.find("</table>", t) - t);
  for (const auto& item : sj.at("global").at("sobol").at("indices").items()) {
    const std::string gain = item.key();
    const auto& v = item.value();
    char row[128];
    std::snprintf(row, sizeof row, "<tr><td>%s</td><td>%.3g</td>", gain.c_str(), v.at("first").get<double>());
    CAPTURE(row);
    CHECK(sobol.find(row) != std::string::npos);
  }
  const std::string chromium = chromium_program();
  if (!chromium.empty()) {
    const BrowserRun r = browse(chromium, tmp, study / "report.html");
    CHECK(count(r.dom, "<svg") == count(html, "<svg"));
    CHECK(count(r.dom, "<section id=") == count(html, "<section id="));
    CHECK_MESSAGE(r.console.empty(), r.console);
    CHECK(r.page_urls.empty());
    CHECK(first_text_in(r.dom, "page-verdict"));
    if (ddtune::gnuplot_available()) {
      const Layout l = layout_check(chromium, tmp, html);
      CHECK(l.areas >= 4);
      for (const std::string& o : l.overlaps) MESSAGE("text over a plot: " << o);
      CHECK(l.overlaps.empty());
    }
  }
}

TEST_CASE("report: a study folder of tune, simulate, rate-check and export runs: a section set and a verdict for each") {
  TempDir tmp("report_kinds");
  const fs::path cfg = tmp.write("c.json", R"({"base": "paper", "simulation": {"duration": 1.5, "dt": 0.005}, "tuning": {
    "scenarios": [{"name": "line", "simulation": {"duration": 1.5, "dt": 0.005},
                   "target": {"type": "line", "start": [0, 1], "speed": 0.5, "heading": 0}, "terms": {"rms_error": 1}},
                  {"name": "spot", "simulation": {"duration": 1.5, "dt": 0.005},
                   "target": {"type": "stationary", "position": [0.5, 0.5]}, "terms": {"rms_error": 1}}],
    "requirements": [{"metric": "rms_error", "limit": 100}]}})");
  const fs::path study = tmp.path / "study";
  const auto rt = run_ddtune(tmp, "tune " + quoted(cfg) + " --method LN_BOBYQA --budget 20 --out " + quoted(study / "tune"));
  REQUIRE_MESSAGE(rt.status == 0, rt.err);
  const fs::path tuned = study / "tune" / "tuned_config.json";
  const auto rs = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(study / "sim"));
  REQUIRE_MESSAGE(rs.status == 0, rs.err);
  const auto rr = run_ddtune(tmp, "rate-check " + quoted(tuned) + " --rates 200,100 --out " + quoted(study / "rc"));
  REQUIRE_MESSAGE(rr.status == 0, rr.err);
  const auto re = run_ddtune(tmp, "export " + quoted(tuned) + " --rates 200,100 --out " + quoted(study / "exp"));
  REQUIRE_MESSAGE(re.status == 0, re.err);
  // Every command ends its stderr with its verdict.
  for (const auto* r : {&rt, &rs, &rr, &re}) {
    std::string last = r->err.substr(0, r->err.size() - 1);
    last = last.substr(last.rfind('\n') + 1);
    CAPTURE(last);
    CHECK(last.find(": verdict: ") != std::string::npos);
  }
  CHECK(rs.err.find("simulate: verdict: NOT judged fit to deploy: one simulated run") != std::string::npos);

  const auto r = run_ddtune(tmp, "SOURCE_DATE_EPOCH=0", "report " + quoted(study));
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const std::string html = slurp(study / "report.html");
  // Each folder's sections, its ids prefixed with its name.
  for (const char* id : {"exp-export", "exp-rate-check-file", "rc-rate-check-file", "sim-simulation", "tune-verdict",
                         "tune-gains", "tune-tuning-responses", "tune-requirements", "tune-problem", "provenance"}) {
    CAPTURE(id);
    CHECK(count(html, "<section id=\"" + std::string(id) + "\">") == 1);
  }
  // A verdict line for each, the first before the title.
  for (const char* f : {"tune/tuning.json", "sim/metrics.json", "rc/rate_check.json", "exp/export_report.json"}) {
    CAPTURE(f);
    CHECK(html.find("(<code>" + std::string(f) + "</code>): ") != std::string::npos);
  }
  CHECK(html.find("<p id=\"page-verdict\"") < html.find("<h1>"));
  // rate-check judged the tuned gains as tune did.
  const nlohmann::json tv = nlohmann::json::parse(slurp(study / "tune" / "tuning.json")).at("verdict");
  const nlohmann::json rv = nlohmann::json::parse(slurp(study / "rc" / "rate_check.json")).at("verdict");
  CHECK(tv.at("deploy") == rv.at("deploy"));
  CHECK(tv.at("requirements_pass") == rv.at("requirements_pass"));
  // Units: the gains' columns, the parameters' and the metrics'.
  CHECK(html.find("<th>K1 [1/m]</th>") != std::string::npos);
  CHECK(html.find("<th>KI_tau [V/s]</th>") != std::string::npos);
  CHECK(html.find("<tr><td>m_body</td><td>27</td><td>kg</td></tr>") != std::string::npos);
  CHECK(html.find("<tr><td>control_effort</td>") != std::string::npos);
  CHECK(html.find("<td>V^2 s</td>") != std::string::npos);
  // The provenance of each file.
  for (const char* f : {"tune/tuning.json", "sim/metrics.json", "rc/rate_check.json", "exp/export_report.json"}) {
    CAPTURE(f);
    CHECK(html.find("<tr><td><code>" + std::string(f) + "</code></td><td>") != std::string::npos);
  }
  if (ddtune::gnuplot_available()) {
    // A response figure per scenario of the tune, one for the simulated run; the stationary target a marker.
    CHECK(count(html, "<figure id=\"tune-fig-tuning-responses-") == 2);
    CHECK(count(html, "<figure id=\"sim-fig-simulation\"><svg") == 1);
  }
  const std::string chromium = chromium_program();
  if (!chromium.empty()) {
    const BrowserRun b = browse(chromium, tmp, study / "report.html");
    CHECK(first_text_in(b.dom, "page-verdict"));
    CHECK(count(b.dom, "<section id=") == count(html, "<section id="));
    CHECK_MESSAGE(b.console.empty(), b.console);
    if (ddtune::gnuplot_available()) {
      const Layout l = layout_check(chromium, tmp, html);
      CHECK(l.areas >= 15);
      for (const std::string& o : l.overlaps) MESSAGE("text over a plot: " << o);
      CHECK(l.overlaps.empty());
    }
  }
}

TEST_CASE("verdict: the user's own constraint joins it; --ideal gains are not judged fit; the page says so first") {
  TempDir tmp("report_verdict");
  const std::string scen = R"("scenarios": [{"name": "near", "simulation": {"duration": 1.5, "dt": 0.005},
                   "target": {"type": "stationary", "position": [0.5, 0.5]}, "terms": {"rms_error": 1}}],
    "requirements": [{"metric": "rms_error", "limit": 100}])";
  // A constraint no gains can meet (RMS error below 0.1 mm) and requirements that pass.
  const fs::path cfg = tmp.write("c.json", R"({"base": "paper", "simulation": {"duration": 1.5, "dt": 0.005}, "tuning": {)" + scen +
                                               R"(, "constraints": [{"metric": "rms_error", "max": 0.0001, "scenario": "near"}]}})");
  const auto r = run_ddtune(tmp, "tune " + quoted(cfg) + " --method LN_BOBYQA --budget 16 --out " + quoted(tmp.path / "t"));
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const nlohmann::json v = nlohmann::json::parse(slurp(tmp.path / "t" / "tuning.json")).at("verdict");
  CHECK(v.at("requirements_pass").get<bool>());
  CHECK_FALSE(v.at("constraints_pass").get<bool>());
  CHECK_FALSE(v.at("deploy").get<bool>());
  CHECK(v.at("text").get<std::string>().rfind("NOT fit to deploy: your constraint rms_error on near: ", 0) == 0);
  CHECK(r.err.find("tune: verdict: NOT fit to deploy: your constraint rms_error on near") != std::string::npos);
  // Without the constraint, tuned for the idealised controller: requirements pass, not judged for the robot.
  const fs::path ideal = tmp.write("i.json", R"({"base": "paper", "simulation": {"duration": 1.5, "dt": 0.005}, "tuning": {)" + scen + "}}");
  const auto ri = run_ddtune(tmp, "tune " + quoted(ideal) + " --ideal --method LN_BOBYQA --budget 16 --out " + quoted(tmp.path / "i"));
  REQUIRE_MESSAGE(ri.status == 0, ri.err);
  const nlohmann::json vi = nlohmann::json::parse(slurp(tmp.path / "i" / "tuning.json")).at("verdict");
  CHECK(vi.at("requirements_pass").get<bool>());
  CHECK_FALSE(vi.at("deploy").get<bool>());
  CHECK(vi.at("text").get<std::string>().rfind("NOT judged fit to deploy", 0) == 0);
  // The page: the study's first folder (i/) has the headline, amber; t/'s is a red line below it.
  const auto rr = run_ddtune(tmp, "report --no-plots " + quoted(tmp.path));
  REQUIRE_MESSAGE(rr.status == 0, rr.err);
  const std::string html = slurp(tmp.path / "report.html");
  CHECK(html.find("<p id=\"page-verdict\" class=\"verdict-line neutral\"><strong>Not judged fit to deploy</strong> (<code>i/tuning.json</code>)") !=
        std::string::npos);
  CHECK(html.find("<li><span class=\"fail\">Not fit to deploy</span> (<code>t/tuning.json</code>): NOT fit to deploy: your constraint") !=
        std::string::npos);
}

TEST_CASE("report: without gnuplot the page has its tables and says the figures are missing") {
  TempDir tmp("report_nognuplot");
  const fs::path study = tmp.path / "s";
  fs::create_directories(study);
  tmp.write("s/staircase.json", R"({"steps": [{"sweep": 1, "step": 1, "title": "K1 <b>", "gains_tuned": ["K1"],
      "criterion": "rms", "accepted": true, "cost_before": 2, "cost_after": 1, "evaluations": 6}],
      "start_cost": 2, "final_cost": 1, "evaluations": 6,
      "requirements": [{"metric": "rms_error", "scenario": "all", "limit": 1, "value": 0.5, "margin": 0.5, "pass": true}],
      "requirements_pass": true})");
  // PATH without gnuplot (the shell is found by its absolute path).
  const auto r = run_ddtune(tmp, "PATH=/nonexistent", "report " + quoted(study));
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const std::string html = slurp(study / "report.html");
  CHECK(html.find("<section id=\"staircase\">") != std::string::npos);
  CHECK(html.find("id=\"figures-missing\"") != std::string::npos);
  CHECK(html.find("<svg") == std::string::npos);
  CHECK(html.find("K1 &lt;b&gt;") != std::string::npos);
  CHECK(verdicts(html, "staircase-requirements-table") == std::vector<std::string>{"pass"});
  CHECK(html.find("<section id=\"gains\">") == std::string::npos);
}

TEST_CASE("report: a pareto.json front is a table and a scatter with hover values; another shape is a note") {
  TempDir tmp("report_pareto");
  const fs::path study = tmp.path / "p";
  fs::create_directories(study);
  tmp.write("p/pareto.json", R"({"front": [{"tracking": 1.5, "effort": 3, "name": "<i>a</i>"},
                                          {"tracking": 2, "effort": 2, "name": "b"},
                                          {"tracking": 3, "effort": 1.25, "name": "c"}]})");
  const auto r = run_ddtune(tmp, "report " + quoted(study));
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const std::string html = slurp(study / "report.html");
  CHECK(html.find("<section id=\"pareto\">") != std::string::npos);
  CHECK(count(html, "<tr><td>") >= 3);
  CHECK(html.find("<td>&lt;i&gt;a&lt;/i&gt;</td>") != std::string::npos);
  if (ddtune::gnuplot_available()) {
    CHECK(html.find("<figure id=\"fig-pareto\"><svg") != std::string::npos);
    CHECK(html.find("<title>effort 1.25, name") == std::string::npos);  // only numbers are hovered
    CHECK(html.find("<title>effort 1.25, tracking 3</title>") != std::string::npos);
  }
  tmp.write("p/pareto.json", R"({"points": 3})");
  REQUIRE(run_ddtune(tmp, "report " + quoted(study)).status == 0);
  CHECK(slurp(study / "report.html").find("holds no <code>front</code> array") != std::string::npos);
}

TEST_CASE("report: identify's and identify --design's folders: the estimates, what is not available and why") {
  TempDir tmp("report_identify");
  const fs::path id = tmp.path / "id";
  fs::create_directories(id);
  tmp.write("id/identification.json", R"({"converged": true, "warnings": ["rows <far> apart"],
    "estimates": {"I_body": {"value": 0.7316, "guess": 1.1, "unit": "kg m^2", "standard_error": 0.0005,
                             "interval_95": [0.7306, 0.7326], "identifiable": true, "note": "absorbs I_wheel_diam"},
                  "I_wheel_diam": {"value": 0.0012, "guess": 0.0012, "unit": "kg m^2", "standard_error": null,
                                   "interval_95": null, "identifiable": false,
                                   "standard_error_not_available": "the log does not excite this parameter"}},
    "not_identifiable": [{"parameters": ["I_wheel_diam"], "why": "I_wheel_diam does not change the logged signals"}],
    "noise": {"x": 0.002}, "residual_rms": {"x": 0.00199}, "residual_rms_guess": {"x": 0.3}, "holdout_rms": {"x": null}})");
  const auto r = run_ddtune(tmp, "report " + quoted(id));
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const std::string html = slurp(id / "report.html");
  CHECK(html.find("<section id=\"identification\">") != std::string::npos);
  CHECK(html.find("converged</span>") != std::string::npos);
  CHECK(html.find("rows &lt;far&gt; apart") != std::string::npos);
  CHECK(html.find("not available: the log does not excite this parameter") != std::string::npos);
  CHECK(html.find("0.7306 to 0.7326") != std::string::npos);
  CHECK(html.find("I_wheel_diam does not change the logged signals") != std::string::npos);
  CHECK(html.find("0 %") == std::string::npos);  // never a zero for what is not available
  tmp.write("id/identification.json", R"({"converged": false, "message": "the fit stopped by iteration limit"})");
  REQUIRE(run_ddtune(tmp, "report " + quoted(id)).status == 0);
  CHECK(slurp(id / "report.html").find("did not converge</span>: the fit stopped by iteration limit") != std::string::npos);
  // A design folder on its own.
  const fs::path d = tmp.path / "d";
  fs::create_directories(d);
  tmp.write("d/design.json", R"({"seconds": 30, "rate_hz": 100, "candidates": 16, "peak_speed": 1.2, "peak_yaw_rate": 2,
    "predicted": {"K_t": {"value": 0.129, "unit": "N m/A", "standard_error": 3e-5},
                  "I_wheel_diam": {"value": 0.0012, "unit": "kg m^2", "standard_error": null}}})");
  REQUIRE(run_ddtune(tmp, "report " + quoted(d)).status == 0);
  const std::string dh = slurp(d / "report.html");
  CHECK(dh.find("<section id=\"design\">") != std::string::npos);
  CHECK(dh.find("not available: the excitation does not excite it") != std::string::npos);
}

TEST_CASE("report: an empty folder, a file or a missing path is exit 2 with one line naming it") {
  TempDir tmp("report_bad");
  fs::create_directories(tmp.path / "empty");
  const fs::path file = tmp.write("file.txt", "x");
  for (const fs::path& p : {tmp.path / "empty", file, tmp.path / "missing"}) {
    CAPTURE(p);
    const auto r = run_ddtune(tmp, "report " + quoted(p));
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.rfind("error: " + p.string() + ": ", 0) == 0);
    CHECK_FALSE(fs::exists(p / "report.html"));
  }
  // A JSON file that does not parse is the file's error, exit 2.
  fs::create_directories(tmp.path / "broken");
  tmp.write("broken/tuning.json", "{\"gains\": ");
  const auto r = run_ddtune(tmp, "report " + quoted(tmp.path / "broken"));
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.find("tuning.json") != std::string::npos);

  // A known file name that is not a regular file (a looping link, a FIFO, a
  // folder) is an error naming it, not a section silently left out.
  fs::create_directories(tmp.path / "loop");
  fs::create_symlink("tuning.json", tmp.path / "loop" / "tuning.json");
  fs::create_directories(tmp.path / "fifo");
  REQUIRE(::mkfifo((tmp.path / "fifo" / "tuning.json").c_str(), 0600) == 0);
  fs::create_directories(tmp.path / "dir" / "tuning.json");
  for (const char* d : {"loop", "fifo", "dir"}) {
    CAPTURE(d);
    const auto rk = run_ddtune(tmp, "report " + quoted(tmp.path / d));
    CHECK(rk.status == 2);
    CHECK(count_lines(rk.err) == 1);
    CHECK(rk.err.rfind("error: " + (tmp.path / d / "tuning.json").string() + ": ", 0) == 0);
  }

  // With --report, such a file of an earlier run costs the page, not the run's outputs.
  const fs::path cfg = tmp.write("c.json", R"({"base": "paper", "simulation": {"duration": 1, "dt": 0.005}, "tuning": {
    "scenarios": [{"name": "line", "simulation": {"duration": 1, "dt": 0.005},
                   "target": {"type": "line", "start": [0, 1], "speed": 0.5, "heading": 0}, "terms": {"rms_error": 1}}]}})");
  const auto rs = run_ddtune(tmp, "staircase " + quoted(cfg) + " --budget-per-step 4 --max-sweeps 1 --no-plots --report --out " +
                                      quoted(tmp.path / "broken"));
  CHECK(rs.status == 0);
  CHECK(rs.err.find("staircase: warning: report.html not written: ") != std::string::npos);
  CHECK(fs::exists(tmp.path / "broken" / "staircase.json"));
  CHECK_FALSE(fs::exists(tmp.path / "broken" / "report.html"));
}

TEST_CASE("report: a long history is thinned to a bounded figure, and the page's size does not grow with it") {
  TempDir tmp("report_long_history");
  std::size_t size_at[2] = {0, 0};
  const int lengths[2] = {3000, 60000};
  for (int k = 0; k < 2; ++k) {
    const fs::path study = tmp.path / ("h" + std::to_string(k));
    fs::create_directories(study);
    nlohmann::json t = {{"method", "LN_BOBYQA"}, {"evaluations", lengths[k]}, {"history", nlohmann::json::array()}};
    for (int e = 1; e <= lengths[k]; ++e) t["history"].push_back({{"evaluations", e}, {"best_merit", 1.0 / e}});
    tmp.write("h" + std::to_string(k) + "/tuning.json", t.dump());
    const auto r = run_ddtune(tmp, "report " + quoted(study));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::string html = slurp(study / "report.html");
    size_at[k] = html.size();
    if (ddtune::gnuplot_available()) {
      CHECK(html.find("<figure id=\"fig-tuning-convergence\"><svg") != std::string::npos);
      CHECK(count(html, " evaluations, best merit ") <= 1501);
      CHECK(html.find("LN_BOBYQA: 1 evaluations, best merit 1<") != std::string::npos);  // the first point is kept
    }
  }
  CHECK(size_at[1] < size_at[0] * 5 / 4);  // 20 times the points, about the same page
}

TEST_CASE("report: SOURCE_DATE_EPOCH outside whole seconds from 1970 to the year 9999 is exit 2, naming it") {
  TempDir tmp("report_epoch");
  const fs::path study = tmp.path / "s";
  fs::create_directories(study);
  tmp.write("s/tuning.json", R"({"method": "LN_BOBYQA", "evaluations": 3, "history": []})");
  for (const char* bad : {"-1", "253402300800", "99999999999999999999", "1e9", "' 5'", "abc", "''"}) {
    CAPTURE(bad);
    const auto r = run_ddtune(tmp, std::string("SOURCE_DATE_EPOCH=") + bad, "report --no-plots " + quoted(study));
    CHECK(r.status == 2);
    CHECK(r.err.rfind("error: SOURCE_DATE_EPOCH: must be whole seconds since 1970", 0) == 0);
    CHECK(count(r.err, "\n") == 1);
  }
  const auto r = run_ddtune(tmp, "SOURCE_DATE_EPOCH=253402300799", "report --no-plots " + quoted(study));
  REQUIRE_MESSAGE(r.status == 0, r.err);
  CHECK(slurp(study / "report.html").find("9999-12-31") != std::string::npos);
}
