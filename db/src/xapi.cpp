// xAPI 1.0.3 statements (see xapi.hpp), plus the small pieces they need: SHA-1 for name-based
// UUIDs (RFC 4122 version 5), ISO 8601 durations and IRI segment encoding.
#include "lapknot/db/xapi.hpp"

#include <cmath>
#include <cstdio>
#include <map>

#include "lapknot/common/error.hpp"

namespace lapknot::db {

const std::array<std::uint8_t, 16> kDnsNamespace = {0x6b, 0xa7, 0xb8, 0x10, 0x9d, 0xad, 0x11, 0xd1,
                                                    0x80, 0xb4, 0x00, 0xc0, 0x4f, 0xd4, 0x30, 0xc8};
const std::array<std::uint8_t, 16> kUrlNamespace = {0x6b, 0xa7, 0xb8, 0x11, 0x9d, 0xad, 0x11, 0xd1,
                                                    0x80, 0xb4, 0x00, 0xc0, 0x4f, 0xd4, 0x30, 0xc8};

// SHA-1 as specified in FIPS 180-4: 512-bit blocks, 80 rounds. Used only for UUID v5 naming, where
// collision resistance is not a security property.
std::array<std::uint8_t, 20> sha1(std::string_view data) {
  std::uint32_t h[5] = {0x67452301u, 0xEFCDAB89u, 0x98BADCFEu, 0x10325476u, 0xC3D2E1F0u};
  const auto rotl = [](std::uint32_t x, int n) { return (x << n) | (x >> (32 - n)); };
  std::string message(data);
  const std::uint64_t bit_length = static_cast<std::uint64_t>(data.size()) * 8u;
  message.push_back(static_cast<char>(0x80));
  while (message.size() % 64 != 56) message.push_back('\0');
  for (int shift = 56; shift >= 0; shift -= 8) message.push_back(static_cast<char>((bit_length >> shift) & 0xffu));
  for (std::size_t block = 0; block < message.size(); block += 64) {
    std::uint32_t w[80];
    for (int i = 0; i < 16; ++i) {
      w[i] = 0;
      for (int b = 0; b < 4; ++b) {
        w[i] = (w[i] << 8) | static_cast<std::uint8_t>(message[block + static_cast<std::size_t>(4 * i + b)]);
      }
    }
    for (int i = 16; i < 80; ++i) w[i] = rotl(w[i - 3] ^ w[i - 8] ^ w[i - 14] ^ w[i - 16], 1);
    std::uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4];
    for (int i = 0; i < 80; ++i) {
      std::uint32_t f, k;
      if (i < 20) {
        f = (b & c) | (~b & d), k = 0x5A827999u;
      } else if (i < 40) {
        f = b ^ c ^ d, k = 0x6ED9EBA1u;
      } else if (i < 60) {
        f = (b & c) | (b & d) | (c & d), k = 0x8F1BBCDCu;
      } else {
        f = b ^ c ^ d, k = 0xCA62C1D6u;
      }
      const std::uint32_t next = rotl(a, 5) + f + e + k + w[i];
      e = d, d = c, c = rotl(b, 30), b = a, a = next;
    }
    h[0] += a, h[1] += b, h[2] += c, h[3] += d, h[4] += e;
  }
  std::array<std::uint8_t, 20> digest{};
  for (int i = 0; i < 20; ++i) digest[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(h[i / 4] >> (24 - 8 * (i % 4)));
  return digest;
}

std::string uuid_v5(const std::array<std::uint8_t, 16>& name_space, std::string_view name) {
  std::string input(reinterpret_cast<const char*>(name_space.data()), name_space.size());
  input.append(name);
  auto digest = sha1(input);
  digest[6] = static_cast<std::uint8_t>((digest[6] & 0x0f) | 0x50);  // version 5
  digest[8] = static_cast<std::uint8_t>((digest[8] & 0x3f) | 0x80);  // RFC 4122 variant
  std::string text;
  char hex[3];
  for (int i = 0; i < 16; ++i) {
    if (i == 4 || i == 6 || i == 8 || i == 10) text += '-';
    std::snprintf(hex, sizeof hex, "%02x", digest[static_cast<std::size_t>(i)]);
    text += hex;
  }
  return text;
}

std::string iso8601_duration(double seconds) {
  if (!(seconds >= 0.0) || !std::isfinite(seconds)) {
    throw InputError("attempt", "duration", "must be a finite, non-negative number of seconds");
  }
  // Whole hundredths first, so that 59.999 s becomes PT1M0.00S rather than PT60.00S.
  const auto hundredths = static_cast<long long>(std::llround(seconds * 100.0));
  const long long hours = hundredths / 360000, minutes = (hundredths / 6000) % 60, rest = hundredths % 6000;
  std::string text = "PT";
  if (hours > 0) text += std::to_string(hours) + "H";
  if (hours > 0 || minutes > 0) text += std::to_string(minutes) + "M";
  char secs[16];
  std::snprintf(secs, sizeof secs, "%lld.%02lldS", rest / 100, rest % 100);
  return text + secs;
}

std::string percent_encode(std::string_view text) {
  std::string encoded;
  for (unsigned char c : text) {
    const bool unreserved = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' ||
                            c == '.' || c == '_' || c == '~';
    if (unreserved) {
      encoded += static_cast<char>(c);
    } else {
      char hex[4];
      std::snprintf(hex, sizeof hex, "%%%02X", c);
      encoded += hex;
    }
  }
  return encoded;
}

namespace {

nlohmann::json agent(const std::string& name, const std::string& home_page, const std::string& account_name) {
  return {{"objectType", "Agent"}, {"name", name}, {"account", {{"homePage", home_page}, {"name", account_name}}}};
}

nlohmann::json language_map(const std::string& text) { return {{"en-US", text}}; }

// A device without what is local to the machine that recorded: "scripted:/home/x/left.json" and
// "igtl:10.0.0.5:18944" become "scripted" and "igtl" (issue 25: paths leaked into statements).
std::string device_kind(const std::string& device) { return device.substr(0, device.find(':')); }

// The versions of an attempt's result, oldest first, each a statement of its own: as recorded,
// each rescore, each override. The statement id names the version, so that a changed score is a
// new statement (an LRS keeps statements immutable and refuses a known id with new content) and
// the versions before it can be voided.
struct ResultVersion {
  std::string id_suffix;  // "" (as recorded), "/rescore/RUBRIC" or "/override/REVIEW"
  TimePoint at{};         // when this version came to be
};

std::vector<ResultVersion> result_versions(Database& database, const Attempt& attempt) {
  std::vector<ResultVersion> versions{{"", attempt.record.ended_at}};
  for (const auto& rescore : attempt.rescores) {
    versions.push_back({"/rescore/" + percent_encode(rescore.rubric_version), rescore.scored_at});
  }
  if (attempt.override_score) {
    // The effective score is the latest override (which outranks any rescore): it comes last.
    for (const auto& review : database.reviews_for_attempt(attempt.id)) {
      if (review.override_score) versions.push_back({"/override/" + std::to_string(review.id), *review.override_at});
    }
  }
  return versions;
}

std::string statement_id(const XapiOptions& options, const Attempt& attempt, const std::string& id_suffix) {
  const AttemptRecord& r = attempt.record;
  return uuid_v5(kUrlNamespace, options.activity_base + "/attempts/" + r.recording_checksum + "/" +
                                    format_timestamp(r.started_at) + "/" + std::to_string(attempt.id) + id_suffix);
}

}  // namespace

namespace {

// A statement's context: the registration, the curriculum as its parent activity, the platform,
// the devices, and the reviewing instructor (each instructor's name read once).
nlohmann::json xapi_context(Database& database, const XapiOptions& options, const Attempt& attempt, const Curriculum& curriculum,
                            const std::string& curriculum_iri, const std::string& account_name,
                            std::map<Id, std::string>& instructor_names) {
  const AttemptRecord& r = attempt.record;
  nlohmann::json context = {
      {"registration", uuid_v5(kUrlNamespace, options.activity_base + "/registrations/" +
                                                  percent_encode(account_name) + "/" + r.curriculum_hash)},
      {"contextActivities",
       {{"parent",
         nlohmann::json::array({{{"objectType", "Activity"},
                                 {"id", curriculum_iri},
                                 {"definition",
                                  {{"name", language_map(curriculum.name + " " + curriculum.version)},
                                   {"type", "http://adlnet.gov/expapi/activities/course"}}}}})}}},
      {"platform", "lapknot"},
      {"extensions",
       {{options.activity_base + "/extensions/curriculum-hash", r.curriculum_hash},
        {options.activity_base + "/extensions/devices",
         {{"left", device_kind(r.device_left)}, {"right", device_kind(r.device_right)}}}}}};
  if (attempt.reviewing_instructor_id) {
    const Id instructor_id = *attempt.reviewing_instructor_id;
    if (!instructor_names.count(instructor_id)) instructor_names[instructor_id] = database.find_instructor(instructor_id)->name;
    context["instructor"] = agent(instructor_names[instructor_id], options.account_home_page,
                                  "instructor-" + std::to_string(instructor_id));
  }
  return context;
}

// A statement's result. Statements of complete and incomplete attempts are as before schema
// version 7: an LRS holds them under their ids and refuses the same id with other content. Invalid
// attempts are new in version 7 (no stored row became invalid), so theirs can say so: terminated,
// no score, no success, not completed, and the status with its reason.
nlohmann::json xapi_result(const XapiOptions& options, const Attempt& attempt, bool invalid, bool passed) {
  const AttemptRecord& r = attempt.record;
  const double score = attempt.effective_score();
  const double seconds = std::chrono::duration<double>(r.ended_at - r.started_at).count();
  nlohmann::json result = {
      {"completion", !invalid},
      {"duration", iso8601_duration(seconds)},
      {"extensions",
       {{options.activity_base + "/extensions/rubric-version", attempt.effective_rubric_version()},
        {options.activity_base + "/extensions/knot-type", to_string(r.knot_type)},
        {options.activity_base + "/extensions/metrics", r.metrics}}}};
  if (invalid) {
    result["extensions"][options.activity_base + "/extensions/attempt-status"] = {{"status", to_string(r.status)},
                                                                                  {"reason", r.status_reason}};
  } else {
    result["score"] = {{"scaled", score / 100.0}, {"raw", score}, {"min", 0}, {"max", 100}};
    result["success"] = passed;
  }
  if (attempt.override_score) {
    result["extensions"][options.activity_base + "/extensions/computed-score"] =
        attempt.rescores.empty() ? r.score : attempt.rescores.back().score;
  }
  return result;
}

// The reads of xapi_statements, inside its snapshot: one statement per attempt of the cohort, in
// the order they ended.
nlohmann::json collect_xapi_statements(Database& database, const std::string& cohort, const XapiOptions& options) {
  const auto trainees = database.list_trainees(cohort);
  if (trainees.empty()) {
    throw InputError(database.path(), "--cohort", "no trainees in cohort '" + cohort + "'; see `lapknot trainee list`");
  }
  std::map<Id, Trainee> trainee_by_id;
  for (const auto& t : trainees) trainee_by_id[t.id] = t;
  std::map<std::string, Curriculum> curricula;
  std::map<Id, std::string> instructor_names;

  auto attempts = database.list_attempts(AttemptFilter{std::nullopt, cohort, std::nullopt});
  std::stable_sort(attempts.begin(), attempts.end(),
                   [](const Attempt& a, const Attempt& b) { return a.record.ended_at < b.record.ended_at; });

  nlohmann::json statements = nlohmann::json::array();
  for (const auto& attempt : attempts) {
    const AttemptRecord& r = attempt.record;
    const Trainee& trainee = trainee_by_id.at(r.trainee_id);
    if (!curricula.count(r.curriculum_hash)) {
      // The foreign key guarantees the row exists.
      curricula[r.curriculum_hash] = *database.find_curriculum(r.curriculum_hash);
    }
    const Curriculum& curriculum = curricula[r.curriculum_hash];
    const std::string curriculum_iri = options.activity_base + "/curricula/" + percent_encode(curriculum.name) + "/" +
                                       percent_encode(curriculum.version);
    const std::string exercise_iri = curriculum_iri + "/exercises/" + percent_encode(r.exercise_id);
    const std::string account_name = trainee.external_id.value_or("trainee-" + std::to_string(trainee.id));

    const bool passed = attempt.effective_passed();
    // An invalid attempt (a simulator fault stopped it) is reported as terminated, with no
    // success and no score, so that an LRS counts it neither as a pass nor as a fail.
    const bool invalid = r.status == AttemptStatus::kInvalid;
    const std::string verb = invalid ? "terminated" : passed ? "passed" : "failed";
    nlohmann::json context = xapi_context(database, options, attempt, curriculum, curriculum_iri, account_name, instructor_names);
    nlohmann::json result = xapi_result(options, attempt, invalid, passed);
    statements.push_back(
        {{"id", statement_id(options, attempt, result_versions(database, attempt).back().id_suffix)},
         {"version", "1.0.3"},
         {"actor", agent(trainee.display_name, options.account_home_page, account_name)},
         {"verb", {{"id", "http://adlnet.gov/expapi/verbs/" + verb}, {"display", language_map(verb)}}},
         {"object",
          {{"objectType", "Activity"},
           {"id", exercise_iri},
           {"definition",
            {{"name", language_map(r.exercise_id)}, {"type", "http://adlnet.gov/expapi/activities/assessment"}}}}},
         {"result", result},
         {"context", context},
         {"timestamp", format_timestamp(r.ended_at)}});
  }
  return statements;
}

}  // namespace

nlohmann::json xapi_voiding_statements(Database& database, const std::string& cohort, const XapiOptions& options) {
  nlohmann::json voids = nlohmann::json::array();
  database.read_snapshot([&] {
    if (database.list_trainees(cohort).empty()) {
      throw InputError(database.path(), "--cohort", "no trainees in cohort '" + cohort + "'; see `lapknot trainee list`");
    }
    for (const auto& attempt : database.list_attempts(AttemptFilter{std::nullopt, cohort, std::nullopt})) {
      const auto versions = result_versions(database, attempt);
      for (std::size_t i = 0; i + 1 < versions.size(); ++i) {
        const std::string voided = statement_id(options, attempt, versions[i].id_suffix);
        voids.push_back({{"id", uuid_v5(kUrlNamespace, options.activity_base + "/voided/" + voided)},
                         {"version", "1.0.3"},
                         {"actor", agent("lapknot", options.account_home_page, "lapknot")},
                         {"verb", {{"id", "http://adlnet.gov/expapi/verbs/voided"}, {"display", language_map("voided")}}},
                         {"object", {{"objectType", "StatementRef"}, {"id", voided}}},
                         {"timestamp", format_timestamp(versions[i + 1].at)}});
      }
    }
  });
  return voids;
}

nlohmann::json xapi_statements(Database& database, const std::string& cohort, const XapiOptions& options) {
  // One snapshot: writers committing meanwhile cannot make an attempt and its progress disagree.
  nlohmann::json result;
  database.read_snapshot([&] { result = collect_xapi_statements(database, cohort, options); });
  return result;
}

}  // namespace lapknot::db
