// lapknot serve on a PostgreSQL database (the central one of a programme): logins kept in its
// sessions table, so that a restart logs nobody out and two servers on it share them. Runs
// against the throwaway cluster that ctest starts (tests/db/pg_cluster.sh, fixture "postgres").
#include <gtest/gtest.h>

#include <unistd.h>

#include "../db/db_test_support.hpp"
#include "web_test_support.hpp"

namespace lapknot::web {
namespace {

using testing::Login;

class PostgresServerTest : public testing::ServerTest {
 protected:
  // A fresh schema in the cluster's test database; "" (and a failure saying why) without one.
  std::string database_target() override {
    std::string why_not;
    server_target_ = db::testing::postgres_test_server(&why_not);
    if (server_target_.empty()) {
      ADD_FAILURE() << why_not;
      return "";
    }
    schema_ = "lapknot_web_" + std::to_string(getpid());
    db::PgConnection admin(server_target_, false);
    admin.execute_script("DROP SCHEMA IF EXISTS " + schema_ + " CASCADE; CREATE SCHEMA " + schema_);
    return server_target_ + " options='-csearch_path=" + schema_ + "'";
  }
  void TearDown() override {
    ServerTest::TearDown();
    if (!schema_.empty()) db::PgConnection(server_target_, false).execute_script("DROP SCHEMA IF EXISTS " + schema_ + " CASCADE");
  }
  std::string server_target_, schema_;
};

TEST_F(PostgresServerTest, SessionsAreStoredAsAHashSurviveARestartAndAreSharedByTwoServers) {
  ASSERT_FALSE(database_path_.empty());
  const Login halsted = login("halsted");
  expect_only_session(halsted, "halsted");
  start(options());  // a restart
  EXPECT_EQ(client().Get("/review", halsted.headers())->status, 200) << "the restart logged halsted out";
  Server other(options());
  const int other_port = other.bind("127.0.0.1", 0);
  std::thread other_thread([&] { other.run(); });
  auto c = client(other_port);
  EXPECT_EQ(c.Get("/review", halsted.headers())->status, 200) << "the second server refused the session";
  EXPECT_EQ(c.Post("/logout", halsted.headers(), httplib::Params{{"csrf", halsted.csrf}})->status, 303);
  other.stop();
  other_thread.join();
  EXPECT_EQ(client().Get("/review", halsted.headers())->status, 303) << "logged out on one server, still in on the other";
  EXPECT_EQ(session_rows(), 0) << "log out deletes the row";
}

}  // namespace
}  // namespace lapknot::web
