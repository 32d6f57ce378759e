// xAPI statements to a Learning Record Store (web/lrs.hpp) against a small LRS run by the test on
// 127.0.0.1: the Statement resource's POST (batches; 409 for a batch with any known id, the strict
// reading of xAPI 1.0.3), PUT and GET by statementId, HTTP Basic auth, voiding, and failures on
// demand. The statements are the database's own (db/xapi.hpp).
// First: it brings Eigen in before httplib (web_test_support.hpp says why).
#include "web_test_support.hpp"

#include <gtest/gtest.h>
#include <httplib.h>

#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "lapknot/common/error.hpp"
#include "lapknot/db/xapi.hpp"
#include "lapknot/web/lrs.hpp"

namespace lapknot::web {
namespace {

class TestLrs {
 public:
  TestLrs() {
    const auto auth = httplib::make_basic_authentication_header("lrs-key", "lrs-secret");
    const auto refused = [auth](const httplib::Request& request, httplib::Response& response) {
      if (request.get_header_value("X-Experience-API-Version") != "1.0.3") {
        response.status = 400;
        response.set_content("X-Experience-API-Version 1.0.3 required", "text/plain");
        return true;
      }
      if (request.get_header_value(auth.first) != auth.second) {
        response.status = 401;
        response.set_content("bad credentials", "text/plain");
        return true;
      }
      return false;
    };
    server_.Post("/xapi/statements", [this, refused](const httplib::Request& request, httplib::Response& response) {
      std::lock_guard lock(mutex_);
      ++posts;
      if (failing()) return void(response.status = 503);
      if (refused(request, response)) return;
      auto batch = nlohmann::json::parse(request.body);
      for (const auto& s : batch) {
        if (statements.count(s["id"].get<std::string>())) return void(response.status = 409);
      }
      nlohmann::json ids = nlohmann::json::array();
      for (const auto& s : batch) store(s), ids.push_back(s["id"]);
      response.set_content(ids.dump(), "application/json");
    });
    server_.Put("/xapi/statements", [this, refused](const httplib::Request& request, httplib::Response& response) {
      std::lock_guard lock(mutex_);
      if (failing()) return void(response.status = 503);
      if (refused(request, response)) return;
      const auto s = nlohmann::json::parse(request.body);
      if (s["id"] != request.get_param_value("statementId")) return void(response.status = 400);
      const auto known = statements.find(s["id"].get<std::string>());
      if (known != statements.end() && known->second != s) return void(response.status = 409);
      if (known == statements.end()) store(s);
      response.status = 204;
    });
    server_.Get("/xapi/statements", [this](const httplib::Request& request, httplib::Response& response) {
      std::lock_guard lock(mutex_);
      const auto known = statements.find(request.get_param_value("statementId"));
      if (known == statements.end()) return void(response.status = 404);
      response.set_content(known->second.dump(), "application/json");
    });
    port = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
  }
  ~TestLrs() {
    server_.stop();
    thread_.join();
  }
  std::string endpoint() const { return "http://127.0.0.1:" + std::to_string(port) + "/xapi/"; }

  int port = 0;
  int posts = 0;
  int fail_next = 0;  // answer this many requests with 503 first
  std::map<std::string, nlohmann::json> statements;
  std::set<std::string> voided;

 private:
  bool failing() { return fail_next > 0 && fail_next-- > 0; }
  void store(const nlohmann::json& s) {
    statements[s["id"].get<std::string>()] = s;
    if (s["verb"]["id"] == "http://adlnet.gov/expapi/verbs/voided") voided.insert(s["object"]["id"].get<std::string>());
  }
  httplib::Server server_;
  std::thread thread_;
  std::mutex mutex_;
};

class LrsTest : public testing::ServerTest {
 protected:
  LrsOptions options() const {
    LrsOptions o;
    o.endpoint = lrs_.endpoint();
    o.basic_auth = "lrs-key:lrs-secret";
    o.first_pause = std::chrono::milliseconds(5);
    return o;
  }
  nlohmann::json statements() {
    auto db = db::Database::open(database_path_, testing::reader());
    auto all = db::xapi_statements(db, "2026");
    for (auto& v : db::xapi_voiding_statements(db, "2026")) all.push_back(v);
    return all;
  }
  TestLrs lrs_;
};

TEST_F(LrsTest, EveryStatementIsStoredOnceHoweverOftenItIsSent) {
  const auto first = send_statements(statements(), options());
  EXPECT_EQ(first.sent, 5u);
  EXPECT_EQ(first.already_there, 0u);
  EXPECT_EQ(lrs_.statements.size(), 5u);
  const auto second = send_statements(statements(), options());
  EXPECT_EQ(second.sent, 0u);
  EXPECT_EQ(second.already_there, 5u);
  EXPECT_EQ(lrs_.statements.size(), 5u);
  for (const auto& [id, s] : lrs_.statements) {
    EXPECT_EQ(s.dump().find(".lkrec"), std::string::npos) << "a local path in " << s.dump();
  }
}

TEST_F(LrsTest, AnOverrideSendsANewStatementAndVoidsTheOldOne) {
  send_statements(statements(), options());
  const auto before = lrs_.statements;
  {
    auto db = db::Database::open(database_path_);
    const auto instructor = db.find_or_add_instructor("Dr. Halsted");
    db.add_review({bob_attempt_ - 1, instructor.id, std::nullopt, "", 75.0, "video"}, std::nullopt);
  }
  const auto summary = send_statements(statements(), options());
  EXPECT_EQ(summary.sent, 2u) << "the new result and the void";
  EXPECT_EQ(summary.already_there, 4u);
  ASSERT_EQ(lrs_.voided.size(), 1u);
  const std::string old_id = *lrs_.voided.begin();
  ASSERT_EQ(before.count(old_id), 1u) << "the voided statement is one the LRS had";
  EXPECT_DOUBLE_EQ(before.at(old_id)["result"]["score"]["raw"].get<double>(), 41.25);
  int with_new_score = 0;
  for (const auto& [id, s] : lrs_.statements) {
    if (s.contains("result") && s["result"]["score"]["raw"] == 75.0) ++with_new_score;
  }
  EXPECT_EQ(with_new_score, 1);
}

TEST_F(LrsTest, BatchesAndRetries) {
  auto o = options();
  o.batch_size = 2;
  lrs_.fail_next = 2;
  const auto summary = send_statements(statements(), o);
  EXPECT_EQ(summary.sent, 5u);
  EXPECT_EQ(lrs_.posts, 2 + 3) << "two 503s, then three batches of at most two";
}

TEST_F(LrsTest, ARefusalOrAnUnreachableLrsIsAnErrorNamingIt) {
  auto wrong = options();
  wrong.basic_auth = "lrs-key:guess";
  try {
    send_statements(statements(), wrong);
    ADD_FAILURE() << "wrong credentials accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("answered 401: bad credentials"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(lrs_.statements.empty());
  auto nowhere = options();
  nowhere.endpoint = "http://127.0.0.1:1/xapi";
  nowhere.attempts = 2;
  try {
    send_statements(statements(), nowhere);
    ADD_FAILURE() << "an unreachable LRS succeeded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot reach it"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("after 2 attempts"), std::string::npos) << e.what();
  }
  auto bad = options();
  bad.endpoint = "ftp://127.0.0.1/xapi";
  EXPECT_THROW(send_statements(statements(), bad), InputError);
}

}  // namespace
}  // namespace lapknot::web
