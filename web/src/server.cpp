// `lapknot serve` (see server.hpp for the design): routes, sessions, CSRF, the login limit and the
// role checks. Each handler reads who is asking first (a session cookie naming a user that still
// exists), refuses what that user may not do before touching the database, and writes only
// through Database calls that are one transaction each.
#include "lapknot/web/server.hpp"

#include <httplib.h>

#include <arpa/inet.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

#include "lapknot/common/error.hpp"
#include "lapknot/db/report.hpp"
#include "lapknot/db/xapi.hpp"
#include "lapknot/web/password.hpp"
#include "pages.hpp"

namespace lapknot::web {

// The server's state about who is logged in, named (not file-local) because Server::Impl, a class
// of the header's, holds it.
namespace login_state {

using Clock = std::chrono::steady_clock;

// Refused logins per key ("name:..." and "address:...") within a sliding window.
class LoginLimiter {
 public:
  LoginLimiter(int allowed, std::chrono::seconds window) : allowed_(allowed), window_(window) {}
  bool blocked(const std::string& key) {
    std::lock_guard lock(mutex_);
    auto& times = prune(key);
    return static_cast<int>(times.size()) >= allowed_;
  }
  void refused(const std::string& key) {
    std::lock_guard lock(mutex_);
    // Keys whose refusals all left the window go, so that guessed names do not pile up.
    std::erase_if(failures_, [this](const auto& entry) {
      return entry.second.empty() || entry.second.back() + window_ < Clock::now();
    });
    prune(key).push_back(Clock::now());
  }

 private:
  std::deque<Clock::time_point>& prune(const std::string& key) {
    auto& times = failures_[key];
    while (!times.empty() && times.front() + window_ < Clock::now()) times.pop_front();
    return times;
  }
  int allowed_;
  std::chrono::seconds window_;
  std::mutex mutex_;
  std::map<std::string, std::deque<Clock::time_point>> failures_;
};

}  // namespace login_state

namespace {

constexpr const char* kSessionCookie = "lapknot_session";
constexpr const char* kLoginCookie = "lapknot_login";
constexpr int kLoginFormSeconds = 600;

std::optional<std::string> cookie(const httplib::Request& request, const std::string& name) {
  const std::string header = request.get_header_value("Cookie");
  std::size_t at = 0;
  while (at < header.size()) {
    const std::size_t end = std::min(header.find(';', at), header.size());
    std::string pair = header.substr(at, end - at);
    const auto start = pair.find_first_not_of(' ');
    pair = start == std::string::npos ? "" : pair.substr(start);
    const auto equals = pair.find('=');
    if (equals != std::string::npos && pair.substr(0, equals) == name) return pair.substr(equals + 1);
    at = end + 1;
  }
  return std::nullopt;
}

// A `next` after login must be a path on this server, never another site ("//evil", "http://").
std::string local_path(const std::string& next) {
  if (next.size() < 1 || next[0] != '/' || (next.size() > 1 && (next[1] == '/' || next[1] == '\\'))) return "/";
  return next;
}

// Who asks: the session's user, as the database has them now.
struct Caller {
  db::User user;
  std::string token;
  std::string csrf;
  pages::Viewer viewer() const { return {user.name, user.role, csrf}; }
};

bool sees_all(const db::User& user) { return user.role == db::Role::kDirector || user.role == db::Role::kAdmin; }

bool has_cohort(const db::User& user, const std::string& cohort) {
  return user.role == db::Role::kInstructor && std::find(user.cohorts.begin(), user.cohorts.end(), cohort) != user.cohorts.end();
}

bool may_see_trainee(const db::User& user, const db::Trainee& trainee) {
  if (user.role == db::Role::kTrainee) return user.trainee_id == trainee.id;
  return sees_all(user) || has_cohort(user, trainee.cohort);
}

bool may_review(const db::User& user, const db::Trainee& trainee) { return has_cohort(user, trainee.cohort); }

bool may_see_cohort(const db::User& user, const std::string& cohort) { return sees_all(user) || has_cohort(user, cohort); }

// A refusal: the status and a message for the person (never a stack of internals).
struct Refusal {
  int status;
  std::string message;
};

// An OSATS item, override or text field of the review form; Refusal 400 naming the field.
std::optional<int> osats_item(const httplib::Request& request, int item) {
  const std::string field = "osats_" + std::to_string(item);
  const std::string text = request.get_param_value(field.c_str());
  if (text.empty()) return std::nullopt;
  if (text.size() != 1 || text[0] < '1' || text[0] > '5') {
    throw Refusal{400, field + " (" + db::kOsatsItemNames[static_cast<std::size_t>(item - 1)] +
                           "): must be a whole number from 1 to 5, got '" + text + "'"};
  }
  return text[0] - '0';
}

db::ReviewDef review_from_form(const httplib::Request& request, db::Id attempt_id, db::Id instructor_id) {
  db::ReviewDef def;
  def.attempt_id = attempt_id;
  def.instructor_id = instructor_id;
  std::array<int, db::kOsatsItems> items{};
  int given = 0;
  for (int i = 1; i <= db::kOsatsItems; ++i) {
    if (auto value = osats_item(request, i)) items[static_cast<std::size_t>(i - 1)] = *value, ++given;
  }
  if (given != 0 && given != db::kOsatsItems) {
    throw Refusal{400, "osats: give all seven OSATS items or none (" + std::to_string(given) + " given)"};
  }
  if (given == db::kOsatsItems) def.osats = items;
  def.comment = request.get_param_value("comment");
  def.override_reason = request.get_param_value("reason");
  const std::string override_text = request.get_param_value("override");
  if (!override_text.empty()) {
    std::size_t used = 0;
    double value = -1;
    try {
      value = std::stod(override_text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != override_text.size() || !std::isfinite(value) || value < 0 || value > 100) {
      throw Refusal{400, "override: must be a number from 0 to 100, got '" + override_text + "'"};
    }
    def.override_score = value;
    if (def.override_reason.find_first_not_of(" \t") == std::string::npos) {
      throw Refusal{400, "reason: an override needs a reason (it is kept with the review and in the audit log)"};
    }
  } else if (!def.override_reason.empty()) {
    throw Refusal{400, "reason: a reason is only for an override; give the override score too, or put it in the comment"};
  }
  if (!def.osats && def.comment.empty() && !def.override_score) {
    throw Refusal{400, "review: nothing to save; give the OSATS items, a comment or an override"};
  }
  return def;
}

std::string review_audit_detail(const db::ReviewDef& def, const db::Attempt& attempt) {
  std::ostringstream detail;
  detail << "review";
  if (def.osats) {
    int total = 0;
    for (int item : *def.osats) total += item;
    detail << ", OSATS " << total << "/35";
  }
  if (def.override_score) {
    char text[96];
    std::snprintf(text, sizeof text, ", override %.1f (was %.1f)", *def.override_score, attempt.effective_score());
    detail << text << ", reason: " << def.override_reason;
  }
  if (!def.comment.empty()) detail << ", comment: " << def.comment;
  return detail.str();
}

}  // namespace

struct Server::Impl {
  ServerOptions options;
  db::Database database;
  std::mutex database_mutex;  // the Database is one connection: one request at a time uses it
  login_state::LoginLimiter limiter;
  std::vector<std::string> trusted_proxies;  // canonical spellings
  std::mutex rescoring_mutex;
  std::set<db::Id> rescoring;  // attempts whose rescore runs now (its replay is outside the lock)
  std::string dummy_hash;  // verified against for unknown names, so they take as long as known ones
  httplib::Server http;

  explicit Impl(const ServerOptions& o)
      : options(o),
        database(db::Database::open(o.database)),
        limiter(o.login_failures_allowed, o.login_window),
        trusted_proxies(parse_trusted_proxies(o.trusted_proxies)),
        dummy_hash(hash_password(random_token(16))) {
    database.delete_expired_sessions(std::chrono::system_clock::now());
    routes();
  }

  // Where the request is from (a trusted proxy's X-Forwarded-For, else the peer), as the login
  // limit keys on it and the audit log names it.
  std::string from(const httplib::Request& request) const {
    std::vector<std::string> forwarded;
    const auto range = request.headers.equal_range("X-Forwarded-For");
    for (auto it = range.first; it != range.second; ++it) forwarded.push_back(it->second);
    return client_address(request.remote_addr, forwarded, trusted_proxies);
  }
  std::string from_text(const httplib::Request& request) const {
    const std::string client = from(request);
    return "from " + client + (client == request.remote_addr ? "" : " (via " + request.remote_addr + ")");
  }

  std::string cookie_attributes(int max_age_seconds) const {
    return "; Path=/; HttpOnly; SameSite=Strict; Max-Age=" + std::to_string(max_age_seconds) +
           (options.secure_cookies ? "; Secure" : "");
  }

  static void security_headers(httplib::Response& response) {
    response.set_header("Content-Security-Policy",
                        "default-src 'none'; style-src 'unsafe-inline'; img-src 'self' data:; form-action 'self'; "
                        "frame-ancestors 'none'; base-uri 'none'");
    response.set_header("X-Content-Type-Options", "nosniff");
    response.set_header("Referrer-Policy", "same-origin");
    response.set_header("Cache-Control", "no-store");
  }

  void html(httplib::Response& response, const std::string& page, int status = 200) {
    response.status = status;
    response.set_content(page, "text/html; charset=utf-8");
  }

  void redirect(httplib::Response& response, const std::string& to) {
    response.status = 303;
    response.set_header("Location", to);
  }

  // The session's user, from the database: a session opened by this server before a restart, or
  // by another server on the same database, is as good. last_seen_at is written at most once a
  // minute per session, so that reading pages costs no write each.
  std::optional<Caller> caller(const httplib::Request& request) {
    const auto token = cookie(request, kSessionCookie);
    if (!token || token->empty()) return std::nullopt;
    const auto now = std::chrono::system_clock::now();
    const std::string hash = token_hash(*token);
    const auto session = database.find_session(hash, now);
    if (!session) return std::nullopt;
    auto user = database.find_user(session->user_id);
    if (!user) return std::nullopt;
    if (now - session->last_seen_at > std::chrono::minutes(1)) database.touch_session(hash, now);
    return Caller{*user, *token, session->csrf};
  }

  // Every page handler: the database lock, who asks, and errors as pages. A GET without a session
  // goes to the login page; a POST without one, or without its session's CSRF token, is refused
  // before the handler runs.
  using Handler = std::function<void(const httplib::Request&, httplib::Response&, const Caller&)>;
  // A handler made with `locked` false runs without the lock (it takes it itself, briefly).
  httplib::Server::Handler page(Handler handler, bool post = false, bool locked = true) {
    return [this, handler, post, locked](const httplib::Request& request, httplib::Response& response) {
      security_headers(response);
      std::unique_lock lock(database_mutex);
      std::optional<Caller> who;
      try {
        who = caller(request);
        if (!who) {
          if (post) throw Refusal{403, "no session: log in first"};
          return redirect(response, "/login?next=" + httplib::detail::encode_query_param(request.path));
        }
        if (post && !equal_in_constant_time(request.get_param_value("csrf"), who->csrf)) {
          throw Refusal{403, "the form's CSRF token is missing or wrong: reload the page and submit it again"};
        }
        if (!locked) lock.unlock();
        handler(request, response, *who);
      } catch (const Refusal& refusal) {
        const auto viewer = who ? std::optional(who->viewer()) : std::nullopt;
        html(response, pages::error(viewer ? &*viewer : nullptr, refusal.status, refusal.message), refusal.status);
      } catch (const InputError& e) {
        const auto viewer = who ? std::optional(who->viewer()) : std::nullopt;
        html(response, pages::error(viewer ? &*viewer : nullptr, 400, e.what()), 400);
      } catch (const std::exception& e) {
        html(response, pages::error(nullptr, 500, std::string("internal error: ") + e.what()), 500);
      }
    };
  }

  static db::Id id_in_path(const httplib::Request& request) {
    try {
      return std::stoll(request.matches[1].str());
    } catch (const std::exception&) {
      throw Refusal{404, "no such page"};
    }
  }

  db::Trainee trainee_or_refuse(db::Id id, const db::User& user) {
    const auto trainee = database.find_trainee(id);
    if (!trainee) throw Refusal{404, "no trainee " + std::to_string(id)};
    if (!may_see_trainee(user, *trainee)) throw Refusal{403, "trainee " + std::to_string(id) + " is not yours to see"};
    return *trainee;
  }

  std::pair<db::Attempt, db::Trainee> attempt_or_refuse(db::Id id, const db::User& user) {
    auto attempt = database.get_attempt(id);
    if (!attempt) throw Refusal{404, "no attempt " + std::to_string(id)};
    const auto trainee = database.find_trainee(attempt->record.trainee_id);
    if (!trainee || !may_see_trainee(user, *trainee)) {
      throw Refusal{403, "attempt " + std::to_string(id) + " is not yours to see"};
    }
    return {std::move(*attempt), *trainee};
  }

  void routes() {
    http.Get("/login", [this](const httplib::Request& request, httplib::Response& response) {
      security_headers(response);
      login_form(response, request.get_param_value("next"), "", 200);
    });
    http.Post("/login", [this](const httplib::Request& request, httplib::Response& response) {
      security_headers(response);
      std::lock_guard lock(database_mutex);
      try {
        login(request, response);
      } catch (const std::exception& e) {
        html(response, pages::error(nullptr, 500, std::string("internal error: ") + e.what()), 500);
      }
    });
    http.Post("/logout", page([this](const httplib::Request&, httplib::Response& response, const Caller& who) {
      database.close_session(token_hash(who.token));
      database.add_audit({who.user.id, db::AuditAction::kLogout, std::nullopt, ""});
      response.set_header("Set-Cookie", std::string(kSessionCookie) + "=" + cookie_attributes(0));
      redirect(response, "/login");
    }, true));
    http.Get("/", page([this](const httplib::Request&, httplib::Response& response, const Caller& who) {
      if (who.user.role == db::Role::kTrainee) return redirect(response, "/trainees/" + std::to_string(*who.user.trainee_id));
      redirect(response, who.user.role == db::Role::kInstructor ? "/review" : "/cohorts");
    }));
    http.Get(R"(/trainees/(\d+))", page([this](const httplib::Request& request, httplib::Response& response,
                                               const Caller& who) { trainee_page(request, response, who); }));
    http.Get(R"(/attempts/(\d+))", page([this](const httplib::Request& request, httplib::Response& response,
                                               const Caller& who) { attempt_page(request, response, who, ""); }));
    http.Post(R"(/attempts/(\d+)/review)", page([this](const httplib::Request& request, httplib::Response& response,
                                                       const Caller& who) { post_review(request, response, who); },
                                                true));
    http.Post(R"(/attempts/(\d+)/rescore)", page([this](const httplib::Request& request, httplib::Response& response,
                                                        const Caller& who) { post_rescore(request, response, who); },
                                                 true, false));
    http.Get(R"(/attempts/(\d+)/pictures/(top|side)\.png)",
             page([this](const httplib::Request& request, httplib::Response& response, const Caller& who) {
               attempt_picture(request, response, who);
             }));
    http.Get("/review", page([this](const httplib::Request&, httplib::Response& response, const Caller& who) {
      review_queue(response, who);
    }));
    http.Get("/cohorts", page([this](const httplib::Request&, httplib::Response& response, const Caller& who) {
      cohorts_page(response, who);
    }));
    http.Get(R"(/cohorts/([^/]+))", page([this](const httplib::Request& request, httplib::Response& response,
                                                const Caller& who) { cohort_page(request, response, who); }));
    http.Get(R"(/cohorts/([^/]+)/report\.(csv|json|html|xapi\.json))",
             page([this](const httplib::Request& request, httplib::Response& response, const Caller& who) {
               cohort_export(request, response, who);
             }));
    http.Get("/audit", page([this](const httplib::Request&, httplib::Response& response, const Caller& who) {
      if (who.user.role != db::Role::kAdmin) throw Refusal{403, "the audit log is for admins"};
      html(response, pages::audit(who.viewer(), database.list_audit()));
    }));
  }

  void login_form(httplib::Response& response, const std::string& next, const std::string& message, int status) {
    const std::string token = random_token();
    response.set_header("Set-Cookie", std::string(kLoginCookie) + "=" + token + cookie_attributes(kLoginFormSeconds));
    html(response, pages::login(token, local_path(next), message), status);
  }

  void login(const httplib::Request& request, httplib::Response& response) {
    const std::string name = request.get_param_value("user");
    const std::string password = request.get_param_value("password");
    const std::string next = request.get_param_value("next");
    const auto form_token = cookie(request, kLoginCookie);
    if (!form_token || !equal_in_constant_time(*form_token, request.get_param_value("csrf"))) {
      return login_form(response, next, "The login form had expired or was not this server's; log in again.", 403);
    }
    const std::string name_key = "name:" + name;
    const std::string address_key = "address:" + from(request);
    if (limiter.blocked(name_key) || limiter.blocked(address_key)) {
      database.add_audit({std::nullopt, db::AuditAction::kLoginRefused, std::nullopt,
                          "user '" + name + "' " + from_text(request) + ": too many refused logins"});
      return login_form(response, next, "Too many refused logins; wait a few minutes and try again.", 429);
    }
    const auto user = database.find_user_by_name(name);
    const bool good = verify_password(user ? user->password_hash : dummy_hash, password) && user;
    if (!good) {
      limiter.refused(name_key);
      limiter.refused(address_key);
      database.add_audit({user ? std::optional(user->id) : std::nullopt, db::AuditAction::kLoginRefused, std::nullopt,
                          "user '" + name + "' " + from_text(request) + ": wrong user or password"});
      return login_form(response, next, "Wrong user or password.", 401);
    }
    const std::string token = random_token();
    const auto now = std::chrono::time_point_cast<db::TimePoint::duration>(std::chrono::system_clock::now());
    database.open_session({token_hash(token), user->id, random_token(), now, now, now + options.session_lifetime});
    database.add_audit({user->id, db::AuditAction::kLogin, std::nullopt, from_text(request)});
    response.set_header("Set-Cookie", std::string(kSessionCookie) + "=" + token +
                                          cookie_attributes(static_cast<int>(options.session_lifetime.count())));
    redirect(response, local_path(next));
  }

  void trainee_page(const httplib::Request& request, httplib::Response& response, const Caller& who) {
    const db::Trainee trainee = trainee_or_refuse(id_in_path(request), who.user);
    std::string page;
    database.read_snapshot([&] {
      const auto report = db::build_cohort_report(database, trainee.cohort);
      const auto self = std::find_if(report.trainees.begin(), report.trainees.end(),
                                     [&](const db::TraineeSummary& t) { return t.trainee.id == trainee.id; });
      db::AttemptFilter own;
      own.trainee_id = trainee.id;
      auto attempts = database.list_attempts(own);
      std::sort(attempts.begin(), attempts.end(),
                [](const db::Attempt& a, const db::Attempt& b) { return a.record.ended_at > b.record.ended_at; });
      page = pages::trainee(who.viewer(), *self, attempts);
    });
    html(response, page);
  }

  void attempt_page(const httplib::Request& request, httplib::Response& response, const Caller& who,
                    const std::string& message) {
    std::string page;
    database.read_snapshot([&] {
      const auto [attempt, trainee] = attempt_or_refuse(id_in_path(request), who.user);
      const bool staff = who.user.role != db::Role::kTrainee;
      page = pages::attempt(who.viewer(), trainee, attempt, database.reviews_for_attempt(attempt.id),
                            staff ? database.list_audit(attempt.id) : std::vector<db::AuditEntry>{},
                            may_review(who.user, trainee), static_cast<bool>(options.attempt_rescore),
                            static_cast<bool>(options.attempt_pictures),
                            tool_paths(attempt), message);
    });
    html(response, page);
  }

  // The caller's tool paths; a recording that cannot be read leaves the page without them (the
  // rest of the attempt is still worth seeing), saying so in the server's log.
  std::vector<ToolPath> tool_paths(const db::Attempt& attempt) {
    if (!options.attempt_tool_paths) return {};
    try {
      return options.attempt_tool_paths(database, attempt);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "lapknot serve: attempt %lld: no tool paths: %s\n", static_cast<long long>(attempt.id), e.what());
      return {};
    }
  }

  void attempt_picture(const httplib::Request& request, httplib::Response& response, const Caller& who) {
    if (!options.attempt_pictures) throw Refusal{404, "this server makes no pictures"};
    const auto [attempt, trainee] = attempt_or_refuse(id_in_path(request), who.user);
    const std::string prefix = (std::filesystem::path(options.picture_dir) / ("attempt-" + std::to_string(attempt.id))).string();
    const std::string file = prefix + "-" + request.matches[2].str() + ".png";
    std::error_code error;
    if (!std::filesystem::is_regular_file(file, error)) {
      std::filesystem::create_directories(options.picture_dir, error);
      try {
        options.attempt_pictures(database, attempt, prefix);
      } catch (const std::exception& e) {
        throw Refusal{503, std::string("cannot make the pictures of attempt ") + std::to_string(attempt.id) + ": " + e.what()};
      }
    }
    std::ifstream in(file, std::ios::binary);
    if (!in) throw Refusal{503, "the picture of attempt " + std::to_string(attempt.id) + " was not written"};
    response.set_content(std::string(std::istreambuf_iterator<char>(in), {}), "image/png");
  }

  void post_review(const httplib::Request& request, httplib::Response& response, const Caller& who) {
    const auto [attempt, trainee] = attempt_or_refuse(id_in_path(request), who.user);
    if (!may_review(who.user, trainee)) {
      throw Refusal{403, "only an instructor of cohort " + trainee.cohort + " reviews attempt " + std::to_string(attempt.id)};
    }
    const db::ReviewDef def = review_from_form(request, attempt.id, *who.user.instructor_id);
    database.add_review(def, db::AuditEvent{who.user.id, db::AuditAction::kReview, attempt.id,
                                            review_audit_detail(def, attempt)});
    redirect(response, "/attempts/" + std::to_string(attempt.id));
  }

  // A rescore is an instructor's, as a review is (directors read, admins read the log). Its replay
  // runs outside the database lock (the handler is registered unlocked): the checks, then the
  // caller's rescore, which takes the lock only for its own short reads and its one write. One
  // rescore of an attempt at a time: a second is refused while the first replays.
  void post_rescore(const httplib::Request& request, httplib::Response& response, const Caller& who) {
    if (!options.attempt_rescore) throw Refusal{404, "this server does not rescore"};
    std::unique_lock lock(database_mutex);
    const auto [attempt, trainee] = attempt_or_refuse(id_in_path(request), who.user);
    if (!may_review(who.user, trainee)) {
      throw Refusal{403, "only an instructor of cohort " + trainee.cohort + " rescores attempt " + std::to_string(attempt.id)};
    }
    lock.unlock();
    {
      std::lock_guard claim(rescoring_mutex);
      if (!rescoring.insert(attempt.id).second) {
        throw Refusal{409, "attempt " + std::to_string(attempt.id) + " is being rescored by another request; reload its page in a moment"};
      }
    }
    struct Release {
      Impl& impl;
      db::Id id;
      ~Release() {
        std::lock_guard claim(impl.rescoring_mutex);
        impl.rescoring.erase(id);
      }
    } release{*this, attempt.id};
    const ServerOptions::WithDatabase with_database = [this](const std::function<void(db::Database&)>& body) {
      std::lock_guard locked(database_mutex);
      body(database);
    };
    const RescoreReply reply = options.attempt_rescore(with_database, attempt, {who.user.id, from_text(request)});
    if (!reply.stored) throw Refusal{409, reply.message};
    redirect(response, "/attempts/" + std::to_string(attempt.id));
  }

  void review_queue(httplib::Response& response, const Caller& who) {
    if (who.user.role == db::Role::kTrainee) throw Refusal{403, "the review list is for instructors"};
    std::vector<pages::AttemptRow> rows;
    database.read_snapshot([&] {
      std::map<db::Id, db::Trainee> trainees;
      for (const auto& t : database.list_trainees()) trainees[t.id] = t;
      for (auto& a : database.list_attempts()) {
        const auto& t = trainees.at(a.record.trainee_id);
        if (!may_see_trainee(who.user, t)) continue;
        const bool reviewed = a.reviewing_instructor_id.has_value();
        rows.push_back({std::move(a), t.display_name, t.cohort, reviewed});
      }
    });
    std::stable_sort(rows.begin(), rows.end(), [](const pages::AttemptRow& a, const pages::AttemptRow& b) {
      if (a.reviewed != b.reviewed) return !a.reviewed;
      return a.attempt.record.ended_at > b.attempt.record.ended_at;
    });
    html(response, pages::review_queue(who.viewer(), rows));
  }

  void cohorts_page(httplib::Response& response, const Caller& who) {
    if (who.user.role == db::Role::kTrainee) throw Refusal{403, "cohorts are for instructors and directors"};
    std::map<std::string, pages::CohortRow> rows;
    database.read_snapshot([&] {
      std::map<db::Id, std::string> cohort_of;
      for (const auto& t : database.list_trainees()) {
        if (!may_see_cohort(who.user, t.cohort)) continue;
        cohort_of[t.id] = t.cohort;
        auto& row = rows[t.cohort];
        row.cohort = t.cohort;
        ++row.trainees;
      }
      for (const auto& a : database.list_attempts()) {
        const auto found = cohort_of.find(a.record.trainee_id);
        if (found != cohort_of.end()) ++rows[found->second].attempts;
      }
    });
    std::vector<pages::CohortRow> list;
    for (auto& [name, row] : rows) list.push_back(row);
    html(response, pages::cohorts(who.viewer(), list));
  }

  std::string cohort_or_refuse(const httplib::Request& request, const Caller& who) {
    const std::string cohort = request.matches[1].str();
    if (who.user.role == db::Role::kTrainee || !may_see_cohort(who.user, cohort)) {
      throw Refusal{403, "cohort " + cohort + " is not yours to see"};
    }
    return cohort;
  }

  void cohort_page(const httplib::Request& request, httplib::Response& response, const Caller& who) {
    const std::string cohort = cohort_or_refuse(request, who);
    std::string page;
    database.read_snapshot([&] {
      const auto report = db::build_cohort_report(database, cohort);
      page = pages::cohort(who.viewer(), report, metric_charts(report));
    });
    html(response, page);
  }

  // Per exercise and criterion metric of the cohort's attempts: each trainee's values in order and
  // the target, both from the score breakdowns (the database keeps no curriculum targets).
  std::vector<pages::MetricChart> metric_charts(const db::CohortReport& report) {
    std::map<db::Id, std::string> names;
    for (const auto& t : report.trainees) names[t.trainee.id] = t.trainee.display_name;
    db::AttemptFilter filter;
    filter.cohort = report.cohort;
    std::map<std::pair<std::string, std::string>, pages::MetricChart> charts;
    std::map<std::pair<std::string, std::string>, std::map<db::Id, std::size_t>> series_of;
    for (const auto& a : database.list_attempts(filter)) {  // by trainee, exercise, end time
      const auto& breakdown = a.rescores.empty() ? a.record.score_breakdown : a.rescores.back().score_breakdown;
      if (!breakdown.contains("criteria") || !breakdown["criteria"].is_array()) continue;
      for (const auto& c : breakdown["criteria"]) {
        if (!c.is_object() || !c.contains("metric") || !c["metric"].is_string() || !c.contains("value") ||
            !c["value"].is_number()) {
          continue;
        }
        const auto key = std::pair{a.record.exercise_id, c["metric"].get<std::string>()};
        auto& chart = charts[key];
        chart.exercise_id = key.first;
        chart.metric = key.second;
        chart.unit = c.value("unit", std::string());
        chart.op = c.value("op", std::string());
        if (c.contains("threshold") && c["threshold"].is_number()) chart.target = c["threshold"].get<double>();
        auto& index = series_of[key];
        if (!index.count(a.record.trainee_id)) {
          index[a.record.trainee_id] = chart.series.size();
          chart.series.push_back({names[a.record.trainee_id], {}});
        }
        chart.series[index[a.record.trainee_id]].second.push_back(c["value"].get<double>());
      }
    }
    std::vector<pages::MetricChart> list;
    for (const auto& exercise : report.exercise_ids) {
      for (auto& [key, chart] : charts) {
        if (key.first == exercise) list.push_back(std::move(chart));
      }
    }
    return list;
  }

  void cohort_export(const httplib::Request& request, httplib::Response& response, const Caller& who) {
    const std::string cohort = cohort_or_refuse(request, who);
    const std::string format = request.matches[2].str();
    std::ostringstream text;
    if (format == "xapi.json") {
      text << db::export_json_text(db::xapi_statements(database, cohort)) << "\n";
      return response.set_content(text.str(), "application/json");
    }
    const auto report = db::build_cohort_report(database, cohort);
    if (format == "csv") {
      db::write_csv(report, text);
      response.set_header("Content-Disposition", "attachment; filename=\"cohort.csv\"");
      return response.set_content(text.str(), "text/csv; charset=utf-8");
    }
    if (format == "json") {
      text << db::export_json_text(db::to_json(report)) << "\n";
      return response.set_content(text.str(), "application/json");
    }
    db::write_html(report, text);
    response.set_content(text.str(), "text/html; charset=utf-8");
  }
};

Server::Server(const ServerOptions& options) : impl_(std::make_unique<Impl>(options)) {}
Server::~Server() = default;

int Server::bind(const std::string& host, int port) {
  const int bound = port == 0 ? impl_->http.bind_to_any_port(host.c_str())
                              : (impl_->http.bind_to_port(host.c_str(), port) ? port : -1);
  if (bound <= 0) {
    throw InputError("command line", "--listen",
                     "cannot listen on " + host + ":" + std::to_string(port) + " (in use, or not this machine's address)");
  }
  return bound;
}

void Server::run() { impl_->http.listen_after_bind(); }
void Server::stop() { impl_->http.stop(); }

namespace {

// An address in one spelling (inet_ntop's), or "" when the text is no IPv4 or IPv6 address.
std::string canonical_address(std::string text) {
  const auto first = text.find_first_not_of(" \t"), last = text.find_last_not_of(" \t");
  text = first == std::string::npos ? "" : text.substr(first, last - first + 1);
  char out[INET6_ADDRSTRLEN] = {};
  unsigned char raw[sizeof(in6_addr)] = {};
  if (inet_pton(AF_INET, text.c_str(), raw) == 1 && inet_ntop(AF_INET, raw, out, sizeof out)) return out;
  if (inet_pton(AF_INET6, text.c_str(), raw) == 1 && inet_ntop(AF_INET6, raw, out, sizeof out)) return out;
  return "";
}

}  // namespace

std::vector<std::string> parse_trusted_proxies(const std::vector<std::string>& texts) {
  std::vector<std::string> addresses;
  for (const auto& text : texts) {
    std::size_t at = 0;
    while (at <= text.size()) {
      const std::size_t end = std::min(text.find(',', at), text.size());
      const std::string item = text.substr(at, end - at);
      const std::string address = canonical_address(item);
      if (address.empty()) {
        throw InputError("command line", "--trusted-proxy",
                         "expects IPv4 or IPv6 addresses (repeated, or separated by commas), e.g. 127.0.0.1, got '" +
                             item + "'");
      }
      addresses.push_back(address);
      at = end + 1;
    }
  }
  return addresses;
}

std::string client_address(const std::string& peer, const std::vector<std::string>& forwarded_for_headers,
                           const std::vector<std::string>& trusted_proxies) {
  const auto trusted = [&](const std::string& address) {
    return std::find(trusted_proxies.begin(), trusted_proxies.end(), address) != trusted_proxies.end();
  };
  if (!trusted(canonical_address(peer))) return peer;
  // Each proxy appends the address it was connected from, so read from the right: past the
  // trusted proxies, the first address is the client as the nearest untrusted hop saw it; what
  // lies further left anyone could have written.
  std::vector<std::string> hops;
  for (const auto& header : forwarded_for_headers) {
    std::size_t at = 0;
    while (at <= header.size()) {
      const std::size_t end = std::min(header.find(',', at), header.size());
      hops.push_back(header.substr(at, end - at));
      at = end + 1;
    }
  }
  std::string client = peer;
  for (auto hop = hops.rbegin(); hop != hops.rend(); ++hop) {
    const std::string address = canonical_address(*hop);
    if (address.empty()) return peer;
    client = address;
    if (!trusted(address)) break;
  }
  return client;
}

std::pair<std::string, int> parse_listen_address(const std::string& text) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0) {
    throw InputError("command line", "--listen", "expects HOST:PORT, e.g. 127.0.0.1:8080, got '" + text + "'");
  }
  const std::string port_text = text.substr(colon + 1);
  int port = -1;
  if (!port_text.empty() && port_text.size() <= 5 &&
      std::all_of(port_text.begin(), port_text.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    port = std::stoi(port_text);
  }
  if (port < 0 || port > 65535) {
    throw InputError("command line", "--listen", "port must be a whole number from 0 to 65535, got '" + port_text + "'");
  }
  return {text.substr(0, colon), port};
}

}  // namespace lapknot::web
