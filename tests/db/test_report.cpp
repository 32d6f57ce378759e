// Cohort report data and its CSV/JSON renderings, checked against the database with independent
// SQL (effective score = latest override, else latest rescore, else recorded score).
#include "lapknot/db/report.hpp"

#include <gtest/gtest.h>

#include <sstream>

#include "db_test_support.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/db/xapi.hpp"

namespace lapknot::db {
namespace {

class ReportTest : public testing::BackendTest {
 protected:
  void SetUp() override {
    BackendTest::SetUp();
    if (HasFatalFailure()) return;
    db_.emplace(Database::open(target_));
    cohort_ = testing::populate_sample_cohort(*db_);
  }
  // Effective scores of one trainee's attempts at one exercise, in attempt order, straight from SQL.
  std::vector<double> effective_scores(Id trainee, const std::string& exercise) {
    // Rescores of one millisecond in insertion order: SQLite's rowid, PostgreSQL's seq.
    const std::string order = postgres() ? "s.seq" : "s.rowid";
    auto q = db_->connection().prepare(R"sql(
      SELECT COALESCE(
        (SELECT override_score FROM reviews r WHERE r.attempt_id = a.id AND override_score IS NOT NULL
         ORDER BY override_at DESC, r.id DESC LIMIT 1),
        (SELECT score FROM attempt_scores s WHERE s.attempt_id = a.id ORDER BY scored_at DESC, )sql" + order + R"sql( DESC LIMIT 1),
        a.score)
      FROM attempts a WHERE a.trainee_id = ?1 AND a.exercise_id = ?2 ORDER BY a.ended_at, a.id)sql");
    q.bind(1, trainee).bind(2, exercise);
    std::vector<double> scores;
    while (q.step()) scores.push_back(q.column_double(0));
    return scores;
  }
  std::optional<Database> db_;
  testing::SampleCohort cohort_;
};
LAPKNOT_ON_BOTH_BACKENDS(ReportTest);

TEST_P(ReportTest, NumbersMatchTheDatabase) {
  const auto report = build_cohort_report(*db_, "2026-spring");
  ASSERT_EQ(report.trainees.size(), 3u) << "the other cohort's trainee must not appear";
  ASSERT_EQ(report.exercise_ids, (std::vector<std::string>{"single-throw", "square-knot"}));
  bool saw_rescore = false, saw_override = false;
  for (const auto& trainee : report.trainees) {
    ASSERT_EQ(trainee.exercises.size(), report.exercise_ids.size());
    for (const auto& row : trainee.exercises) {
      const auto expected = effective_scores(trainee.trainee.id, row.exercise_id);
      ASSERT_FALSE(expected.empty());
      ASSERT_EQ(row.attempts, static_cast<int>(expected.size()));
      ASSERT_EQ(row.curve.size(), expected.size());
      for (std::size_t i = 0; i < expected.size(); ++i) {
        EXPECT_EQ(row.curve[i].score, expected[i]) << trainee.trainee.display_name << " " << row.exercise_id << " #" << i;
        saw_rescore = saw_rescore || row.curve[i].attempt_id == cohort_.rescored_attempt;
        saw_override = saw_override || row.curve[i].attempt_id == cohort_.overridden_attempt;
      }
      EXPECT_EQ(row.best_score, *std::max_element(expected.begin(), expected.end()));
      EXPECT_EQ(row.latest_score, expected.back());
      const auto progress = db_->get_progress(trainee.trainee.id, row.exercise_id);
      ASSERT_TRUE(progress);
      EXPECT_EQ(row.status, progress->status);
      EXPECT_EQ(row.attempts_to_proficiency, progress->attempts_to_proficiency);
    }
  }
  EXPECT_TRUE(saw_rescore && saw_override) << "the sample must exercise both score sources";
}

TEST_P(ReportTest, OverrideAndRescoreShowUpInTheCurve) {
  const auto report = build_cohort_report(*db_, "2026-spring");
  for (const auto& trainee : report.trainees) {
    for (const auto& row : trainee.exercises) {
      for (const auto& point : row.curve) {
        if (point.attempt_id == cohort_.overridden_attempt) {
          EXPECT_EQ(point.score, 1.25);
        }
        if (point.attempt_id == cohort_.rescored_attempt) {
          EXPECT_EQ(point.score, 97.5);
          EXPECT_TRUE(point.passed);
        }
      }
    }
  }
}

TEST_P(ReportTest, UnknownCohortIsAClearError) {
  try {
    build_cohort_report(*db_, "2025-typo");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("2025-typo"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("lapknot trainee list"), std::string::npos);
  }
}

// Splits one CSV record (RFC 4180 quoting) into fields.
std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted && c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
      fields.back() += '"';
      ++i;
    } else if (c == '"') {
      quoted = !quoted;
    } else if (c == ',' && !quoted) {
      fields.emplace_back();
    } else {
      fields.back() += c;
    }
  }
  return fields;
}

TEST_P(ReportTest, CsvHasOneRowPerTraineeAndExerciseWithMatchingNumbers) {
  const auto report = build_cohort_report(*db_, "2026-spring");
  std::ostringstream out;
  write_csv(report, out);
  std::istringstream lines(out.str());
  std::string line;
  std::getline(lines, line);
  const auto header = split_csv(line);
  ASSERT_EQ(header.size(), 13u);
  EXPECT_EQ(header[2], "name");
  EXPECT_EQ(header[12], "invalid_attempts");
  std::size_t rows = 0;
  while (std::getline(lines, line)) {
    const auto fields = split_csv(line);
    ASSERT_EQ(fields.size(), header.size()) << line;
    const auto& trainee = report.trainees[rows / 2];
    const auto& row = trainee.exercises[rows % 2];
    EXPECT_EQ(std::stoll(fields[0]), trainee.trainee.id);
    EXPECT_EQ(fields[4], row.exercise_id);
    EXPECT_EQ(fields[5], status_text(row));
    EXPECT_EQ(std::stoi(fields[6]), row.attempts);
    // Two decimals in the file: equal to within half a hundredth.
    EXPECT_NEAR(std::stod(fields[9]), *row.best_score, 0.005);
    EXPECT_NEAR(std::stod(fields[10]), *row.latest_score, 0.005);
    const auto curve_points = std::count(fields[11].begin(), fields[11].end(), ';') + 1;
    EXPECT_EQ(curve_points, row.attempts);
    EXPECT_EQ(std::stoi(fields[12]), row.invalid);
    if (trainee.trainee.display_name.front() == '=') {
      EXPECT_EQ(fields[2], "'" + trainee.trainee.display_name) << "formula cells are defused";
    } else {
      EXPECT_EQ(fields[2], trainee.trainee.display_name) << "quotes survive CSV quoting";
    }
    ++rows;
  }
  EXPECT_EQ(rows, 3u * 2u);
}

// Issue 28.12: spreadsheets also run a formula after a leading TAB or CR (OWASP's list).
TEST_P(ReportTest, CsvDefusesFormulasAfterALeadingTabOrCarriageReturn) {
  const std::vector<std::string> names = {"\t=HYPERLINK(1)", "\r=1+1", "=1+1", "+1", "-1", "@SUM(A1)"};
  for (std::size_t i = 0; i < names.size(); ++i) {
    const Trainee t = db_->add_trainee({names[i], "formulas", std::nullopt});
    db_->insert_attempt(testing::make_attempt(t.id, "single-throw", 500 + static_cast<int>(i)), {});
  }
  std::ostringstream out;
  write_csv(build_cohort_report(*db_, "formulas"), out);
  const std::string text = out.str();
  for (const auto& name : names) {
    EXPECT_NE(text.find("'" + name), std::string::npos) << "not defused: " << name;
  }
}

TEST_P(ReportTest, JsonCarriesTheSameNumbersAndVerbatimNames) {
  const auto report = build_cohort_report(*db_, "2026-spring");
  const auto json = to_json(report);
  EXPECT_EQ(json["cohort"], "2026-spring");
  ASSERT_EQ(json["trainees"].size(), 3u);
  for (std::size_t t = 0; t < 3; ++t) {
    const auto& jt = json["trainees"][t];
    EXPECT_EQ(jt["name"], report.trainees[t].trainee.display_name);
    for (std::size_t e = 0; e < 2; ++e) {
      const auto& row = report.trainees[t].exercises[e];
      const auto& je = jt["exercises"][e];
      EXPECT_EQ(je["attempts"], row.attempts);
      EXPECT_EQ(je["best_score"].get<double>(), *row.best_score);
      EXPECT_EQ(je["learning_curve"].size(), row.curve.size());
      EXPECT_EQ(je["learning_curve"].back()["score"].get<double>(), *row.latest_score);
    }
  }
}

// Issue 28.7: text stored before invalid UTF-8 was refused (here written into the file directly)
// made the JSON and xAPI exports of the whole cohort fail; they now carry U+FFFD in its place.
// PostgreSQL refuses such text itself, so there the case cannot arise.
TEST_P(ReportTest, ExportsAreValidJsonWhateverTextIsStored) {
  const Id ada = cohort_.spring.front().id;
  auto update = db_->connection().prepare("UPDATE trainees SET display_name = ?1 WHERE id = ?2");
  update.bind(1, std::string_view("Ada \xFF")).bind(2, ada);
  if (postgres()) {
    EXPECT_THROW(update.run(), DatabaseError) << "PostgreSQL stored text that is not UTF-8";
    return;
  }
  update.run();
  db_->connection().prepare("UPDATE instructors SET name = ?1").bind(1, std::string_view("Dr. \xFE")).run();
  const auto report = to_json(build_cohort_report(*db_, "2026-spring"));
  EXPECT_THROW((void)report.dump(), nlohmann::json::type_error) << "the strict writer refuses the stored text";
  const auto json = nlohmann::json::parse(export_json_text(report));
  EXPECT_NE(json.dump().find("\"Ada \xEF\xBF\xBD\""), std::string::npos) << json.dump();
  EXPECT_EQ(json["trainees"].size(), 3u);
  const auto statements = xapi_statements(*db_, "2026-spring");
  const auto xapi = nlohmann::json::parse(export_json_text(statements));
  ASSERT_EQ(xapi.size(), statements.size());
  EXPECT_NE(xapi.dump().find("Ada \xEF\xBF\xBD"), std::string::npos);
  EXPECT_NE(xapi.dump().find("Dr. \xEF\xBF\xBD"), std::string::npos);
}

TEST(HtmlEscape, EscapesEveryMarkupCharacter) {
  EXPECT_EQ(html_escape("<a href=\"x\">Tom & Jerry's</a>"), "&lt;a href=&quot;x&quot;&gt;Tom &amp; Jerry&#39;s&lt;/a&gt;");
  EXPECT_EQ(html_escape("plain"), "plain");
}

}  // namespace
}  // namespace lapknot::db
