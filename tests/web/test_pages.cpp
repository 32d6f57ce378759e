// Each page type in a real browser: headless Chromium logs in to the test's server and loads the
// page; its DOM (after the browser parsed it) is checked for the figures that must be there, and a
// screenshot is taken (kept in LAPKNOT_WEB_SCREENSHOTS when set: docs/web/ holds such a set).
//
// The way in: Chromium cannot be handed a cookie, so a second small server on 127.0.0.1 (another
// port, the same site) serves a page that sets the login form's cookie (cookies are per host, not
// per port) and submits the login form with its token to lapknot serve, which answers with the
// session cookie and a redirect to the page under test.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "lapknot/db/report.hpp"
#include "web_test_support.hpp"

namespace lapknot::web {
namespace {

using testing::kPassword;

class WebPagesTest : public testing::ServerTest {
 protected:
  void SetUp() override {
    ServerTest::SetUp();
    if (HasFatalFailure()) return;
    doorway_.Get("/go", [this](const httplib::Request& request, httplib::Response& response) {
      const std::string token = random_token();
      response.set_header("Set-Cookie", "lapknot_login=" + token + "; Path=/; SameSite=Strict");
      const auto field = [](const std::string& name, const std::string& value) {
        return "<input name='" + name + "' value='" + db::html_escape(value) + "'>";
      };
      response.set_content("<!DOCTYPE html><html><body><form method='post' action='http://127.0.0.1:" +
                               std::to_string(port_) + "/login'>" + field("csrf", token) +
                               field("user", request.get_param_value("user")) + field("password", kPassword) +
                               field("next", request.get_param_value("next")) +
                               "</form><script>document.forms[0].submit()</script></body></html>",
                           "text/html");
    });
    doorway_port_ = doorway_.bind_to_any_port("127.0.0.1");
    doorway_thread_ = std::thread([this] { doorway_.listen_after_bind(); });
  }
  void TearDown() override {
    doorway_.stop();
    if (doorway_thread_.joinable()) doorway_thread_.join();
    ServerTest::TearDown();
  }

  std::string chromium(const std::string& user, const std::string& path, const std::string& what) {
    const std::string url = "http://127.0.0.1:" + std::to_string(doorway_port_) + "/go?user=" + user +
                            "\\&next=" + httplib::detail::encode_query_param(path);
    const std::string profile = (dir_ / ("profile-" + std::to_string(runs_++))).string();
    return "HOME=" + dir_.string() + " chromium --headless --no-sandbox --disable-gpu --no-first-run " +
           "--user-data-dir=" + profile + " --virtual-time-budget=10000 --hide-scrollbars " + what + " " + url +
           " 2>" + (dir_ / "chromium.log").string();
  }

  // The page's DOM as Chromium built it, logged in as `user`.
  std::string dom(const std::string& user, const std::string& path) {
    FILE* pipe = popen(chromium(user, path, "--dump-dom").c_str(), "r");
    EXPECT_NE(pipe, nullptr);
    std::string text;
    char buffer[4096];
    for (std::size_t n; pipe && (n = fread(buffer, 1, sizeof buffer, pipe)) > 0;) text.append(buffer, n);
    if (pipe) {
      EXPECT_EQ(pclose(pipe), 0) << log();
    }
    return text;
  }

  // A screenshot of the page, 1100 pixels wide; checks it is a PNG of the window's size.
  void screenshot(const std::string& user, const std::string& path, const std::string& name, unsigned height = 760) {
    const char* keep = std::getenv("LAPKNOT_WEB_SCREENSHOTS");
    const std::string file = (keep && *keep ? std::filesystem::path(keep) : dir_) / (name + ".png");
    std::filesystem::remove(file);
    const int status = std::system(chromium(user, path, "--window-size=1100," + std::to_string(height) + " --screenshot=" + file).c_str());
    EXPECT_EQ(status, 0) << log();
    std::ifstream png(file, std::ios::binary);
    std::string header(24, '\0');
    png.read(header.data(), 24);
    ASSERT_TRUE(png) << "no screenshot at " << file << "\n" << log();
    EXPECT_EQ(header.substr(1, 3), "PNG");
    const auto be32 = [&](int at) {
      return (unsigned(static_cast<unsigned char>(header[at])) << 24) | (unsigned(static_cast<unsigned char>(header[at + 1])) << 16) |
             (unsigned(static_cast<unsigned char>(header[at + 2])) << 8) | unsigned(static_cast<unsigned char>(header[at + 3]));
    };
    EXPECT_EQ(be32(16), 1100u);
    EXPECT_EQ(be32(20), height);
  }

  std::string log() const {
    std::ifstream in(dir_ / "chromium.log");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }

  static void expect_all(const std::string& dom, const std::vector<std::string>& needles) {
    for (const auto& needle : needles) EXPECT_NE(dom.find(needle), std::string::npos) << needle << "\n" << dom.substr(0, 4000);
  }

  httplib::Server doorway_;
  std::thread doorway_thread_;
  int doorway_port_ = 0;
  int runs_ = 0;
};

TEST_F(WebPagesTest, TraineePage) {
  const std::string path = "/trainees/" + std::to_string(bob_);
  expect_all(dom("bob", path),
             {"<h1>Bob Novice</h1>", "bob (trainee)", "Learning curves", "<svg", "learning curve: square-knot",
              "41.2 fail", "score zero: granny tied, square required", "85.0 pass", "href=\"/attempts/4\""});
  screenshot("bob", path, "trainee");
}

TEST_F(WebPagesTest, InstructorsAttemptPage) {
  const std::string path = "/attempts/4";
  expect_all(dom("halsted", path),
             {"Attempt 4: square-knot", "Metrics against the rubric's targets", "knot_slippage", "4.500", "&lt;= 2.000",
              "score zero if == 1.000</td><td class=\"fail\">no: zeroed", "All 2 metrics",
              "The knot: granny", "<th>laid down</th>", "<td>2</td><td>29.970</td><td>right</td><td>1</td><td>left</td><td class=\"fail\">no: air knot</td>",
              "Review this attempt", "respect for tissue", "knowledge of procedure", "reason for the override", "name=\"csrf\"", "Rescore this attempt", "rescore with the current rubric"});
  screenshot("halsted", path, "attempt", 1250);
}

TEST_F(WebPagesTest, InstructorsReviewList) {
  const std::string dom_text = dom("halsted", "/review");
  expect_all(dom_text, {"Attempts to review", "5 attempts of your cohorts", "Bob Novice", "Ada &lt;b&gt;Lovelace&lt;/b&gt;"});
  EXPECT_EQ(dom_text.find("Cy Elsewhere"), std::string::npos);
  screenshot("halsted", "/review", "review");
}

TEST_F(WebPagesTest, DirectorsCohortPage) {
  const std::string path = "/cohorts/2026";
  expect_all(dom("director", path), {"Cohort 2026", "id=\"matrix\"", "CUSUM of failures", "report.csv", "report.xapi.json",
                                     "printable report", "cohort distribution of best scores",
                                     "Metrics against the rubric's targets", "square-knot: knot_slippage (mm), target &lt;= 2.000",
                                     "knot_slippage per attempt: square-knot", "target &lt;= 2.000</title>"});
  screenshot("director", path, "cohort", 1000);
}

TEST_F(WebPagesTest, AdminsAuditLog) {
  const auto halsted = login("halsted");
  httplib::Params review{{"csrf", halsted.csrf}, {"comment", "granny on video, but it held"}, {"override", "62"},
                         {"reason", "knot held under the security pull on video"}};
  for (int i = 1; i <= 7; ++i) review.emplace("osats_" + std::to_string(i), "3");
  ASSERT_EQ(client().Post("/attempts/4/review", halsted.headers(), review)->status, 303);
  ASSERT_EQ(client().Post("/attempts/5/rescore", halsted.headers(), httplib::Params{{"csrf", halsted.csrf}})->status, 303);
  expect_all(dom("admin", "/audit"), {"Audit log", "user_add", "role instructor", "login", "review, OSATS 21/35, "
                                      "override 62.0 (was 41.2), reason: knot held under the security pull on video",
                                      "rescore", "from 127.0.0.1: rubric rubric-1 -&gt; rubric-2, score 85.0 -&gt; 65.0"});
  screenshot("admin", "/audit", "audit");
}

TEST_F(WebPagesTest, TheLoginPageItself) {
  // Without the doorway: the login page as anyone sees it first.
  const std::string profile = (dir_ / "profile-login").string();
  const std::string command = "HOME=" + dir_.string() + " chromium --headless --no-sandbox --disable-gpu --no-first-run " +
                              "--user-data-dir=" + profile + " --dump-dom http://127.0.0.1:" + std::to_string(port_) +
                              "/login 2>/dev/null";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string text;
  char buffer[4096];
  for (std::size_t n; (n = fread(buffer, 1, sizeof buffer, pipe)) > 0;) text.append(buffer, n);
  pclose(pipe);
  expect_all(text, {"Log in to lapknot", "type=\"password\"", "name=\"csrf\""});
}

}  // namespace
}  // namespace lapknot::web
