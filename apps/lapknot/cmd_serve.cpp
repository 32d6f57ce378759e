// `lapknot serve`: the progress database in a browser (web/server.hpp), rescoring as `lapknot
// rescore` does (rescore_cli.hpp). Runs until SIGINT or SIGTERM, which a thread of its own waits
// for, so that the server is stopped outside a signal handler.
#include <csignal>
#include <iostream>
#include <thread>

#include "command.hpp"
#include "db_cli.hpp"
#include "lapknot/db/postgres.hpp"
#include "lapknot/engine/realtime.hpp"
#include "lapknot/engine/scene.hpp"
#include "lapknot/hw/recording.hpp"
#include "lapknot/web/server.hpp"
#include "pictures.hpp"
#include "recordings_cli.hpp"
#include "rescore_cli.hpp"
#include "training_cli.hpp"

namespace lapknot::cli::serve_command {
namespace {

const std::string kHelp = std::string(
                               "usage: lapknot serve [--listen HOST:PORT] [--secure-cookies] [--trusted-proxy ADDR[,ADDR...]]...\n"
                               "                     [--pictures DIR] [--curriculum FILE] [--db PATH]\n\n"
                               "Serves the database's pages to trainees, instructors, directors and admins, each\n"
                               "after logging in (add users with `lapknot user add`). --listen defaults to\n"
                               "127.0.0.1:8080 (port 0: any free port, printed). The server speaks plain HTTP:\n"
                               "serve other machines through a TLS reverse proxy and give --secure-cookies, so\n"
                               "browsers send the session cookie over HTTPS only (docs/web.md); --trusted-proxy\n"
                               "names the proxy's address, whose X-Forwarded-For then gives the client's address\n"
                               "for the login limit and the audit log (from any other peer it is ignored). Logins\n"
                               "are kept in the database: a restart logs nobody out. An attempt's page\n"
                               "shows the final knot from the top and the side, rendered offscreen from its\n"
                               "recording at the first request and kept in --pictures (default PATH.pictures\n"
                               "beside a SQLite database, ./lapknot-pictures for PostgreSQL), and the\n"
                               "instruments' tip paths read from the recording. An instructor rescores an attempt\n"
                               "of their cohorts under its exercise's rubric in --curriculum (default the bundled\n"
                               "FLS curriculum, as `lapknot rescore`), audited with who and when.\n\n"
                               "options:\n") +
                           kDbOptionHelp;

int run(const Args& all) {
  Args args = all;
  web::ServerOptions options;
  options.database = take_database_path(args);
  const auto [host, port] = web::parse_listen_address(take_option(args, "--listen", "127.0.0.1:8080"));
  options.secure_cookies = take_flag(args, "--secure-cookies");
  for (std::string proxies; !(proxies = take_option(args, "--trusted-proxy")).empty();) {
    options.trusted_proxies.push_back(proxies);
  }
  web::parse_trusted_proxies(options.trusted_proxies);  // a bad address is a usage error now
  const bool postgres = db::is_postgres_target(options.database);
  options.picture_dir = take_option(args, "--pictures", postgres ? "lapknot-pictures" : options.database + ".pictures");
  options.attempt_pictures = [](db::Database& database, const db::Attempt& attempt, const std::string& prefix) {
    return render_attempt_pictures(local_recording(database, attempt.record), prefix);
  };
  // In the scene's frame W, as the session placed each instrument (its trocar's mount: W = pivot +
  // R_world_D * D), so that both instruments share one plot and its axes mean what the scene says.
  options.attempt_tool_paths = [](db::Database& database, const db::Attempt& attempt) {
    const std::string file = local_recording(database, attempt.record);
    const hw::Recording recording = hw::read_recording(file);
    const std::vector<engine::InstrumentMount> mounts =
        engine::scene_mounts(engine::load_scene(training::recording_info(file).scene_path));
    std::vector<web::ToolPath> paths;
    for (std::size_t i = 0; i < recording.header.instruments.size() && i < mounts.size(); ++i) {
      const engine::InstrumentMount& mount = mounts[i];
      const Eigen::Vector3d port_mm = 1000.0 * mount.pivot_world;
      web::ToolPath path{recording.header.instruments[i].name, {}, {port_mm.x(), port_mm.y(), port_mm.z()}};
      path.points_mm.reserve(recording.samples[i].size());
      for (const auto& tick : recording.samples[i]) {
        const Eigen::Vector3d tip_W_mm = 1000.0 * (mount.pivot_world + mount.R_world_D * hw::tip_position_D(tick.sample));
        path.points_mm.push_back({tip_W_mm.x(), tip_W_mm.y(), tip_W_mm.z()});
      }
      paths.push_back(std::move(path));
    }
    return paths;
  };
  // Loaded before serving: a bad file is exit 3 now, not a failed rescore later.
  const curriculum::Curriculum rubrics = load_curriculum_option(args);
  // The replay runs outside the server's database lock; the plan and the store (score, audit entry
  // and the trainee's progress, one transaction) inside it.
  options.attempt_rescore = [&rubrics](const web::ServerOptions::WithDatabase& with_database, const db::Attempt& attempt,
                                       const db::AuditActor& actor) {
    RescorePlan plan;
    with_database([&](db::Database& database) { plan = plan_rescore(database, rubrics, attempt); });
    if (plan.refused) return web::RescoreReply{false, plan.refused->message};
    const db::ScoreVersion version = replay_score(plan);
    RescoreResult result;
    with_database([&](db::Database& database) {
      result = store_rescore(database, attempt, version, actor, [&](db::Database& stored, db::Id) {
        return training::progress_rows(stored, rubrics, attempt.record.trainee_id);
      });
    });
    return web::RescoreReply{result.outcome == RescoreOutcome::kRescored, result.message};
  };
  expect_positionals(args, 0, "no positional arguments");
  // Blocked before any thread starts, so every thread inherits the mask and only sigwait sees them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  web::Server server(options);
  const int bound = server.bind(host, port);
  std::cout << "lapknot serve: http://" << host << ":" << bound << "/ (database " << options.database
            << "); stop with Ctrl-C" << std::endl;
  std::thread waiter([&] {
    int signal = 0;
    sigwait(&stop_signals, &signal);
    server.stop();
  });
  server.run();
  if (waiter.joinable()) {
    // run() ended by itself (it cannot serve): wake the waiter.
    pthread_kill(waiter.native_handle(), SIGTERM);
    waiter.join();
  }
  return kOk;
}

}  // namespace

static Registrar serve_command({"serve", "the database in a browser, with logins and roles", kHelp, run});

}  // namespace lapknot::cli::serve_command
