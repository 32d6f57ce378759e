// lapknot serve over HTTP: logins, sessions, CSRF, the login limit, every role boundary (each
// refused request changes nothing in the database), the review form's input errors, rescores,
// exports.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "lapknot/common/error.hpp"
#include "lapknot/db/report.hpp"
#include "web_test_support.hpp"

namespace lapknot::web {
namespace {

using testing::kPassword;
using testing::Login;
using testing::reader;
using testing::set_cookie_value;

class WebServerTest : public testing::ServerTest {
 protected:
  httplib::Result get(const std::string& path, const Login& who) { return client().Get(path.c_str(), who.headers()); }
  httplib::Result post(const std::string& path, const Login& who, httplib::Params params) {
    return client().Post(path.c_str(), who.headers(), params);
  }
  static httplib::Params full_review(const std::string& csrf) {
    httplib::Params p{{"csrf", csrf}, {"comment", "tidy second throw"}, {"override", "88.5"},
                      {"reason", "the video shows the knot held"}};
    for (int i = 1; i <= 7; ++i) p.emplace("osats_" + std::to_string(i), std::to_string(1 + i % 5));
    return p;
  }
  std::string attempt_path(db::Id id) const { return "/attempts/" + std::to_string(id); }
  // Asserts that the request is refused with `status` and that the database did not change.
  template <typename Request>
  void expect_refused_unchanged(int status, Request request, const std::string& what) {
    const std::string before = database_state();
    auto result = request();
    ASSERT_TRUE(result) << what;
    EXPECT_EQ(result->status, status) << what << ": " << result->body;
    EXPECT_EQ(database_state(), before) << what << " changed the database";
  }
};

TEST_F(WebServerTest, ALoginSetsAnHttpOnlySameSiteStrictSessionCookieAndIsAudited) {
  auto result = post_login("halsted", kPassword, "/review");
  ASSERT_TRUE(result);
  EXPECT_EQ(result->status, 303);
  EXPECT_EQ(result->get_header_value("Location"), "/review");
  const std::string cookie = result->get_header_value("Set-Cookie");
  EXPECT_EQ(set_cookie_value(result, "lapknot_session").size(), 64u) << cookie;
  EXPECT_NE(cookie.find("HttpOnly"), std::string::npos) << cookie;
  EXPECT_NE(cookie.find("SameSite=Strict"), std::string::npos) << cookie;
  EXPECT_EQ(cookie.find("Secure"), std::string::npos) << "Secure only when served behind TLS: " << cookie;
  auto db = db::Database::open(database_path_, reader());
  const auto audit = db.list_audit();
  ASSERT_FALSE(audit.empty());
  EXPECT_EQ(audit[0].action, db::AuditAction::kLogin);
  EXPECT_EQ(audit[0].user_name, "halsted");
}

TEST_F(WebServerTest, AWrongPasswordOrUnknownUserGetsNoSession) {
  for (const auto& [user, password] : {std::pair{"halsted", "wrong"}, std::pair{"nobody", kPassword}}) {
    auto result = post_login(user, password);
    EXPECT_EQ(result->status, 401) << user;
    EXPECT_EQ(set_cookie_value(result, "lapknot_session"), "") << user;
    EXPECT_NE(result->body.find("Wrong user or password"), std::string::npos);
  }
  auto db = db::Database::open(database_path_, reader());
  const auto audit = db.list_audit();
  EXPECT_EQ(audit[0].action, db::AuditAction::kLoginRefused);
  EXPECT_NE(audit[0].detail.find("nobody"), std::string::npos) << audit[0].detail;
}

TEST_F(WebServerTest, ALoginWithoutItsFormTokenIsRefused) {
  auto c = client();
  const std::string before = database_state();
  auto result = c.Post("/login", httplib::Params{{"user", "halsted"}, {"password", kPassword}});
  EXPECT_EQ(result->status, 403);
  EXPECT_EQ(set_cookie_value(result, "lapknot_session"), "");
  auto forged = c.Post("/login", {{"Cookie", "lapknot_login=aaaa"}},
                       httplib::Params{{"csrf", "bbbb"}, {"user", "halsted"}, {"password", kPassword}});
  EXPECT_EQ(forged->status, 403);
  EXPECT_EQ(database_state(), before);
}

TEST_F(WebServerTest, RefusedLoginsPastTheLimitBlockEvenTheRightPassword) {
  for (int i = 0; i < 3; ++i) EXPECT_EQ(post_login("halsted", "guess " + std::to_string(i))->status, 401);
  auto blocked = post_login("halsted", kPassword);
  EXPECT_EQ(blocked->status, 429);
  EXPECT_EQ(set_cookie_value(blocked, "lapknot_session"), "");
  EXPECT_NE(blocked->body.find("Too many refused logins"), std::string::npos);
  auto db = db::Database::open(database_path_, reader());
  EXPECT_NE(db.list_audit()[0].detail.find("too many refused logins"), std::string::npos);
}

TEST_F(WebServerTest, AMissingOrForgedSessionSeesNothingAndChangesNothing) {
  const Login forged{std::string(64, 'a'), std::string(64, 'b')};
  for (const std::string& path : {attempt_path(ada_attempt_), std::string("/trainees/1"), std::string("/cohorts/2026"),
                                 std::string("/review"), std::string("/audit")}) {
    for (const Login& who : {Login{}, forged}) {
      auto result = get(path, who);
      EXPECT_EQ(result->status, 303) << path;
      EXPECT_EQ(result->get_header_value("Location").rfind("/login?next=", 0), 0u) << path;
      EXPECT_EQ(result->body.find("Lovelace"), std::string::npos) << path;
    }
  }
  expect_refused_unchanged(403, [&] { return post(attempt_path(ada_attempt_) + "/review", forged, full_review(forged.csrf)); },
                           "a review with a forged session");
}

TEST_F(WebServerTest, AfterLogoutTheSessionIsGone) {
  const Login ada = login("ada");
  const auto page = get(attempt_path(ada_attempt_), ada);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("<p id='status'>Status: complete.</p>"), std::string::npos) << "the attempt's status line";
  auto out = post("/logout", ada, {{"csrf", ada.csrf}});
  EXPECT_EQ(out->status, 303);
  EXPECT_EQ(get(attempt_path(ada_attempt_), ada)->status, 303) << "the old cookie still works";
}

TEST_F(WebServerTest, ATraineeSeesOnlyTheirOwnAttempts) {
  const Login ada = login("ada");
  auto own = get(attempt_path(ada_attempt_), ada);
  EXPECT_EQ(own->status, 200);
  EXPECT_NE(own->body.find("Ada &lt;b&gt;Lovelace&lt;/b&gt;"), std::string::npos) << "names are escaped";
  EXPECT_EQ(own->body.find("Review this attempt"), std::string::npos) << "a trainee got the review form";
  EXPECT_EQ(get("/trainees/" + std::to_string(ada_), ada)->status, 200);
  for (const std::string& path : {attempt_path(bob_attempt_), attempt_path(other_cohort_attempt_),
                                 "/trainees/" + std::to_string(bob_), std::string("/review"), std::string("/cohorts"),
                                 std::string("/cohorts/2026"), std::string("/cohorts/2026/report.csv"),
                                 std::string("/audit")}) {
    expect_refused_unchanged(403, [&] { return get(path, ada); }, "trainee ada GET " + path);
  }
  auto other = get(attempt_path(bob_attempt_), ada);
  EXPECT_EQ(other->body.find("Bob Novice"), std::string::npos) << "the refusal shows the other trainee";
  expect_refused_unchanged(403, [&] { return post(attempt_path(ada_attempt_) + "/review", ada, full_review(ada.csrf)); },
                           "a trainee reviewing their own attempt");
}

TEST_F(WebServerTest, AMetricNotMeasuredIsShownAsNotMeasuredNotZero) {
  db::Id id = 0;
  {
    auto database = db::Database::open(database_path_);
    auto a = database.get_attempt(ada_attempt_)->record;
    a.metrics["left.sparc_per_movement"] = {{"value", nullptr}, {"unit", ""}};
    id = database.insert_attempt(a, {});
  }
  const auto page = get(attempt_path(id), login("halsted"));
  ASSERT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("<td>left.sparc_per_movement</td><td>not measured</td>"), std::string::npos) << page->body;
  EXPECT_NE(page->body.find("<td>time</td><td>93.000</td>"), std::string::npos) << "measured metrics keep their values";
}

TEST_F(WebServerTest, TheAttemptPageShowsEachThrowAsTheTrackerFollowedIt) {
  const Login halsted = login("halsted");
  // Ada's attempt stores its throws with the crossing tracker's state (issue 23).
  auto tracked = get(attempt_path(ada_attempt_), halsted);
  ASSERT_EQ(tracked->status, 200);
  const std::string& page = tracked->body;
  EXPECT_NE(page.find("<table id='throws'><tr><th>throw</th><th>formed (s)</th><th>sense</th><th>wraps</th><th>hand</th>"
                      "<th>laid down</th><th>slipped</th></tr>"),
            std::string::npos)
      << page;
  EXPECT_NE(page.find("<tr><td>1</td><td>12.480</td><td>left</td><td>1</td><td>right</td><td class='pass'>at 14.250 s</td>"
                      "<td class='fail'>yes</td></tr>"),
            std::string::npos)
      << page;
  EXPECT_NE(page.find("<tr><td>2</td><td>29.970</td><td>right</td><td>1</td><td>left</td><td class='fail'>no: air knot</td>"
                      "<td class='pass'>no</td></tr>"),
            std::string::npos)
      << page;
  // An attempt stored before the tracker: its throws' times, senses and wraps, the rest unknown.
  auto old = get(attempt_path(bob_attempt_), halsted);
  ASSERT_EQ(old->status, 200);
  EXPECT_NE(old->body.find("<tr><td>1</td><td>12.500</td><td>left</td><td>1</td><td>-</td><td>-</td><td>-</td></tr>"),
            std::string::npos)
      << old->body;
}

TEST_F(WebServerTest, AnInstructorReviewsTheirCohortsOnly) {
  const Login halsted = login("halsted");
  auto own = get(attempt_path(ada_attempt_), halsted);
  EXPECT_EQ(own->status, 200);
  EXPECT_NE(own->body.find("Review this attempt"), std::string::npos);
  auto queue = get("/review", halsted);
  EXPECT_EQ(queue->status, 200);
  EXPECT_NE(queue->body.find("Bob Novice"), std::string::npos);
  EXPECT_EQ(queue->body.find("Cy Elsewhere"), std::string::npos) << "another cohort in the review list";
  expect_refused_unchanged(403, [&] { return get(attempt_path(other_cohort_attempt_), halsted); },
                           "an instructor GET another cohort's attempt");
  expect_refused_unchanged(403, [&] { return get("/cohorts/2025", halsted); }, "an instructor GET another cohort");
  expect_refused_unchanged(403, [&] { return get("/trainees/" + std::to_string(cy_), halsted); },
                           "an instructor GET another cohort's trainee");
  expect_refused_unchanged(
      403, [&] { return post(attempt_path(other_cohort_attempt_) + "/review", halsted, full_review(halsted.csrf)); },
      "an instructor reviewing another cohort's attempt");
  const Login director = login("director");
  expect_refused_unchanged(
      403, [&] { return post(attempt_path(ada_attempt_) + "/review", director, full_review(director.csrf)); },
      "a director reviewing");
}

TEST_F(WebServerTest, APostWithoutItsSessionsCsrfTokenChangesNothing) {
  const Login halsted = login("halsted");
  const Login osler = login("osler");
  const std::string path = attempt_path(ada_attempt_) + "/review";
  auto without = full_review("");
  without.erase("csrf");
  expect_refused_unchanged(403, [&] { return post(path, halsted, without); }, "no CSRF token");
  expect_refused_unchanged(403, [&] { return post(path, halsted, full_review(std::string(64, '0'))); }, "a wrong token");
  expect_refused_unchanged(403, [&] { return post(path, halsted, full_review(osler.csrf)); }, "another session's token");
  expect_refused_unchanged(403, [&] { return post("/logout", halsted, {}); }, "a logout without its token");
  EXPECT_EQ(get(attempt_path(ada_attempt_), halsted)->status, 200) << "the refused logout logged out";
}

TEST_F(WebServerTest, AReviewWithAnOverrideAndItsReasonIsStoredAndAudited) {
  const Login halsted = login("halsted");
  auto result = post(attempt_path(bob_attempt_ - 1) + "/review", halsted, full_review(halsted.csrf));
  EXPECT_EQ(result->status, 303) << result->body;
  auto db = db::Database::open(database_path_, reader());
  const auto attempt = db.get_attempt(bob_attempt_ - 1);
  EXPECT_DOUBLE_EQ(attempt->effective_score(), 88.5);
  EXPECT_DOUBLE_EQ(attempt->record.score, 41.25) << "the computed score stays";
  EXPECT_FALSE(attempt->effective_passed()) << "an override does not change the pass";
  const auto reviews = db.reviews_for_attempt(attempt->id);
  ASSERT_EQ(reviews.size(), 1u);
  EXPECT_EQ(reviews[0].instructor_name, "Dr. Halsted");
  EXPECT_EQ(reviews[0].override_reason, "the video shows the knot held");
  EXPECT_EQ(reviews[0].osats_total(), 2 + 3 + 4 + 5 + 1 + 2 + 3);
  const auto audit = db.list_audit(attempt->id);
  ASSERT_EQ(audit.size(), 1u);
  EXPECT_EQ(audit[0].user_name, "halsted");
  EXPECT_NE(audit[0].detail.find("override 88.5 (was 41.2)"), std::string::npos) << audit[0].detail;
  EXPECT_NE(audit[0].detail.find("reason: the video shows the knot held"), std::string::npos) << audit[0].detail;
  auto page = get(attempt_path(attempt->id), halsted);
  EXPECT_NE(page->body.find("the video shows the knot held"), std::string::npos);
  EXPECT_NE(page->body.find("88.5 fail (overridden)"), std::string::npos);
}

TEST_F(WebServerTest, AnInstructorRescoresAnAttemptOnceAndItIsAudited) {
  const Login halsted = login("halsted");
  const std::string path = attempt_path(ada_attempt_);
  auto page = get(path, halsted);
  EXPECT_NE(page->body.find("<form class='rescore' method='post' action='" + path + "/rescore'>"), std::string::npos)
      << page->body;
  auto result = post(path + "/rescore", halsted, {{"csrf", halsted.csrf}});
  EXPECT_EQ(result->status, 303) << result->body;
  EXPECT_EQ(result->get_header_value("Location"), path);
  EXPECT_EQ(rescores_asked_, 1);
  {
    auto db = db::Database::open(database_path_, reader());
    const auto attempt = db.get_attempt(ada_attempt_);
    ASSERT_EQ(attempt->rescores.size(), 1u);
    EXPECT_EQ(attempt->effective_rubric_version(), "rubric-2");
    EXPECT_DOUBLE_EQ(attempt->effective_score(), 63.0);
    EXPECT_DOUBLE_EQ(attempt->record.score, 83.0) << "the recorded score stays";
    const auto audit = db.list_audit(ada_attempt_);
    ASSERT_EQ(audit.size(), 1u);
    EXPECT_EQ(audit[0].action, db::AuditAction::kRescore);
    EXPECT_EQ(audit[0].user_name, "halsted");
    EXPECT_EQ(audit[0].detail, "from 127.0.0.1: rubric rubric-1 -> rubric-2, score 83.0 -> 63.0, passed -> passed");
  }
  page = get(path, halsted);
  EXPECT_NE(page->body.find("</td><td>63.0</td><td>yes</td><td>rubric-2</td>"), std::string::npos) << page->body;
  EXPECT_NE(page->body.find("<td class='text'>rescore</td>"), std::string::npos) << "in the attempt's changes";
  // The same rubric again: refused, by the program's rule, and nothing stored.
  expect_refused_unchanged(409, [&] { return post(path + "/rescore", halsted, {{"csrf", halsted.csrf}}); },
                           "a second rescore under the same rubric");
  EXPECT_NE(post(path + "/rescore", halsted, {{"csrf", halsted.csrf}})->body.find("scored under rubric rubric-2 already"),
            std::string::npos);
}

// A rescore is an instructor's, of their cohorts only, as a review is: directors and admins read.
TEST_F(WebServerTest, ARescoreIsRefusedToWhoMayNotReviewAndWithoutItsCsrfToken) {
  const Login halsted = login("halsted");
  const std::string path = attempt_path(ada_attempt_) + "/rescore";
  for (const char* user : {"ada", "osler", "director", "admin"}) {
    const Login who = login(user);
    expect_refused_unchanged(403, [&] { return post(path, who, {{"csrf", who.csrf}}); }, std::string(user) + " rescoring");
    EXPECT_EQ(get(attempt_path(ada_attempt_), who)->body.find("class='rescore'"), std::string::npos)
        << user << " was offered the rescore form";
  }
  expect_refused_unchanged(403, [&] { return post(attempt_path(other_cohort_attempt_) + "/rescore", halsted, {{"csrf", halsted.csrf}}); },
                           "an instructor rescoring another cohort's attempt");
  expect_refused_unchanged(403, [&] { return post(path, halsted, {}); }, "no CSRF token");
  expect_refused_unchanged(403, [&] { return post(path, halsted, {{"csrf", std::string(64, '0')}}); }, "a wrong token");
  expect_refused_unchanged(403, [&] { return client().Post(path.c_str(), httplib::Params{{"csrf", halsted.csrf}}); },
                           "no session");
  expect_refused_unchanged(404, [&] { return post("/attempts/999/rescore", halsted, {{"csrf", halsted.csrf}}); },
                           "no such attempt");
  EXPECT_EQ(rescores_asked_, 0) << "a refused request reached the rescore";
}

TEST_F(WebServerTest, BadReviewInputIsRefusedNamingTheFieldAndChangesNothing) {
  const Login halsted = login("halsted");
  const std::string path = attempt_path(ada_attempt_) + "/review";
  const auto with = [&](const std::string& field, const std::string& value) {
    auto p = full_review(halsted.csrf);
    p.erase(field);
    if (!value.empty()) p.emplace(field, value);
    return p;
  };
  const std::vector<std::tuple<httplib::Params, std::string>> cases = {
      {with("osats_3", "6"), "osats_3 (instrument handling): must be a whole number from 1 to 5, got '6'"},
      {with("osats_3", "x"), "osats_3"},
      {with("osats_5", ""), "give all seven OSATS items or none (6 given)"},
      {with("override", "150"), "override: must be a number from 0 to 100, got '150'"},
      {with("override", "1e400"), "override: must be a number"},
      {with("override", "50abc"), "override: must be a number"},
      {with("reason", ""), "reason: an override needs a reason"},
      {httplib::Params{{"csrf", halsted.csrf}, {"reason", "why"}}, "reason: a reason is only for an override"},
      {httplib::Params{{"csrf", halsted.csrf}}, "nothing to save"},
      {with("comment", "bad \xff byte"), "comment: is not valid UTF-8"},
  };
  for (const auto& [params, message] : cases) {
    const std::string before = database_state();
    auto result = post(path, halsted, params);
    EXPECT_EQ(result->status, 400) << message;
    EXPECT_NE(result->body.find(db::html_escape(message)), std::string::npos) << message << "\n" << result->body;
    EXPECT_EQ(database_state(), before) << message;
  }
}

TEST_F(WebServerTest, ADirectorSeesEveryCohortAndExportsIt) {
  const Login director = login("director");
  auto cohorts = get("/cohorts", director);
  EXPECT_EQ(cohorts->status, 200);
  EXPECT_NE(cohorts->body.find("/cohorts/2025"), std::string::npos);
  EXPECT_NE(cohorts->body.find("/cohorts/2026"), std::string::npos);
  auto cohort = get("/cohorts/2026", director);
  EXPECT_EQ(cohort->status, 200);
  EXPECT_NE(cohort->body.find("id='matrix'"), std::string::npos);
  EXPECT_NE(cohort->body.find("CUSUM"), std::string::npos);
  // The metric chart: one line per trainee of the cohort (Ada's three attempts, Bob's two).
  EXPECT_NE(cohort->body.find("class='metric-chart'><title>knot_slippage per attempt"), std::string::npos);
  EXPECT_EQ(cohort->body.find("Cy Elsewhere"), std::string::npos) << "another cohort's trainee in the chart";
  const auto chart_at = cohort->body.find("class='metric-chart'");
  const std::string chart = cohort->body.substr(chart_at, cohort->body.find("</svg>", chart_at) - chart_at);
  int lines = 0;
  for (auto at = chart.find("<polyline"); at != std::string::npos; at = chart.find("<polyline", at + 1)) ++lines;
  EXPECT_EQ(lines, 2) << chart;
  EXPECT_NE(chart.find("stroke-dasharray"), std::string::npos) << "no target line: " << chart;
  auto csv = get("/cohorts/2026/report.csv", director);
  EXPECT_EQ(csv->status, 200);
  EXPECT_EQ(csv->get_header_value("Content-Type"), "text/csv; charset=utf-8");
  EXPECT_NE(csv->body.find("Bob Novice"), std::string::npos);
  auto xapi = get("/cohorts/2026/report.xapi.json", director);
  EXPECT_EQ(xapi->status, 200);
  EXPECT_EQ(nlohmann::json::parse(xapi->body).size(), 5u) << "one statement per attempt of cohort 2026";
  EXPECT_EQ(get("/cohorts/2026/report.html", director)->status, 200);
  expect_refused_unchanged(403, [&] { return get("/audit", director); }, "a director GET the audit log");
  const Login admin = login("admin");
  auto audit = get("/audit", admin);
  EXPECT_EQ(audit->status, 200);
  EXPECT_NE(audit->body.find("user_add"), std::string::npos);
}

TEST_F(WebServerTest, AfterLoginOnlyLocalPathsAreFollowed) {
  for (const char* next : {"//evil.example/x", "https://evil.example/", "/\\evil.example", "relative"}) {
    EXPECT_EQ(post_login("ada", kPassword, next)->get_header_value("Location"), "/") << next;
  }
  EXPECT_EQ(post_login("ada", kPassword, "/attempts/2")->get_header_value("Location"), "/attempts/2");
}

TEST_F(WebServerTest, PagesForbidScriptsAndFraming) {
  const Login ada = login("ada");
  auto page = get("/trainees/" + std::to_string(ada_), ada);
  const std::string policy = page->get_header_value("Content-Security-Policy");
  EXPECT_NE(policy.find("default-src 'none'"), std::string::npos) << policy;
  EXPECT_NE(policy.find("frame-ancestors 'none'"), std::string::npos) << policy;
  EXPECT_EQ(page->get_header_value("Cache-Control"), "no-store");
}

TEST_F(WebServerTest, BehindTlsEveryCookieIsSecure) {
  ServerOptions options;
  options.database = database_path_;
  options.secure_cookies = true;
  Server secure(options);
  const int port = secure.bind("127.0.0.1", 0);
  std::thread thread([&] { secure.run(); });
  auto form = client(port).Get("/login");
  EXPECT_NE(form->get_header_value("Set-Cookie").find("; Secure"), std::string::npos);
  auto result = post_login("ada", kPassword, "/", port);
  EXPECT_EQ(result->status, 303);
  EXPECT_NE(result->get_header_value("Set-Cookie").find("HttpOnly; SameSite=Strict; Max-Age=28800; Secure"),
            std::string::npos)
      << result->get_header_value("Set-Cookie");
  secure.stop();
  thread.join();
}

// The pictures and tool paths come from the program (callbacks); here ones that write marked bytes
// and a circle of radius 10 mm.
TEST_F(WebServerTest, AttemptPicturesAndToolPathsAreShownOnlyToWhoMaySeeTheAttempt) {
  ServerOptions options;
  options.database = database_path_;
  options.picture_dir = (dir_ / "pictures").string();
  int made = 0;
  options.attempt_pictures = [&](db::Database&, const db::Attempt& attempt, const std::string& prefix) {
    ++made;
    if (attempt.id == bob_attempt_) throw std::runtime_error("no GL here");
    std::vector<std::string> files;
    for (const char* view : {"top", "side"}) {
      files.push_back(prefix + "-" + view + ".png");
      std::ofstream(files.back(), std::ios::binary) << "PNG of attempt " << attempt.id << " " << view;
    }
    return files;
  };
  options.attempt_tool_paths = [&](db::Database&, const db::Attempt& attempt) {
    if (attempt.id != ada_attempt_) throw std::runtime_error("recording gone");
    ToolPath circle{"left", {}};
    for (int i = 0; i < 2000; ++i) circle.points_mm.push_back({10 * std::cos(i * 0.01), 10 * std::sin(i * 0.01), -50.0});
    return std::vector<ToolPath>{circle};
  };
  Server server(options);
  const int port = server.bind("127.0.0.1", 0);
  std::thread thread([&] { server.run(); });
  auto c = client(port);
  const std::string top = attempt_path(ada_attempt_) + "/pictures/top.png";
  const Login who{set_cookie_value(post_login("halsted", kPassword, "/", port), "lapknot_session"), ""};
  const auto halsted = who.headers();
  auto page = c.Get(attempt_path(ada_attempt_).c_str(), halsted);
  EXPECT_NE(page->body.find("<img src='" + top + "'"), std::string::npos);
  // The tool path: from above and from the side, 2000 points drawn as at most about 600.
  const auto path_at = page->body.find("class='tool-path'><title>left tip path");
  ASSERT_NE(path_at, std::string::npos) << page->body;
  const std::string svg = page->body.substr(path_at, page->body.find("</svg>", path_at) - path_at);
  EXPECT_EQ(std::count(svg.begin(), svg.end(), ','), 667) << "points drawn";
  EXPECT_NE(svg.find("20 mm across"), std::string::npos) << svg;
  EXPECT_NE(page->body.find("left, from the side"), std::string::npos);
  auto without = c.Get(attempt_path(bob_attempt_).c_str(), halsted);
  EXPECT_EQ(without->status, 200) << "an unreadable recording failed the page";
  EXPECT_EQ(without->body.find("Tool paths"), std::string::npos);
  auto picture = c.Get(top.c_str(), halsted);
  EXPECT_EQ(picture->status, 200);
  EXPECT_EQ(picture->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(picture->body, "PNG of attempt " + std::to_string(ada_attempt_) + " top");
  EXPECT_EQ(c.Get((attempt_path(ada_attempt_) + "/pictures/side.png").c_str(), halsted)->status, 200);
  EXPECT_EQ(made, 1) << "made again instead of kept";
  auto failed = c.Get((attempt_path(bob_attempt_) + "/pictures/top.png").c_str(), halsted);
  EXPECT_EQ(failed->status, 503);
  EXPECT_NE(failed->body.find("cannot make the pictures of attempt " + std::to_string(bob_attempt_) + ": no GL here"),
            std::string::npos);
  const int before = made;
  EXPECT_EQ(c.Get((attempt_path(other_cohort_attempt_) + "/pictures/top.png").c_str(), halsted)->status, 403);
  EXPECT_EQ(made, before) << "a refused request rendered";
  server.stop();
  thread.join();
}

TEST(ListenAddress, IsHostAndPortOrAClearError) {
  EXPECT_EQ(parse_listen_address("127.0.0.1:8080"), (std::pair<std::string, int>{"127.0.0.1", 8080}));
  for (const char* bad : {"8080", "127.0.0.1:", "127.0.0.1:99999", "127.0.0.1:80a", ":80"}) {
    try {
      parse_listen_address(bad);
      ADD_FAILURE() << bad;
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "--listen") << e.what();
    }
  }
}

TEST(Passwords, AreArgon2idAndVerifyOnlyTheRightPassword) {
  const auto start = std::chrono::steady_clock::now();
  const std::string hash = hash_password("s3cret pass");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(hash.rfind("$argon2id$", 0), 0u) << hash;
  EXPECT_NE(hash.find("m=65536,t=2"), std::string::npos) << "libsodium's interactive cost: " << hash;
  EXPECT_TRUE(verify_password(hash, "s3cret pass"));
  EXPECT_FALSE(verify_password(hash, "s3cret pasS"));
  EXPECT_FALSE(verify_password("plain text", "plain text"));
  EXPECT_NE(hash_password("s3cret pass"), hash) << "a fresh salt each time";
  std::printf("Argon2id at the interactive cost: %.3f s per hash\n", seconds);
  EXPECT_THROW(hash_password(""), InputError);
  EXPECT_THROW(hash_password(std::string(2000, 'x')), InputError);
}

}  // namespace
}  // namespace lapknot::web
