// `lapknot review list|show|annotate`: the instructor's view of recorded attempts.
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "command.hpp"
#include "db_cli.hpp"
#include "pictures.hpp"
#include "progress.hpp"
#include "recordings_cli.hpp"

namespace lapknot::cli::review_command {
namespace {

const std::string kHelp =
    std::string(
        "usage: lapknot review list [--trainee ID | --cohort COHORT] [--exercise EXERCISE] [--db PATH]\n"
        "       lapknot review show ATTEMPT [--pictures PREFIX] [--quiet] [--db PATH]   (PREFIX-top.png, PREFIX-side.png: the final knot)\n"
        "       lapknot review annotate ATTEMPT --instructor NAME [--osats 1,2,3,4,5,4,3]\n"
        "                               [--comment TEXT] [--override SCORE [--reason TEXT]] [--db PATH]\n\n"
        "list      attempts with their effective score and whether they were reviewed\n"
        "show      one attempt: metrics, score breakdown, throw sequence, rescores, reviews; --pictures\n"
        "          replays the attempt, a progress line each second of it on stderr (--quiet: none)\n"
        "annotate  adds a review: the seven OSATS global rating items (each 1-5, in the order\n"
        "          respect for tissue, time and motion, instrument handling, knowledge of\n"
        "          instruments, use of assistants, flow of operation, knowledge of procedure),\n"
        "          a comment, and/or a score override (0-100). An override never erases the\n"
        "          computed score; both stay visible in `review show`.\n\n"
        "options:\n") +
    kDbOptionHelp;

std::string score_text(double score) {
  char text[16];
  std::snprintf(text, sizeof text, "%.1f", score);
  return text;
}

int list(Args args) {
  const std::string path = take_database_path(args);
  const std::string trainee_ref = take_option(args, "--trainee");
  const std::string cohort = take_option(args, "--cohort");
  const std::string exercise = take_option(args, "--exercise");
  expect_positionals(args, 0, "no positional arguments");
  if (!trainee_ref.empty() && !cohort.empty()) {
    throw InputError("command line", "--trainee", "give --trainee or --cohort, not both");
  }
  auto database = open_database(path, DatabaseUse::kRead);
  db::AttemptFilter filter;
  if (!trainee_ref.empty()) filter.trainee_id = resolve_trainee(database, trainee_ref).id;
  if (!cohort.empty()) filter.cohort = cohort;
  if (!exercise.empty()) filter.exercise_id = exercise;
  const auto attempts = database.list_attempts(filter);
  if (attempts.empty()) {
    std::cout << "no attempts match in " << database.path() << "\n";
    return kOk;
  }
  std::map<db::Id, std::string> names;
  std::printf("%7s  %-20s %-24s %-20s %7s %6s %-4s %-10s %s\n", "attempt", "trainee", "exercise", "ended (UTC)", "time",
              "score", "pass", "status", "reviewed");
  for (const auto& a : attempts) {
    auto& name = names[a.record.trainee_id];
    if (name.empty()) name = database.find_trainee(a.record.trainee_id)->display_name;
    const std::string ended = db::format_timestamp(a.record.ended_at).substr(0, 19);
    // An invalid attempt's score and pass are not the trainee's: shown as "-".
    const bool invalid = a.record.status == db::AttemptStatus::kInvalid;
    std::printf("%7lld  %-20.20s %-24.24s %-20s %7s %6s %-4s %-10s %s\n", static_cast<long long>(a.id), name.c_str(),
                a.record.exercise_id.c_str(), ended.c_str(), minutes_seconds(attempt_seconds(a.record)).c_str(),
                invalid ? "-" : score_text(a.effective_score()).c_str(), invalid ? "-" : a.effective_passed() ? "yes" : "no",
                db::to_string(a.record.status),
                a.reviewing_instructor_id ? (a.override_score ? "yes, overridden" : "yes") : "-");
  }
  return kOk;
}

// Prints a JSON value as indented "key: value" lines (objects) or a numbered list (arrays).
void print_json(const nlohmann::json& value, int indent) {
  const std::string pad(static_cast<std::size_t>(indent), ' ');
  if (value.is_object()) {
    for (const auto& [key, item] : value.items()) {
      if (item.is_structured()) {
        std::cout << pad << key << ":\n";
        print_json(item, indent + 2);
      } else {
        std::cout << pad << key << ": " << (item.is_string() ? item.get<std::string>() : item.dump()) << "\n";
      }
    }
  } else if (value.is_array()) {
    int n = 1;
    for (const auto& item : value) {
      if (item.is_structured()) {
        std::cout << pad << n++ << ".\n";
        print_json(item, indent + 2);
      } else {
        std::cout << pad << n++ << ". " << (item.is_string() ? item.get<std::string>() : item.dump()) << "\n";
      }
    }
  } else {
    std::cout << pad << value.dump() << "\n";
  }
}

int show(Args args) {
  const std::string path = take_database_path(args);
  const std::string pictures = take_option(args, "--pictures");
  Progress progress(take_flag(args, "--quiet"));
  expect_positionals(args, 1, "ATTEMPT (an attempt number from `lapknot review list`)");
  auto database = open_database(path, DatabaseUse::kRead);
  const auto a = resolve_attempt(database, args[0]);
  const auto& r = a.record;
  const auto trainee = database.find_trainee(r.trainee_id);
  const auto curriculum = database.find_curriculum(r.curriculum_hash);
  std::cout << "attempt " << a.id << ": " << r.exercise_id << " by " << trainee->display_name << " (trainee "
            << trainee->id << ", cohort " << trainee->cohort << ")\n"
            << "  curriculum   " << curriculum->name << " " << curriculum->version << " (" << r.curriculum_hash << ")\n"
            << "  time         " << db::format_timestamp(r.started_at) << " to " << db::format_timestamp(r.ended_at)
            << " (" << minutes_seconds(attempt_seconds(r)) << ")\n"
            << "  devices      left " << (r.device_left.empty() ? "-" : r.device_left) << ", right "
            << (r.device_right.empty() ? "-" : r.device_right) << "\n"
            << "  recording    " << r.recording_path << " (" << r.recording_checksum << ")\n"
            << "  knot         " << r.knot_type << "\n"
            << "  status       " << db::to_string(r.status) << (r.status_reason.empty() ? "" : " (" + r.status_reason + ")")
            << (r.status == db::AttemptStatus::kInvalid ? ": stopped by the simulator, not counted for or against proficiency" : "")
            << "\n"
            << "  score        " << score_text(r.score) << (r.passed ? " pass" : " fail") << " under rubric "
            << r.rubric_version << " (as recorded)\n";
  for (const auto& s : a.rescores) {
    std::cout << "  rescored     " << score_text(s.score) << (s.passed ? " pass" : " fail") << " under rubric "
              << s.rubric_version << " on " << db::format_timestamp(s.scored_at) << "\n";
  }
  if (a.override_score) std::cout << "  overridden   " << score_text(*a.override_score) << " by an instructor\n";
  std::cout << "  effective    " << score_text(a.effective_score()) << (a.effective_passed() ? " pass" : " fail")
            << "\n\nmetrics:\n";
  for (const auto& [name, metric] : r.metrics.items()) {
    std::printf("  %-28s %12s %s\n", name.c_str(), db::metric_value_text(metric).c_str(),
                metric["unit"].get<std::string>().c_str());
  }
  std::cout << "\nscore breakdown (rubric " << a.effective_rubric_version() << "):\n";
  print_json(a.rescores.empty() ? r.score_breakdown : a.rescores.back().score_breakdown, 2);
  std::cout << "\nthrow sequence:\n";
  if (r.throw_sequence.empty()) std::cout << "  (no throws recognised)\n";
  print_json(r.throw_sequence, 2);
  const auto reviews = database.reviews_for_attempt(a.id);
  std::cout << "\nreviews:" << (reviews.empty() ? " none; add one with `lapknot review annotate " + std::to_string(a.id) + " --instructor NAME ...`" : "") << "\n";
  for (const auto& review : reviews) {
    std::cout << "  " << db::format_timestamp(review.created_at) << " " << review.instructor_name << ":";
    if (review.osats) std::cout << " OSATS total " << review.osats_total() << "/35";
    if (review.override_score) std::cout << " override " << score_text(*review.override_score);
    if (!review.override_reason.empty()) std::cout << " (" << review.override_reason << ")";
    std::cout << "\n";
    if (review.osats) {
      for (int i = 0; i < db::kOsatsItems; ++i) {
        std::printf("    %-26s %d\n", db::kOsatsItemNames[static_cast<std::size_t>(i)],
                    (*review.osats)[static_cast<std::size_t>(i)]);
      }
    }
    if (!review.comment.empty()) std::cout << "    " << review.comment << "\n";
  }
  if (!pictures.empty()) {
    std::cout << "\npictures of the final knot:\n";
    // The replay to the final knot takes as long as the attempt's physics (tens of seconds).
    const double seconds = attempt_seconds(r);
    const auto files = render_attempt_pictures(local_recording(database, r), pictures,
                                               progress.session_ticks("review show: replaying attempt " + std::to_string(a.id), seconds));
    progress.finish();
    for (const auto& file : files) std::cout << "  " << file << "\n";
  }
  return kOk;
}

std::array<int, db::kOsatsItems> parse_osats(const std::string& text) {
  std::array<int, db::kOsatsItems> items{};
  std::stringstream stream(text);
  std::string item;
  std::size_t count = 0;
  while (std::getline(stream, item, ',')) {
    const auto value = parse_whole_number(item);
    if (!value || *value < 1 || *value > 5 || count >= items.size()) {
      throw InputError("command line", "--osats",
                       "expects seven comma-separated items, each 1 to 5 (e.g. 4,3,4,5,3,3,4), got '" + text + "'");
    }
    items[count++] = static_cast<int>(*value);
  }
  if (count != items.size()) {
    throw InputError("command line", "--osats", "expects exactly seven items, got " + std::to_string(count));
  }
  return items;
}

int annotate(Args args) {
  const std::string path = take_database_path(args);
  const std::string instructor = take_option(args, "--instructor");
  const std::string osats = take_option(args, "--osats");
  const std::string comment = take_option(args, "--comment");
  const std::string override_text = take_option(args, "--override");
  const std::string reason = take_option(args, "--reason");
  expect_positionals(args, 1, "ATTEMPT (an attempt number from `lapknot review list`)");
  if (instructor.empty()) throw InputError("command line", "--instructor", "is required (your name)");
  if (osats.empty() && comment.empty() && override_text.empty()) {
    throw InputError("command line", "--osats", "give at least one of --osats, --comment, --override");
  }
  db::ReviewDef def;
  if (!osats.empty()) def.osats = parse_osats(osats);
  if (!override_text.empty()) def.override_score = parse_number(override_text, "--override", 0.0, 100.0);
  def.comment = comment;
  if (!reason.empty() && override_text.empty()) throw InputError("command line", "--reason", "is the reason for an --override");
  def.override_reason = reason;
  auto database = open_database(path, DatabaseUse::kWrite);
  const db::Attempt before = resolve_attempt(database, args[0]);
  def.attempt_id = before.id;
  def.instructor_id = database.find_or_add_instructor(instructor).id;
  // The audit log has every change, those made here too (schema 5; docs/web.md).
  std::string what = command_line_actor(instructor) + ":";
  if (def.osats) what += " OSATS given;";
  if (def.override_score) {
    what += " override " + score_text(*def.override_score) + " replacing " + score_text(before.effective_score());
    if (!reason.empty()) what += " because " + reason;
    what += ";";
  }
  if (!comment.empty()) what += " comment " + comment;
  const auto review = database.add_review(def, db::AuditEvent{std::nullopt, db::AuditAction::kReview, def.attempt_id, what});
  const auto attempt = database.get_attempt(def.attempt_id);
  std::cout << "review " << review.id << " added to attempt " << def.attempt_id << " by " << review.instructor_name;
  if (review.osats) std::cout << "; OSATS total " << review.osats_total() << "/35";
  if (review.override_score) {
    std::cout << "; effective score now " << score_text(attempt->effective_score()) << " (computed "
              << score_text(attempt->rescores.empty() ? attempt->record.score : attempt->rescores.back().score)
              << " kept)";
  }
  std::cout << "\n";
  return kOk;
}

int run(const Args& all) {
  return run_subcommand(all, kHelp, {{"list", list}, {"show", show}, {"annotate", annotate}});
}

}  // namespace

static Registrar review_command({"review", "list, inspect and annotate attempts (instructors)", kHelp, run});

}  // namespace lapknot::cli::review_command
