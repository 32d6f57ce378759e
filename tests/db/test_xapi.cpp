// xAPI 1.0.3 statements: required properties present and well-formed (UUIDs, ISO 8601 durations and
// timestamps, IRIs), values agreeing with the database; plus the SHA-1 and UUID v5 building blocks
// against their published test vectors.
#include "lapknot/db/xapi.hpp"

#include <gtest/gtest.h>

#include <algorithm>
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

// Parses "PT[nH][nM]n.nnS" (exactly two decimals, as xAPI's 0.01 s precision) back to seconds, or
// -1 if malformed. Hand-written: std::regex trips GCC 12 warnings under the sanitizer build.
double duration_seconds(const std::string& text) {
  if (text.rfind("PT", 0) != 0 || text.back() != 'S') return -1;
  double total = 0.0;
  std::size_t pos = 2;
  for (const auto& [unit, factor] : {std::pair{'H', 3600.0}, std::pair{'M', 60.0}}) {
    const auto end = text.find(unit, pos);
    if (end == std::string::npos) continue;
    const std::string digits = text.substr(pos, end - pos);
    if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) return -1;
    total += factor * std::stod(digits);
    pos = end + 1;
  }
  const std::string seconds = text.substr(pos, text.size() - 1 - pos);
  const auto dot = seconds.find('.');
  if (dot == std::string::npos || dot == 0 || seconds.size() - dot - 1 != 2 ||
      seconds.find_first_not_of("0123456789.") != std::string::npos) {
    return -1;
  }
  return total + std::stod(seconds);
}

// RFC 4122 text form of a version-5 UUID: 8-4-4-4-12 lowercase hex, version 5, variant 10xx.
bool is_uuid_v5(const std::string& text) {
  if (text.size() != 36) return false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const bool dash = i == 8 || i == 13 || i == 18 || i == 23;
    const char c = text[i];
    if (dash != (c == '-')) return false;
    if (!dash && !((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  }
  return text[14] == '5' && std::string("89ab").find(text[19]) != std::string::npos;
}

TEST(XapiTestHelpers, RecogniseGoodAndBadForms) {
  EXPECT_EQ(duration_seconds("PT1M52.30S"), 112.3);
  EXPECT_EQ(duration_seconds("PT1H0M0.00S"), 3600.0);
  EXPECT_EQ(duration_seconds("PT52.3S"), -1);
  EXPECT_EQ(duration_seconds("P1M52.30S"), -1);
  EXPECT_TRUE(is_uuid_v5("886313e1-3b8a-5372-9b90-0c9aee199e5d"));
  EXPECT_FALSE(is_uuid_v5("886313e1-3b8a-4372-9b90-0c9aee199e5d"));
  EXPECT_FALSE(is_uuid_v5("886313e1-3b8a-5372-7b90-0c9aee199e5d"));
}

using XapiTest = testing::BackendTest;
LAPKNOT_ON_BOTH_BACKENDS(XapiTest);

TEST_P(XapiTest, StatementsHaveEveryRequiredPropertyAndMatchTheDatabase) {
  auto db = Database::open(target_);
  const auto sample = testing::populate_sample_cohort(db);
  const XapiOptions options;
  const auto statements = xapi_statements(db, "2026-spring", options);
  const auto attempts = db.list_attempts({std::nullopt, "2026-spring", std::nullopt});
  ASSERT_EQ(statements.size(), attempts.size()) << "one statement per attempt, other cohorts excluded";

  std::set<std::string> ids;
  TimePoint previous{};
  bool saw_instructor = false;
  for (const auto& s : statements) {
    ASSERT_TRUE(s.contains("id") && s.contains("actor") && s.contains("verb") && s.contains("object") &&
                s.contains("result") && s.contains("context") && s.contains("timestamp"))
        << s.dump(2);
    EXPECT_TRUE(is_uuid_v5(s["id"])) << s["id"];
    EXPECT_TRUE(ids.insert(s["id"].get<std::string>()).second) << "statement ids must be unique";
    EXPECT_TRUE(is_uuid_v5(s["context"]["registration"]));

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

// Issue 25: an override or a rescore is a new statement (an LRS keeps a statement id's content
// for ever), and the statements it supersedes are voided; no local path reaches a statement.
TEST_P(XapiTest, ARescoreOrAnOverrideIsANewStatementAndVoidsTheOldOne) {
  auto db = Database::open(target_);
  const auto sample = testing::populate_sample_cohort(db);
  const XapiOptions options;
  const auto id_of = [&](Id attempt_id) {
    const auto attempts = db.list_attempts({std::nullopt, "2026-spring", std::nullopt});
    auto statements = xapi_statements(db, "2026-spring", options);
    std::vector<Attempt> ordered = attempts;
    std::stable_sort(ordered.begin(), ordered.end(),
                     [](const Attempt& a, const Attempt& b) { return a.record.ended_at < b.record.ended_at; });
    for (std::size_t i = 0; i < ordered.size(); ++i) {
      if (ordered[i].id == attempt_id) return statements[i]["id"].get<std::string>();
    }
    return std::string();
  };
  const auto voided_ids = [&] {
    std::set<std::string> ids;
    for (const auto& v : xapi_voiding_statements(db, "2026-spring", options)) {
      EXPECT_EQ(v["verb"]["id"], "http://adlnet.gov/expapi/verbs/voided");
      EXPECT_EQ(v["object"]["objectType"], "StatementRef");
      EXPECT_TRUE(is_uuid_v5(v["id"])) << v["id"];
      ids.insert(v["object"]["id"].get<std::string>());
    }
    return ids;
  };
  // The sample has one rescored and one overridden attempt: each voids its recorded statement.
  const auto before = voided_ids();
  EXPECT_EQ(before.size(), 2u);
  const std::string overridden = id_of(sample.overridden_attempt);
  EXPECT_EQ(before.count(overridden), 0u) << "the current statement is voided";

  const auto reviewer = db.find_or_add_instructor("Dr. Osler");
  db.add_review({sample.overridden_attempt, reviewer.id, std::nullopt, "second look", 64.0, "re-watched"}, std::nullopt);
  const std::string after = id_of(sample.overridden_attempt);
  EXPECT_NE(after, overridden) << "a new score kept the old statement id";
  const auto voided = voided_ids();
  EXPECT_EQ(voided.size(), 3u);
  EXPECT_EQ(voided.count(overridden), 1u) << "the superseded override is not voided";
  EXPECT_EQ(xapi_voiding_statements(db, "2026-spring", options), xapi_voiding_statements(db, "2026-spring", options));

  for (const auto& s : xapi_statements(db, "2026-spring", options)) {
    const std::string text = s.dump();
    EXPECT_EQ(text.find(".lkrec"), std::string::npos) << "a recording path in " << text;
    const auto devices = s["context"]["extensions"][options.activity_base + "/extensions/devices"];
    EXPECT_EQ(devices["left"].get<std::string>().find(':'), std::string::npos) << devices;
  }
}

}  // namespace
}  // namespace lapknot::db
