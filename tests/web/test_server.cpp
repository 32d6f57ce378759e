// lapknot serve over HTTP: logins, sessions, CSRF, the login limit, every role boundary (each
// refused request changes nothing in the database), the review form's input errors, rescores,
// exports.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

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

// A known trajectory in the scene's frame (mm): the left tip on a circle of radius 15 about
// (-40, 10) at height 30, 2000 points; the right tip on a straight line from (20, 0, 10) to (60, 40,
// 50), 500 points; their ports at (-80, 0, 120) and (80, 0, 120).
std::vector<ToolPath> known_tool_paths() {
  ToolPath left{"left", {}, {-80.0, 0.0, 120.0}}, right{"right", {}, {80.0, 0.0, 120.0}};
  for (int i = 0; i < 2000; ++i) {
    left.points_mm.push_back({-40 + 15 * std::cos(i * 0.01), 10 + 15 * std::sin(i * 0.01), 30.0});
  }
  for (int i = 0; i < 500; ++i) {
    const double s = i / 499.0;
    right.points_mm.push_back({20 + 40 * s, 40 * s, 10 + 40 * s});
  }
  return {left, right};
}

// Pixel -> mm along one axis, from the plot's own tick labels (value at pixel): the first and last.
struct AxisMap {
  double pixel0 = 0, mm0 = 0, mm_per_pixel = 0;
  double mm(double pixel) const { return mm0 + (pixel - pixel0) * mm_per_pixel; }
};

// The value of attribute `name` in the element that starts at `at` ("" when it has none).
std::string attribute(const std::string& svg, std::size_t at, const std::string& name) {
  const auto end = svg.find('>', at);
  const auto found = svg.find(" " + name + "='", at);
  if (found == std::string::npos || found > end) return "";
  const auto from = found + name.size() + 3;
  return svg.substr(from, svg.find('\'', from) - from);
}

// Plain searches, not std::regex: libstdc++'s recursion per character overflows the stack (under
// ASan) on a polyline's thousands of characters, and <regex> warns in the sanitizer build.
AxisMap axis_map(const std::string& svg, const std::string& tick_class, const std::string& coordinate) {
  std::vector<std::pair<double, double>> ticks;  // pixel, mm
  const std::string marker = "class='" + tick_class + "'";
  for (auto at = svg.find(marker); at != std::string::npos; at = svg.find(marker, at + 1)) {
    const auto text = svg.find('>', at) + 1;
    ticks.emplace_back(std::stod(attribute(svg, at, coordinate)), std::stod(svg.substr(text, svg.find('<', text) - text)));
  }
  EXPECT_GE(ticks.size(), 3u) << tick_class << " in " << svg.substr(0, 400);
  if (ticks.size() < 2) return {};
  const auto& [p0, v0] = ticks.front();
  const auto& [p1, v1] = ticks.back();
  return {p0, v0, (v1 - v0) / (p1 - p0)};
}

// The points of one instrument's polyline, mapped back to mm.
std::vector<std::array<double, 2>> drawn_points(const std::string& svg, const std::string& instrument,
                                                const AxisMap& x, const AxisMap& v) {
  std::vector<std::array<double, 2>> points;
  const auto line = svg.find("class='tool-path' data-instrument='" + instrument + "'");
  if (line == std::string::npos) return points;
  std::istringstream in(attribute(svg, line, "points"));
  for (std::string pair; in >> pair;) {
    const auto comma = pair.find(',');
    points.push_back({x.mm(std::stod(pair.substr(0, comma))), v.mm(std::stod(pair.substr(comma + 1)))});
  }
  return points;
}

// The centre of one instrument's port, mapped back to mm.
std::array<double, 2> drawn_port(const std::string& svg, const std::string& instrument, const AxisMap& x, const AxisMap& v) {
  const auto port = svg.find("class='port' data-instrument='" + instrument + "'");
  if (port == std::string::npos) return {1e9, 1e9};
  return {x.mm(std::stod(attribute(svg, port, "cx"))), v.mm(std::stod(attribute(svg, port, "cy")))};
}

// The plot (axis 1: x-y from above; 2: x-z from the side), read back through its ticks, is the
// known trajectory: one scale on both axes, every drawn point where the trajectory is (to the
// drawing's 0.01 px), both ends of the line, and the ports (or, in the work area, none).
void expect_drawn_as_known(const std::string& svg, int axis, bool with_ports) {
  const AxisMap x = axis_map(svg, "tick-x", "x"), v = axis_map(svg, "tick-y", "y");
  EXPECT_NEAR(x.mm_per_pixel, -v.mm_per_pixel, 1e-3 * std::abs(x.mm_per_pixel)) << "one scale on both axes (y grows upwards)";
  const double tolerance = 0.02 * std::abs(x.mm_per_pixel) + 1e-6;
  const auto left = drawn_points(svg, "left", x, v);
  EXPECT_EQ(left.size(), 668u) << "2000 points drawn as every third and the last";
  for (const auto& p : left) {
    if (axis == 1) {
      EXPECT_NEAR(std::hypot(p[0] + 40, p[1] - 10), 15.0, tolerance) << "off the circle";
    } else {
      EXPECT_NEAR(p[1], 30.0, tolerance) << "off the circle's height";
    }
  }
  const auto right = drawn_points(svg, "right", x, v);
  ASSERT_EQ(right.size(), 500u);
  for (const auto& p : right) EXPECT_NEAR(p[1], axis == 1 ? p[0] - 20 : p[0] - 10, 2 * tolerance) << "off the line";
  EXPECT_NEAR(right.front()[0], 20.0, tolerance);
  EXPECT_NEAR(right.back()[0], 60.0, tolerance);
  EXPECT_NEAR(right.back()[1], axis == 1 ? 40.0 : 50.0, tolerance);
  if (with_ports) {
    const auto port = drawn_port(svg, "left", x, v);
    EXPECT_NEAR(port[0], -80.0, tolerance);
    EXPECT_NEAR(port[1], axis == 1 ? 0.0 : 120.0, tolerance);
  } else {
    EXPECT_EQ(svg.find("class='port'"), std::string::npos) << "the work area has no ports";
    EXPECT_LT(x.mm(48.0), -55.0 + 1e-9) << "the work area starts at the tips, not at the ports";
    EXPECT_GT(x.mm(48.0), -80.0) << "the work area starts at the tips, not at the ports";
  }
  EXPECT_NE(svg.find(axis == 1 ? "y (mm)" : "z (mm)"), std::string::npos);
  EXPECT_NE(svg.find("x (mm)"), std::string::npos);
}

// The pictures and tool paths come from the program (callbacks); here ones that write marked bytes
// and the known trajectory above.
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
    return known_tool_paths();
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
  EXPECT_NE(page->body.find("in the scene's frame"), std::string::npos);
  // From above and from the side, both instruments on each plot.
  for (const char* view : {"scene", "tips"}) {
    for (const auto& [axis, other] : {std::pair{"y", 1}, std::pair{"z", 2}}) {
      const auto at = page->body.find("class='tool-paths' data-axis='" + std::string(axis) + "' data-view='" + view + "'");
      ASSERT_NE(at, std::string::npos) << view << " " << axis << ": " << page->body;
      SCOPED_TRACE(std::string(view) + ", x-" + axis);
      expect_drawn_as_known(page->body.substr(at, page->body.find("</svg>", at) - at), other, std::string(view) == "scene");
    }
  }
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

// Sessions live in the database (schema version 8) as a hash of their token: a restart of the
// server logs nobody out, a second server on the same database takes them (and their CSRF
// tokens), and a logout on one ends the session on both.
TEST_F(WebServerTest, SessionsAreStoredAsAHashSurviveARestartAndAreSharedByServers) {
  const Login halsted = login("halsted");
  expect_only_session(halsted, "halsted");
  for (const char* suffix : {"", "-wal"}) {  // the token is in no byte the database wrote
    std::ifstream in(database_path_ + suffix, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), {});
    EXPECT_EQ(bytes.find(halsted.session), std::string::npos) << "the token is stored in lapknot.db" << suffix;
  }
  start(options());  // a restart
  EXPECT_EQ(get("/review", halsted)->status, 200) << "the restart logged halsted out";

  Server other(options());
  const int other_port = other.bind("127.0.0.1", 0);
  std::thread other_thread([&] { other.run(); });
  auto c = client(other_port);
  EXPECT_EQ(c.Get("/review", halsted.headers())->status, 200) << "the second server refused the session";
  auto reviewed = c.Post(attempt_path(bob_attempt_).append("/review").c_str(), halsted.headers(),
                         httplib::Params{{"csrf", halsted.csrf}, {"comment", "seen on the other server"}});
  EXPECT_EQ(reviewed->status, 303) << reviewed->body;
  EXPECT_EQ(c.Post("/logout", halsted.headers(), httplib::Params{{"csrf", halsted.csrf}})->status, 303);
  other.stop();
  other_thread.join();
  auto after = get("/review", halsted);
  EXPECT_EQ(after->status, 303) << "logged out on one server, still in on the other";
  EXPECT_EQ(after->get_header_value("Location"), "/login?next=/review");
  EXPECT_EQ(session_rows(), 0) << "log out deletes the row";
}

// An expired session opens nothing and changes nothing; its row goes at the next login.
TEST_F(WebServerTest, AnExpiredSessionIsRefusedAndItsRowCleanedAway) {
  const std::string token = random_token();
  const std::string csrf = random_token();
  {
    auto db = db::Database::open(database_path_);
    const auto now = std::chrono::time_point_cast<db::TimePoint::duration>(std::chrono::system_clock::now());
    db.open_session({token_hash(token), db.find_user_by_name("halsted")->id, csrf, now - std::chrono::hours(9),
                     now - std::chrono::hours(9), now - std::chrono::hours(1)});
  }
  const Login expired{token, csrf};
  auto page = get("/review", expired);
  EXPECT_EQ(page->status, 303);
  EXPECT_EQ(page->get_header_value("Location"), "/login?next=/review");
  expect_refused_unchanged(403, [&] {
    return post(attempt_path(bob_attempt_) + "/review", expired, {{"csrf", csrf}, {"comment", "late"}});
  }, "a review with an expired session");
  login("ada");
  auto db = db::Database::open(database_path_, reader());
  EXPECT_FALSE(db.find_session(token_hash(token), db::TimePoint{})) << "the expired row was not cleaned away";
}

// Without --trusted-proxy, X-Forwarded-For is anybody's text: every refusal counts against the
// peer's address whatever the header says, and the audit log names the peer only.
TEST_F(WebServerTest, AForgedForwardedForFromAnUntrustedPeerChangesNothing) {
  for (int i = 0; i < 3; ++i) {
    const httplib::Headers forged{{"X-Forwarded-For", "198.51.100." + std::to_string(i)}};
    EXPECT_EQ(post_login("nobody-" + std::to_string(i), kPassword, "/", 0, forged)->status, 401);
  }
  auto blocked = post_login("halsted", kPassword, "/", 0, {{"X-Forwarded-For", "198.51.100.200"}});
  EXPECT_EQ(blocked->status, 429) << "a forged header escaped the per-address limit";
  auto db = db::Database::open(database_path_, reader());
  for (const auto& entry : db.list_audit(std::nullopt, 4)) {
    EXPECT_NE(entry.detail.find("from 127.0.0.1:"), std::string::npos) << entry.detail;
    EXPECT_EQ(entry.detail.find("198.51.100"), std::string::npos) << entry.detail;
  }
}

// Behind a trusted proxy (the test's client plays it, from 127.0.0.1) the limit keys on the
// address the proxy forwarded for: one client locked out leaves another logging in, and what a
// client wrote into the header itself (left of the proxy's entry) counts for nothing.
TEST_F(WebServerTest, BehindATrustedProxyTheLoginLimitKeysOnTheForwardedAddress) {
  ServerOptions o = options();
  o.trusted_proxies = {"127.0.0.1"};
  start(o);
  for (int i = 0; i < 3; ++i) {
    const httplib::Headers hops{{"X-Forwarded-For", "6.6.6." + std::to_string(i) + ", 198.51.100.7"}};
    EXPECT_EQ(post_login("nobody-" + std::to_string(i), kPassword, "/", 0, hops)->status, 401);
  }
  EXPECT_EQ(post_login("halsted", kPassword, "/", 0, {{"X-Forwarded-For", "198.51.100.7"}})->status, 429)
      << "the client refused three times got in";
  EXPECT_EQ(post_login("halsted", kPassword, "/", 0, {{"X-Forwarded-For", "198.51.100.8"}})->status, 303)
      << "another client behind the same proxy was locked out";
  auto db = db::Database::open(database_path_, reader());
  const auto audit = db.list_audit(std::nullopt, 5);
  EXPECT_EQ(audit[0].detail, "from 198.51.100.8 (via 127.0.0.1)");
  EXPECT_EQ(audit[1].detail, "user 'halsted' from 198.51.100.7 (via 127.0.0.1): too many refused logins");
  EXPECT_EQ(audit[2].detail.find("6.6.6"), std::string::npos) << audit[2].detail;
}

TEST(ClientAddress, IsTheRightMostUntrustedForwardedAddressAndOnlyFromATrustedPeer) {
  const auto proxies = parse_trusted_proxies({"127.0.0.1,10.0.0.2", "::1"});
  EXPECT_EQ(proxies, (std::vector<std::string>{"127.0.0.1", "10.0.0.2", "::1"}));
  EXPECT_EQ(client_address("203.0.113.9", {"198.51.100.7"}, proxies), "203.0.113.9") << "an untrusted peer's header";
  EXPECT_EQ(client_address("203.0.113.9", {"198.51.100.7"}, {}), "203.0.113.9") << "no proxy trusted";
  EXPECT_EQ(client_address("127.0.0.1", {"198.51.100.7"}, proxies), "198.51.100.7");
  EXPECT_EQ(client_address("127.0.0.1", {"6.6.6.6, 198.51.100.7"}, proxies), "198.51.100.7") << "the client's own text";
  EXPECT_EQ(client_address("127.0.0.1", {"6.6.6.6,198.51.100.7, 10.0.0.2"}, proxies), "198.51.100.7")
      << "past a trusted inner proxy";
  EXPECT_EQ(client_address("127.0.0.1", {"6.6.6.6", "198.51.100.7"}, proxies), "198.51.100.7") << "two headers, one list";
  EXPECT_EQ(client_address("127.0.0.1", {}, proxies), "127.0.0.1") << "no header";
  EXPECT_EQ(client_address("127.0.0.1", {"10.0.0.2"}, proxies), "10.0.0.2") << "only trusted hops: the left-most";
  EXPECT_EQ(client_address("127.0.0.1", {"6.6.6.6, bogus"}, proxies), "127.0.0.1") << "not an address";
  EXPECT_EQ(client_address("::1", {"2001:DB8:0::1"}, proxies), "2001:db8::1") << "IPv6, in one spelling";
  for (const char* bad : {"localhost", "10.0.0.0/8", "", "127.0.0.1,,10.0.0.2", "300.1.1.1"}) {
    try {
      parse_trusted_proxies({bad});
      ADD_FAILURE() << bad;
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "--trusted-proxy") << e.what();
    }
  }
}

// A rescore's replay runs outside the database lock: while one replays, other requests (a page,
// a review) are answered at once, and a second rescore of the same attempt is refused (409) with
// nothing changed; the first then stores its one score.
TEST_F(WebServerTest, ARescoreReplaysOutsideTheLockAndASecondOfTheSameAttemptGets409) {
  const Login halsted = login("halsted");
  const std::string path = attempt_path(bob_attempt_);
  hold_replays();
  int first_status = 0;
  std::thread first([&] {
    auto result = post(path + "/rescore", halsted, {{"csrf", halsted.csrf}});
    first_status = result ? result->status : -1;
  });
  const bool held = wait_for_held_replays(1);
  EXPECT_TRUE(held) << "the rescore never reached its replay";
  auto c = client();
  c.set_read_timeout(5);
  auto page = c.Get(attempt_path(ada_attempt_).c_str(), halsted.headers());
  EXPECT_TRUE(page && page->status == 200) << "a page waited for the replay";
  auto review = c.Post(attempt_path(ada_attempt_).append("/review").c_str(), halsted.headers(),
                       httplib::Params{{"csrf", halsted.csrf}, {"comment", "during a replay"}});
  EXPECT_TRUE(review && review->status == 303) << "a review waited for the replay";
  const std::string before = database_state();
  auto second = c.Post((path + "/rescore").c_str(), halsted.headers(), httplib::Params{{"csrf", halsted.csrf}});
  EXPECT_TRUE(second && second->status == 409);
  if (second) {
    EXPECT_NE(second->body.find("is being rescored by another request"), std::string::npos) << second->body;
  }
  EXPECT_EQ(database_state(), before) << "the refused rescore changed the database";
  release_replays();
  first.join();
  EXPECT_EQ(first_status, 303);
  EXPECT_EQ(rescores_asked_, 1) << "the second reached the rescore";
  auto db = db::Database::open(database_path_, reader());
  EXPECT_EQ(db.get_attempt(bob_attempt_)->rescores.size(), 1u);
  const auto audit = db.list_audit(bob_attempt_);
  EXPECT_EQ(std::count_if(audit.begin(), audit.end(), [](const db::AuditEntry& e) { return e.action == db::AuditAction::kRescore; }), 1);
}

// Two servers (or `lapknot rescore`) on one database: this server's guard cannot see the other, so
// the store decides. Here another writer stores the attempt's rubric-2 score while this one
// replays: it wins, this one gets 409 and stores nothing.
TEST_F(WebServerTest, ARescoreStoredElsewhereDuringTheReplayWinsAndThisOneGets409) {
  const Login halsted = login("halsted");
  during_replay_ = [this] {
    auto db = db::Database::open(database_path_);
    db.add_rescore(bob_attempt_, {"rubric-2", 12.0, false, nlohmann::json::object(), {}}, {std::nullopt, "elsewhere"});
  };
  auto result = post(attempt_path(bob_attempt_) + "/rescore", halsted, {{"csrf", halsted.csrf}});
  ASSERT_TRUE(result);
  EXPECT_EQ(result->status, 409);
  EXPECT_NE(result->body.find("already has a score under rubric"), std::string::npos) << result->body;
  auto db = db::Database::open(database_path_, reader());
  const auto attempt = db.get_attempt(bob_attempt_);
  ASSERT_EQ(attempt->rescores.size(), 1u);
  EXPECT_DOUBLE_EQ(attempt->rescores[0].score, 12.0) << "the first store won";
  const auto audit = db.list_audit(bob_attempt_);
  ASSERT_EQ(audit.size(), 1u);
  EXPECT_EQ(audit[0].detail.rfind("elsewhere:", 0), 0u) << audit[0].detail;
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
