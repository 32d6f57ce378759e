#pragma once
// A real `lapknot serve` for each test: a fresh SQLite database with two cohorts (trainees, attempts
// with the rubric's reasons and criteria, an instructor per cohort, a director and an admin), the
// Server on 127.0.0.1 at an ephemeral port in a thread (rescoring with a stand-in for the
// program's), and an HTTP client that logs in as a user the way a browser does (the login form's
// cookie and token, then the session cookie).
// Eigen (through knot_io.hpp) before httplib: httplib brings <resolv.h>, whose macro `_res`
// renames a parameter of Eigen's products.
#include "lapknot/topology/knot_io.hpp"

#include <gtest/gtest.h>
#include <httplib.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <filesystem>
#include <map>
#include <string>
#include <thread>

#include "lapknot/common/error.hpp"
#include "lapknot/db/database.hpp"
#include "lapknot/web/password.hpp"
#include "lapknot/web/server.hpp"

namespace lapknot::web::testing {

constexpr const char* kPassword = "correct horse battery staple";

struct Login {
  std::string session;  // the session cookie's value
  std::string csrf;     // the session's CSRF token, as its pages carry it
  httplib::Headers headers() const { return {{"Cookie", std::string("lapknot_session=") + session}}; }
};

// A cookie's value from a Set-Cookie header ("name=value; Path=/; ...").
inline std::string set_cookie_value(const httplib::Result& result, const std::string& name) {
  const std::string header = result->get_header_value("Set-Cookie");
  if (header.rfind(name + "=", 0) != 0) return {};
  return header.substr(name.size() + 1, header.find(';') - name.size() - 1);
}

inline db::OpenOptions reader() {
  db::OpenOptions options;
  options.read_only = true;
  return options;
}

// The first form's CSRF token in a page (a plain search: <regex> warns in the sanitizer build).
inline std::string csrf_in(const std::string& page) {
  const std::string field = "name='csrf' value='";
  const auto at = page.find(field);
  if (at == std::string::npos) return {};
  const auto from = at + field.size();
  const std::string token = page.substr(from, page.find('\'', from) - from);
  const bool hex = !token.empty() && token.find_first_not_of("0123456789abcdef") == std::string::npos;
  return hex ? token : std::string();
}

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (std::filesystem::temp_directory_path() / "lapknot-web-XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
    database_path_ = database_target();
    if (database_path_.empty()) return;  // the subclass failed, saying why
    populate();
    start(options());
  }
  void TearDown() override {
    stop();
    std::filesystem::remove_all(dir_);
  }

  // The database the test's server serves: a fresh SQLite file (a subclass may give another).
  virtual std::string database_target() { return (dir_ / "lapknot.db").string(); }

  // The test server's options: its database, 3 refused logins allowed, the stand-in rescore.
  ServerOptions options() {
    ServerOptions o;
    o.database = database_path_;
    o.login_failures_allowed = 3;
    o.attempt_rescore = [this](const ServerOptions::WithDatabase& with_database, const db::Attempt& attempt,
                               const db::AuditActor& actor) { return fake_rescore(with_database, attempt, actor); };
    return o;
  }
  // (Re)starts the test's server with `o` on a new ephemeral port (port_).
  void start(const ServerOptions& o) {
    stop();
    server_ = std::make_unique<Server>(o);
    port_ = server_->bind("127.0.0.1", 0);
    thread_ = std::thread([this] { server_->run(); });
    // Until it answers: cpp-httplib's stop() before its listen loop has started is lost, and a
    // stop() right after start() (a test restarting the server) would then wait forever.
    for (int i = 0; i < 200 && !client().Get("/login"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  void stop() {
    if (server_) server_->stop();
    if (thread_.joinable()) thread_.join();
    server_.reset();
  }

  // A client of the test's server, or of another one on `port`.
  httplib::Client client(int port = 0) const {
    httplib::Client c("127.0.0.1", port ? port : port_);
    c.set_connection_timeout(5);
    c.set_read_timeout(20);
    return c;
  }

  // POST /login as a browser does: GET the form (its cookie and token), then submit it.
  // `extra` headers go with the POST (e.g. X-Forwarded-For).
  httplib::Result post_login(const std::string& user, const std::string& password, const std::string& next = "/",
                             int port = 0, const httplib::Headers& extra = {}) {
    auto c = client(port);
    auto form = c.Get("/login");
    const std::string login_cookie = set_cookie_value(form, "lapknot_login");
    httplib::Headers headers = extra;
    headers.emplace("Cookie", "lapknot_login=" + login_cookie);
    return c.Post("/login", headers,
                  httplib::Params{{"csrf", csrf_in(form->body)}, {"user", user}, {"password", password}, {"next", next}});
  }

  Login login(const std::string& user) {
    auto result = post_login(user, kPassword);
    EXPECT_EQ(result->status, 303) << user << ": " << result->body;
    Login login{set_cookie_value(result, "lapknot_session"), ""};
    auto home = client().Get("/audit", login.headers());  // every page, a refusal too, carries the logout form
    login.csrf = csrf_in(home->body);
    EXPECT_FALSE(login.csrf.empty()) << home->body;
    return login;
  }

  // The sessions table holds `user`'s session `who` and no other, by the hash of its token.
  void expect_only_session(const Login& who, const std::string& user) {
    auto db = db::Database::open(database_path_, reader());
    auto row = db.connection().prepare("SELECT token_hash, csrf, user_id FROM sessions");
    ASSERT_TRUE(row.step()) << "no session stored";
    EXPECT_EQ(row.column_text(0), token_hash(who.session));
    EXPECT_NE(row.column_text(0), who.session) << "the token itself is stored";
    EXPECT_EQ(row.column_text(1), who.csrf);
    EXPECT_EQ(row.column_int(2), db.find_user_by_name(user)->id);
    EXPECT_FALSE(row.step()) << "more than one session";
  }
  std::int64_t session_rows() {
    auto db = db::Database::open(database_path_, reader());
    auto count = db.connection().prepare("SELECT count(*) FROM sessions");
    count.step();
    return count.column_int(0);
  }

  // Everything a request could change, to compare before and after a refused one.
  std::string database_state() {
    auto db = db::Database::open(database_path_, reader());
    std::string state;
    for (const char* table : {"trainees", "instructors", "attempts", "attempt_scores", "reviews", "progress", "users",
                              "user_cohorts", "audit_log", "sessions"}) {
      auto row = db.connection().prepare(std::string("SELECT count(*) FROM ") + table);
      row.step();
      state += std::string(table) + "=" + std::to_string(row.column_int(0)) + " ";
    }
    for (const auto& a : db.list_attempts()) state += std::to_string(a.id) + ":" + std::to_string(a.effective_score()) + " ";
    return state;
  }

  // The program replays and scores (rescore_cli.hpp, tested by cli.serve); here rubric-2 takes 20
  // points off and passes from 50. As the program's, it checks and stores through with_database
  // (under the server's lock) and "replays" between, without it: there the test may hold it at
  // replay_gate_ (while replay_held_ is set) and write to the database meanwhile (during_replay_).
  // A rescore under rubric-2 that is there by the store is refused, as the program's is.
  RescoreReply fake_rescore(const ServerOptions::WithDatabase& with_database, const db::Attempt& attempt,
                            const db::AuditActor& actor) {
    ++rescores_asked_;
    for (const auto& s : attempt.rescores) {
      if (s.rubric_version == "rubric-2") return {false, "scored under rubric rubric-2 already"};
    }
    {
      std::unique_lock lock(replay_mutex_);
      ++replays_running_;
      replay_changed_.notify_all();
      replay_changed_.wait(lock, [this] { return !replay_held_; });
      --replays_running_;
    }
    if (during_replay_) during_replay_();
    const double score = std::max(0.0, attempt.record.score - 20.0);
    RescoreReply reply{true, "rescored under rubric rubric-2"};
    with_database([&](db::Database& database) {
      try {
        database.add_rescore(attempt.id, {"rubric-2", score, score >= 50.0, {{"reasons", nlohmann::json::array()}}, {}},
                             actor);
      } catch (const InputError& e) {
        reply = {false, std::string("stored meanwhile: ") + e.what()};
      }
    });
    return reply;
  }
  // Holds the stand-in's replays until release_replays(); waits for `n` to be held.
  void hold_replays() {
    std::lock_guard lock(replay_mutex_);
    replay_held_ = true;
  }
  bool wait_for_held_replays(int n) {
    std::unique_lock lock(replay_mutex_);
    return replay_changed_.wait_for(lock, std::chrono::seconds(10), [&] { return replays_running_ >= n; });
  }
  void release_replays() {
    std::lock_guard lock(replay_mutex_);
    replay_held_ = false;
    replay_changed_.notify_all();
  }

  // A square knot's two throws as topology::throws_json stores them: the first wrapped by the right
  // hand, laid down at 14.25 s and slipped once; the second wrapped by the left, an air knot.
  static nlohmann::json tracked_throws() {
    topology::Throw first, second;
    first.time = 12.5, first.sense = ThrowSense::kLeft, first.factor = "3_1*", first.tracked = true, first.formed_at = 12.48;
    first.instrument = 1, first.laid_at = 14.25, first.slips = 1;
    second.time = 30.0, second.sense = ThrowSense::kRight, second.factor = "3_1", second.alternates = true, second.tracked = true;
    second.formed_at = 29.97, second.instrument = 0, second.air_knot = true;
    const std::vector<topology::Throw> throws = {first, second};
    return nlohmann::json::parse(topology::throws_json(throws));
  }

  void populate() {
    auto db = db::Database::open(database_path_);
    db.register_curriculum({"fls-knot-tying", "1.0", "sha256:web-test", "data/curricula/fls.json"});
    ada_ = db.add_trainee({"Ada <b>Lovelace</b>", "2026", std::string("S-001")}).id;
    bob_ = db.add_trainee({"Bob Novice", "2026", std::nullopt}).id;
    cy_ = db.add_trainee({"Cy Elsewhere", "2025", std::nullopt}).id;
    const auto start = std::chrono::system_clock::time_point{} + std::chrono::hours(24 * 365 * 57);
    int n = 0;
    std::map<db::Id, db::ProgressRecord> progress;  // three passes in a row make proficient
    for (const db::Id trainee : {ada_, ada_, ada_, bob_, bob_, cy_}) {
      db::AttemptRecord a;
      a.trainee_id = trainee;
      a.exercise_id = "square-knot";
      a.curriculum_hash = "sha256:web-test";
      a.started_at = start + std::chrono::minutes(10 * ++n);
      a.ended_at = a.started_at + std::chrono::seconds(90 + n);
      a.recording_path = "r" + std::to_string(n) + ".lkrec";
      a.recording_checksum = "fnv1a64:" + std::to_string(n);
      a.metrics = {{"time", {{"value", 90.0 + n}, {"unit", "s"}}}, {"path_length_left", {{"value", 1234.5}, {"unit", "mm"}}}};
      a.passed = n != 4;
      a.score = a.passed ? 80.0 + n : 41.25;
      a.rubric_version = "rubric-1";
      a.score_breakdown = {
          {"reasons", a.passed ? nlohmann::json::array() : nlohmann::json::array({"score zero: granny tied, square required"})},
          {"criteria", {{{"metric", "knot_slippage"}, {"op", "<="}, {"threshold", 2.0}, {"value", a.passed ? 0.5 : 4.5},
                         {"unit", "mm"}, {"measured", true}, {"passed", a.passed}}}},
          {"zero_conditions", {{{"metric", "thread.breakage"}, {"op", "=="}, {"threshold", 1.0},
                                {"value", a.passed ? 0.0 : 1.0}, {"unit", "flag"}, {"measured", true},
                                {"passed", !a.passed}}}}};
      a.knot_type = a.passed ? KnotType::kSquare : KnotType::kGranny;
      // Ada's attempts and Bob's first (the one the screenshots show) store their throws as a
      // session does (with the crossing tracker's state); the others as attempts stored before it.
      a.throw_sequence = trainee == ada_ || n == 4 ? tracked_throws()
                                         : nlohmann::json{{{"time", 12.5}, {"wraps", 1}, {"sense", "left"}},
                                                          {{"time", 30.0}, {"wraps", 1}, {"sense", "right"}}};
      auto& row = progress[trainee];
      row.trainee_id = trainee;
      row.exercise_id = a.exercise_id;
      ++row.attempts;
      row.total_passes += a.passed ? 1 : 0;
      row.consecutive_passes = a.passed ? row.consecutive_passes + 1 : 0;
      row.status = row.consecutive_passes >= 3 ? db::ProgressStatus::kProficient : db::ProgressStatus::kOpen;
      const db::Id id = db.insert_attempt(a, {row});
      (trainee == cy_ ? other_cohort_attempt_ : trainee == bob_ ? bob_attempt_ : ada_attempt_) = id;
    }
    const auto halsted = db.add_instructor("Dr. Halsted");
    const auto osler = db.add_instructor("Dr. Osler");
    const auto hash = hash_password(kPassword, PasswordCost::kMinimum);
    db.add_user({"ada", hash, db::Role::kTrainee, ada_, std::nullopt, {}});
    db.add_user({"bob", hash, db::Role::kTrainee, bob_, std::nullopt, {}});
    db.add_user({"halsted", hash, db::Role::kInstructor, std::nullopt, halsted.id, {"2026"}});
    db.add_user({"osler", hash, db::Role::kInstructor, std::nullopt, osler.id, {"2025"}});
    db.add_user({"director", hash, db::Role::kDirector, std::nullopt, std::nullopt, {}});
    db.add_user({"admin", hash, db::Role::kAdmin, std::nullopt, std::nullopt, {}});
  }

  std::filesystem::path dir_;
  std::string database_path_;
  std::unique_ptr<Server> server_;
  std::thread thread_;
  int port_ = 0;
  std::atomic<int> rescores_asked_{0};  // calls of fake_rescore (from the server's threads)
  std::mutex replay_mutex_;
  std::condition_variable replay_changed_;
  bool replay_held_ = false;
  int replays_running_ = 0;
  std::function<void()> during_replay_;  // runs in fake_rescore after the replay, before the store
  db::Id ada_ = 0, bob_ = 0, cy_ = 0;
  db::Id ada_attempt_ = 0, bob_attempt_ = 0, other_cohort_attempt_ = 0;  // the last of each
};

}  // namespace lapknot::web::testing
