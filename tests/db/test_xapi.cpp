// xAPI 1.0.3 statements: required properties present and well-formed (UUIDs, ISO 8601 durations and
// timestamps, IRIs), values agreeing with the database; plus the SHA-1 and UUID v5 building blocks
// against their published test vectors.
#include "lapknot/db/xapi.hpp"

#include <gtest/gtest.h>

#include <regex>
#include <set>

#include "db_test_support.hpp"
#include "lapknot/common/error.hpp"

namespace lapknot::db {
namespace {

std::string hex(const std::array<std::uint8_t, 20>& digest) {
  std::string text;
  char byte[3];
  for (auto b : digest) {
    std::snprintf(byte, sizeof byte, "%02x", b);
    text += byte;
  }
  return text;
}

TEST(Sha1, MatchesFips180TestVectors) {
  EXPECT_EQ(hex(sha1("")), "da39a3ee5e6b4b0d3255bfef95601890afd80709");
  EXPECT_EQ(hex(sha1("abc")), "a9993e364706816aba3e25717850c26c9cd0d89d");
  // 56 bytes: the padding spills into a second block.
  EXPECT_EQ(hex(sha1("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq")),
            "84983e441c3bd26ebaae4aa1f95129e5e54670f1");
  EXPECT_EQ(hex(sha1(std::string(1000000, 'a'))), "34aa973cd4c4daa4f61eeb2bdbad27316534016f");
}

TEST(UuidV5, MatchesTheWellKnownDnsExample) {
  // uuid5(NAMESPACE_DNS, "python.org"), the example in Python's uuid documentation.
  EXPECT_EQ(uuid_v5(kDnsNamespace, "python.org"), "886313e1-3b8a-5372-9b90-0c9aee199e5d");
  EXPECT_NE(uuid_v5(kUrlNamespace, "python.org"), uuid_v5(kDnsNamespace, "python.org"));
}

TEST(Iso8601Duration, FormatsHundredthsAndCarriesRounding) {
  EXPECT_EQ(iso8601_duration(112.3), "PT1M52.30S");
  EXPECT_EQ(iso8601_duration(0.0), "PT0.00S");
  EXPECT_EQ(iso8601_duration(59.999), "PT1M0.00S");
  EXPECT_EQ(iso8601_duration(3725.5), "PT1H2M5.50S");
  EXPECT_EQ(iso8601_duration(3600.0), "PT1H0M0.00S");
  EXPECT_THROW(iso8601_duration(-1.0), InputError);
  EXPECT_THROW(iso8601_duration(std::nan("")), InputError);
}

TEST(PercentEncode, KeepsUnreservedAndEncodesTheRest) {
  EXPECT_EQ(percent_encode("square-knot_v1.0~"), "square-knot_v1.0~");
  EXPECT_EQ(percent_encode("a b/c?é"), "a%20b%2Fc%3F%C3%A9");
}

// Parses "PT[nH][nM]n.nnS" back to seconds (-1 if malformed).
double duration_seconds(const std::string& text) {
  static const std::regex form(R"(PT(?:(\d+)H)?(?:(\d+)M)?(\d+(?:\.\d+)?)S)");
  std::smatch m;
  if (!std::regex_match(text, m, form)) return -1;
  return (m[1].matched ? 3600.0 * std::stod(m[1]) : 0.0) + (m[2].matched ? 60.0 * std::stod(m[2]) : 0.0) +
         std::stod(m[3]);
}

using XapiTest = testing::ScratchDir;

TEST_F(XapiTest, StatementsHaveEveryRequiredPropertyAndMatchTheDatabase) {
  auto db = Database::open(file("lapknot.db"));
  const auto sample = testing::populate_sample_cohort(db);
  const XapiOptions options;
  const auto statements = xapi_statements(db, "2026-spring", options);
  const auto attempts = db.list_attempts({std::nullopt, "2026-spring", std::nullopt});
  ASSERT_EQ(statements.size(), attempts.size()) << "one statement per attempt, other cohorts excluded";

  const std::regex uuid("[0-9a-f]{8}-[0-9a-f]{4}-5[0-9a-f]{3}-[89ab][0-9a-f]{3}-[0-9a-f]{12}");
  std::set<std::string> ids;
  TimePoint previous{};
  bool saw_instructor = false;
  for (const auto& s : statements) {
    ASSERT_TRUE(s.contains("id") && s.contains("actor") && s.contains("verb") && s.contains("object") &&
                s.contains("result") && s.contains("context") && s.contains("timestamp"))
        << s.dump(2);
    EXPECT_TRUE(std::regex_match(s["id"].get<std::string>(), uuid)) << s["id"];
    EXPECT_TRUE(ids.insert(s["id"].get<std::string>()).second) << "statement ids must be unique";
    EXPECT_TRUE(std::regex_match(s["context"]["registration"].get<std::string>(), uuid));

    // Find the attempt this statement describes through its timestamp and the actor.
    const TimePoint ended = parse_timestamp(s["timestamp"], "statement", "timestamp");
    EXPECT_GE(ended, previous) << "statements are in time order";
    previous = ended;
    const Attempt* attempt = nullptr;
    for (const auto& a : attempts) {
      if (a.record.ended_at == ended) attempt = &a;
    }
    ASSERT_NE(attempt, nullptr);
    const auto trainee = db.find_trainee(attempt->record.trainee_id);

    EXPECT_EQ(s["actor"]["objectType"], "Agent");
    EXPECT_EQ(s["actor"]["name"], trainee->display_name);
    EXPECT_EQ(s["actor"]["account"]["homePage"], options.account_home_page);
    EXPECT_FALSE(s["actor"]["account"]["name"].get<std::string>().empty());

    const bool passed = attempt->effective_passed();
    EXPECT_EQ(s["verb"]["id"], std::string("http://adlnet.gov/expapi/verbs/") + (passed ? "passed" : "failed"));
    EXPECT_EQ(s["verb"]["display"]["en-US"], passed ? "passed" : "failed");
    EXPECT_EQ(s["result"]["success"], passed);
    EXPECT_EQ(s["result"]["completion"], true);

    const auto& score = s["result"]["score"];
    EXPECT_EQ(score["raw"].get<double>(), attempt->effective_score());
    EXPECT_DOUBLE_EQ(score["scaled"].get<double>(), attempt->effective_score() / 100.0);
    EXPECT_GE(score["scaled"].get<double>(), 0.0);
    EXPECT_LE(score["scaled"].get<double>(), 1.0);
    EXPECT_EQ(score["min"], 0);
    EXPECT_EQ(score["max"], 100);

    const double seconds = std::chrono::duration<double>(attempt->record.ended_at - attempt->record.started_at).count();
    // Hundredths in the text: within half of one.
    EXPECT_NEAR(duration_seconds(s["result"]["duration"]), seconds, 0.005) << s["result"]["duration"];

    const std::string object_id = s["object"]["id"];
    const std::string parent_id = s["context"]["contextActivities"]["parent"][0]["id"];
    EXPECT_EQ(object_id.rfind(options.activity_base + "/curricula/", 0), 0u) << object_id;
    EXPECT_EQ(object_id.rfind(parent_id + "/exercises/", 0), 0u) << "the exercise lives under its curriculum";
    EXPECT_EQ(object_id.substr(object_id.rfind('/') + 1), attempt->record.exercise_id);
    EXPECT_EQ(s["object"]["definition"]["name"]["en-US"], attempt->record.exercise_id);

    if (attempt->id == sample.overridden_attempt) {
      saw_instructor = true;
      EXPECT_EQ(s["context"]["instructor"]["name"], sample.reviewer.name);
      EXPECT_EQ(score["raw"].get<double>(), 1.25);
    } else {
      EXPECT_FALSE(s["context"].contains("instructor")) << "only reviewed attempts name an instructor";
    }
  }
  EXPECT_TRUE(saw_instructor);
  // Deterministic: a second export gives the same statement ids.
  EXPECT_EQ(xapi_statements(db, "2026-spring", options)[0]["id"], statements[0]["id"]);
}

}  // namespace
}  // namespace lapknot::db
