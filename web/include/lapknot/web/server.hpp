#pragma once
// `lapknot serve`: the progress database in a browser, for the people who work with it.
//   trainee     their exercises, attempts, scores with the rubric's reasons, learning curves;
//   instructor  the attempts of their cohorts to review, an attempt's page (metrics against the
//               rubric's targets, the knot's throws, reviews), OSATS annotation, an override
//               with a reason, and a rescore under the current rubric;
//   director    every cohort: the proficiency matrix, score distributions, exports (CSV, JSON,
//               xAPI, the printable HTML report);
//   admin       all a director sees, and the audit log.
//
// Design. One process holds one Database (a writer: annotations and the audit log) behind a
// mutex, so the handlers of cpp-httplib's thread pool use it one at a time; every page is built
// from one read snapshot. The one long request, a rescore's replay, runs outside that lock
// (attempt_rescore below). Sessions live in the database (schema version 8), so a restart logs
// nobody out and servers on one database share them: a random 256-bit token in a cookie
// (HttpOnly, SameSite=Strict, Secure when served behind TLS), stored only as its SHA-256, maps to
// the user and that session's CSRF token, which every form carries and every POST must return.
// The login form has its own CSRF token in a short-lived cookie. Refused logins are counted per
// login name and per client address (behind a trusted proxy, the address it forwarded for); past
// the limit a name or address is refused for the window even with the right password. Authorisation is checked per request against the user read from
// the database, so a role or cohort changed there applies at the next request. A refused request
// changes nothing in the database; a login, a refused login, a logout, every review and every
// rescore are written to the audit log with who and when.
#include <array>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "lapknot/db/database.hpp"

namespace lapknot::web {

// One instrument's tip over an attempt, as the attempt page draws it: in the scene's world frame W
// (the frame the scene file places the pad and the trocars in, z up), from above (x, y) and from
// the side (x, z), every instrument on one plot with its port, in mm (docs/web.md, "Tool paths").
struct ToolPath {
  std::string instrument;                        // "left", "right"
  std::vector<std::array<double, 3>> points_mm;  // tip positions in the scene's frame W, in mm, in order
  std::array<double, 3> port_mm{};               // the instrument's trocar pivot in W, in mm
};

// What became of a rescore asked for from the browser.
struct RescoreReply {
  bool stored = false;
  std::string message;  // the new score, or why there is none (e.g. scored under the current rubric already)
};

struct ServerOptions {
  std::string database;                 // --db: a SQLite file or a PostgreSQL target
  bool secure_cookies = false;          // add Secure to cookies: set when a TLS proxy is in front
  int login_failures_allowed = 5;       // refused logins per name (and per address) within the window
  std::chrono::seconds login_window{std::chrono::minutes(15)};
  std::chrono::seconds session_lifetime{std::chrono::hours(8)};
  // Pictures of an attempt's final knot, made by the caller (the program replays the recording and
  // renders offscreen; this library links neither): writes PREFIX-top.png and PREFIX-side.png and
  // returns their paths, or throws. Unset: attempt pages have no pictures. Each is made once, into
  // picture_dir, at the first request (seconds: other requests wait meanwhile).
  std::function<std::vector<std::string>(db::Database& database, const db::Attempt& attempt, const std::string& prefix)>
      attempt_pictures;
  std::string picture_dir;
  // The instruments' tip paths of an attempt, read by the caller from its recording (this library
  // reads no recordings). Unset: attempt pages have none. Read at each page view.
  std::function<std::vector<ToolPath>(db::Database& database, const db::Attempt& attempt)> attempt_tool_paths;
  // Addresses of reverse proxies (--trusted-proxy; IPv4 or IPv6, exact). Only a request whose peer
  // is one of them has its X-Forwarded-For read: the client is the right-most address there that
  // is not a trusted proxy. From any other peer the header is ignored (a client can write it).
  std::vector<std::string> trusted_proxies;
  // Rescores an attempt under its exercise's current rubric, made by the caller (the program
  // replays the recording and scores it; this library does neither): stores the score with
  // Database::add_rescore, audited as by `actor`, with the progress it changes. Unset: attempt
  // pages offer no rescore. It runs WITHOUT the database lock, so that a replay (seconds) holds up
  // no other request: every use of the database goes through with_database, which runs its body
  // under the lock (keep those short: the checks before the replay, the one write after). The
  // server lets one rescore of an attempt run at a time (another is refused with 409); the store
  // must refuse a score under a rubric version the attempt has by then (another server's rescore).
  using WithDatabase = std::function<void(const std::function<void(db::Database& database)>& body)>;
  std::function<RescoreReply(const WithDatabase& with_database, const db::Attempt& attempt, const db::AuditActor& actor)>
      attempt_rescore;
};

// The address a request is from: the peer's, or, when the peer is a trusted proxy, the right-most
// address of X-Forwarded-For (all its headers, in order) that is not a trusted proxy (the left-most
// one if every one is). An entry that is not an IP address ends the search with the peer's address.
// Exposed for tests.
std::string client_address(const std::string& peer, const std::vector<std::string>& forwarded_for_headers,
                           const std::vector<std::string>& trusted_proxies);
// Each of --trusted-proxy's addresses in a canonical spelling; InputError naming --trusted-proxy
// for one that is not an IPv4 or IPv6 address.
std::vector<std::string> parse_trusted_proxies(const std::vector<std::string>& texts);

class Server {
 public:
  // Opens the database as a writer (InputError for a bad one, as every command).
  explicit Server(const ServerOptions& options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds host:port (port 0: an ephemeral one) and returns the port; InputError naming --listen
  // when it cannot.
  int bind(const std::string& host, int port);
  // Serves until stop() (from another thread or a signal handler's thread).
  void run();
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// "127.0.0.1:8080" -> host and port; InputError naming --listen otherwise (port 0-65535).
std::pair<std::string, int> parse_listen_address(const std::string& text);

}  // namespace lapknot::web
