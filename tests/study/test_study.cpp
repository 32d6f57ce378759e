// The study on its reduced (CI) grid: convergence orders of the Euler-type methods on the smooth
// scene, the stability map against the predicted explicit limit, and the writers' output parsed back.
#include "lapknot/study/study.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "lapknot/common/error.hpp"

using namespace lapknot::study;

namespace {

// One study run shared by the tests (it is the expensive part: ~0.4 s in Release). 0.128 s of
// the swing on a 40-node thread: the same first-order behaviour as 120 nodes (orders 0.91-1.02
// against 0.89-0.99), at a quarter of the cost, because the explicit limit is 3x longer and every
// step 3x cheaper; this keeps the ASan build of this executable within its time budget.
const StudyResult& quick_result() {
  static const StudyResult result = [] {
    StudyPlan plan = quick_plan();
    plan.samples = 4;
    plan.node_count = 40;
    return run_study(plan);
  }();
  return result;
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, sep)) out.push_back(field);
  if (!line.empty() && line.back() == sep) out.push_back("");
  return out;
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

TEST(Study, EulerTypeMethodsAreFirstOrderOnTheSmoothScene) {
  // Halving dt must halve the error of a first-order method: observed order log2(e(2h) / e(h)) = 1
  // asymptotically. The window [0.7, 1.5] allows for (a) the pre-asymptotic O(h^2) terms at the
  // coarse end, which pull the order below 1 (0.91 on this grid's coarsest halving, 0.55 at 4 ms in
  // the full study), and
  // (b) the reference's own first-order error (it runs at 1/4 or 1/8 of the finest dt), which makes
  // the measured error e(h) - e(h_ref) shrink faster than e(h) and pushes the order up to at most
  // log2((2h - h_ref) / (h - h_ref)) = 1.2 for h_ref = h / 4. Half order (0.5) and second order
  // (2) are both outside it, so the assertion tells the orders apart.
  const StudyResult& result = quick_result();
  std::map<std::string, int> orders_seen;
  for (const RunRow& r : result.rows) {
    ASSERT_EQ(r.status, "ok") << r.material << " " << r.method << " dt " << r.dt;
    EXPECT_TRUE(std::isfinite(r.rms_error));
    // The soft thread's implicit runs are not in their asymptotic range (the stretch waves the
    // explicit reference keeps are damped out by backward Euler at these dt): see docs/study.md.
    const bool asymptotic = r.material == "nylon" || r.method == "semi-implicit";
    if (r.order == 0 || !asymptotic) continue;
    EXPECT_GE(r.order, 0.7) << r.material << " " << r.method << " dt " << r.dt;
    EXPECT_LE(r.order, 1.5) << r.material << " " << r.method << " dt " << r.dt;
    ++orders_seen[r.material + " " + r.method];
  }
  // Every Euler-type method has its orders checked: implicit-1/2/3 on nylon, the explicit on soft.
  EXPECT_EQ(orders_seen.size(), 4u);
  for (const auto& [series, n] : orders_seen) EXPECT_GE(n, 1) << series;
  // The errors are small against the 2 mm swing amplitude.
  for (const RunRow& r : result.rows) EXPECT_LT(r.rms_error, 2e-4) << r.method;
}

TEST(Study, ExplicitSchemeIsFarMoreAccurateButDearerThanTheImplicitAtHapticRate) {
  // Work-precision in two lines, on the softened thread: the explicit scheme even at its largest
  // stable dt (31 us here) is more accurate than implicit-1 at its finest (250 us) by more than an
  // order of magnitude (the implicit runs sit on the stretch-wave plateau, docs/study.md), and it
  // costs more than twice what implicit-1 costs at the haptic 1 ms step (32 steps per implicit
  // step, each ~3x cheaper: ~8x measured). CPU times vary on a shared machine; the factor 2
  // leaves room for that.
  const StudyResult& result = quick_result();
  double explicit_error = 0, implicit_error = 1, explicit_cost = 1e9, implicit_cost = 0;
  for (const RunRow& r : result.rows) {
    if (r.material != "soft") continue;
    if (r.method == "semi-implicit") {
      explicit_error = std::max(explicit_error, r.rms_error);
      explicit_cost = std::min(explicit_cost, r.cpu_per_sim_second);
    }
    if (r.method == "implicit-1") {
      implicit_error = std::min(implicit_error, r.rms_error);
      if (std::abs(r.dt - 1e-3) < 1e-9) implicit_cost = r.cpu_per_sim_second;
    }
  }
  ASSERT_GT(implicit_cost, 0) << "no implicit-1 run at 1 ms";
  EXPECT_LT(explicit_error * 10, implicit_error);
  EXPECT_GT(explicit_cost, 2 * implicit_cost) << "explicit " << explicit_cost << " s/s, implicit " << implicit_cost << " s/s";
}

static void csv_parses_back_with_one_row_per_run() {
  const StudyResult& result = quick_result();
  std::istringstream csv(study_csv(result));
  std::string line;
  ASSERT_TRUE(std::getline(csv, line));
  const auto header = split(line, ',');
  ASSERT_EQ(header.size(), 16u);
  EXPECT_EQ(header[0], "scene");
  EXPECT_EQ(header[7], "rms_error_m");
  std::size_t rows = 0;
  while (std::getline(csv, line)) {
    const auto fields = split(line, ',');
    ASSERT_EQ(fields.size(), header.size()) << line;
    const RunRow& r = result.rows[rows];
    EXPECT_EQ(fields[0], r.scene);
    EXPECT_EQ(fields[2], r.method);
    // Numbers round-trip to 6 significant digits.
    EXPECT_NEAR(std::stod(fields[3]) / r.dt, 1.0, 1e-5);
    EXPECT_NEAR(std::stod(fields[7]) / r.rms_error, 1.0, 1e-5);
    ++rows;
  }
  EXPECT_EQ(rows, result.rows.size());
}

static void svg_has_one_polyline_per_method_and_material() {
  const StudyResult& result = quick_result();
  const std::string svg = study_svg(result, "swing");
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  std::set<std::string> series;
  for (const RunRow& r : result.rows) series.insert(r.method + " (" + r.material + ")");
  EXPECT_EQ(count(svg, "<polyline"), series.size());
  for (const std::string& s : series) EXPECT_NE(svg.find("data-series=\"" + s + "\""), std::string::npos) << s;
  // Every run is a point; every element opened is closed (self-closing or paired text).
  EXPECT_EQ(count(svg, "<circle"), result.rows.size());
  EXPECT_EQ(count(svg, "<text"), count(svg, "</text>"));
  // A scene without runs says so instead of drawing empty axes.
  EXPECT_NE(study_svg(result, "knot").find("no successful runs"), std::string::npos);
}

static void markdown_has_a_table_row_per_run_and_the_budget_table() {
  const StudyResult& result = quick_result();
  const std::string md = study_markdown(result);
  EXPECT_NE(md.find("### swing"), std::string::npos);
  std::size_t run_rows = 0;
  std::istringstream in(md);
  for (std::string line; std::getline(in, line);)
    if (line.rfind("| nylon |", 0) == 0 || line.rfind("| soft |", 0) == 0) ++run_rows;
  EXPECT_EQ(run_rows, result.rows.size());
  EXPECT_NE(md.find("Fastest run within an RMS error budget"), std::string::npos);
}

static void files_are_written_and_read_back() {
  const auto dir = std::filesystem::temp_directory_path() / "lapknot_test_study";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "study.csv").string();
  const std::string text = study_csv(quick_result());
  write_file(path, text);
  std::ifstream in(path, std::ios::binary);
  const std::string back((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(back, text);
  std::filesystem::remove_all(dir);
  EXPECT_THROW(write_file((dir / "missing" / "x.csv").string(), text), lapknot::InputError);
}

// The result files, checked together on one study run (each TEST is its own process under ctest,
// and the study is the expensive part: one run instead of four keeps the ASan build in budget).
TEST(Study, ResultFilesParseBackAndDescribeEveryRun) {
  csv_parses_back_with_one_row_per_run();
  svg_has_one_polyline_per_method_and_material();
  markdown_has_a_table_row_per_run_and_the_budget_table();
  files_are_written_and_read_back();
}

TEST(Study, UnknownSceneIsAnInputErrorListingTheScenes) {
  try {
    find_scene(reference_scenes(), "lasso");
    FAIL() << "no error";
  } catch (const lapknot::InputError& e) {
    EXPECT_EQ(e.field(), "--scene");
    EXPECT_NE(std::string(e.what()).find("swing, whip, knot, drape"), std::string::npos) << e.what();
  }
}

TEST(Study, StabilityMapAgreesWithThePredictedExplicitLimit) {
  // The reduced map. Backward Euler is stable in every cell (it is unconditionally stable for the
  // linear part and the cells stay near the linear regime). The explicit scheme must be stable
  // where dt is below 0.8 x its predicted limit and unstable where dt is above 1.5 x it: the
  // prediction (highest zig-zag modes of a straight thread) is then confirmed on both sides.
  const auto cells = run_stability_map(quick_stability_plan());
  ASSERT_EQ(cells.size(), 3u * 3u * 2u);
  int checked_stable = 0, checked_unstable = 0;
  for (const StabilityCell& c : cells) {
    const std::string where = c.method + " E " + std::to_string(c.youngs_modulus) + " dt " + std::to_string(c.dt);
    if (c.method != "semi-implicit") {
      EXPECT_TRUE(c.stable) << where << ": " << c.reason;
      EXPECT_LT(c.max_strain, 0.01) << where;
      continue;
    }
    if (c.dt < 0.8 * c.explicit_limit) {
      EXPECT_TRUE(c.stable) << where << ": " << c.reason;
      ++checked_stable;
    }
    if (c.dt > 1.5 * c.explicit_limit) {
      EXPECT_FALSE(c.stable) << where;
      ++checked_unstable;
    }
  }
  EXPECT_GE(checked_stable, 1);
  EXPECT_GE(checked_unstable, 5);
  // Writers: one CSV row per cell, one SVG panel per method and node count, a table per panel.
  std::istringstream csv(stability_csv(cells));
  std::string line;
  std::size_t lines = 0;
  while (std::getline(csv, line)) ++lines;
  EXPECT_EQ(lines, cells.size() + 1);
  const std::string svg = stability_svg(cells);
  EXPECT_EQ(count(svg, "class=\"panel\""), 2u);
  EXPECT_EQ(count(svg, "<rect x="), cells.size());
  EXPECT_EQ(count(stability_markdown(cells), "| dt \\ E |"), 2u);
}
