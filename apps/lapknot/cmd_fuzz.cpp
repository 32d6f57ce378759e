// `lapknot fuzz KIND`: hostile inputs of one file kind, each tried in a child process, counted by
// outcome (issue 28, docs/hardening.md). A case is a seed file mutated by a deterministic stream
// of the run's seed: JSON kinds by structure (a value replaced by a hostile one, removed,
// multiplied, retyped) and then perhaps as text (a token inserted, a byte flipped, a cut); a
// recording by its bytes or by its content rewritten with good CRCs; a database by SQL that goes
// round its constraints or by its pages. The child reads the case as the command line would and
// then uses what it accepted (a scene is stepped, a recording replayed, a database reported), so
// "accepted" means it worked, not only that it parsed.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "db_cli.hpp"
#include "lapknot/topology/knot_io.hpp"
#include "lapknot/topology/knot_track_io.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/common/input_file.hpp"
#include "lapknot/common/json_text.hpp"
#include "lapknot/common/splitmix.hpp"
#include "lapknot/curriculum/curriculum.hpp"
#include "lapknot/db/database.hpp"
#include "lapknot/db/report.hpp"
#include "lapknot/db/xapi.hpp"
#include "lapknot/engine/scene.hpp"
#include "lapknot/hw/recording.hpp"
#include "lapknot/hw/scripted.hpp"
#include "lapknot/training/session.hpp"

namespace lapknot::cli::fuzz_command {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kUsage =
    "usage: lapknot fuzz KIND [--cases N] [--seed S] [--timeout SECONDS] [--keep DIR] [--verbose]\n\n"
    "Tries N hostile variants of bundled inputs of one kind, each in its own process, and counts how each\n"
    "ended: clean reject (bad input, exit 3 in the command), accepted (read and used without fault),\n"
    "internal error (any other exception, or an accepted input that gave a non-finite result), crash\n"
    "(a signal) or hang (longer than the timeout). Exits 0 when only clean rejects and accepts occur,\n"
    "1 otherwise; every other case is kept in DIR to reproduce.\n\n"
    "  KIND        scene, trajectory, curriculum, recording, result, database, or all\n"
    "  --cases N   cases per kind, 1-1000000 (default 300; CI runs 300 a kind)\n"
    "  --seed S    the mutation stream (default 1); the same seed gives the same cases\n"
    "  --timeout   seconds a case may take, 0.1-600 (default 20)\n"
    "  --keep DIR  where failing cases are written (default: a new directory under the temp dir)\n"
    "  --verbose   one line per case: its outcome and the error it met\n";

enum class Outcome { kReject = 0, kAccept = 1, kInternal = 2, kCrash = 3, kHang = 4 };
constexpr int kOutcomes = 5;
constexpr const char* kOutcomeNames[kOutcomes] = {"clean rejects", "accepted", "internal errors", "crashes", "hangs"};

// Exit codes of a case's child process.
constexpr int kChildAccept = 0;
constexpr int kChildReject = 3;
constexpr int kChildInternal = 4;

std::string data_dir() { return std::string(LAPKNOT_SOURCE_DIR) + "/data"; }

// --- Hostile values and mutations ---------------------------------------------------------------

class Mutator {
 public:
  explicit Mutator(std::uint64_t seed) : rng_(scrambled_seed(seed)) {}
  std::size_t below(std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(rng_.next() % n); }
  bool chance(double p) { return rng_.chance(p); }
  template <typename T>
  const T& pick(const std::vector<T>& items) { return items[below(items.size())]; }

  json hostile_value() {
    static const std::vector<json> values = {
        0,     -1,    -0.0,  1e308,  -1e308, 5e-324, 2147483648.0, -9223372036854775807LL, 18446744073709551615ULL,
        1e9,   1e7,   1e6,   0.5,    3,      1e-9,   "",          "none",                   "/dev/zero",
        "..",  "a/b", "left", "x",   nullptr, true,  false,        json::array(),           json::object(),
        json::array({0, 0, 0}), json::array({1e308, -1e308, 0}), json::object({{"t", 0}})};
    if (chance(0.03)) return std::string(70000, 'x');
    return pick(values);
  }

  std::string hostile_token() {
    static const std::vector<std::string> tokens = {
        "1e999", "-1e999", "1e-999", "NaN", "Infinity", "-", "00", "0x1F", "\xff", "\xc3\x28", "\xed\xa0\x80", "\"",
        "{",     "}",      "[",      "]",   ",",        ":", "\\u0000", "\\ud800", "\\", "true", "null", "\n\t\r"};
    if (chance(0.04)) return std::string(3000, '[');
    return pick(tokens);
  }

  // One structural change somewhere in the document.
  void mutate_json(json& document) {
    std::vector<json::json_pointer> paths;
    collect(document, json::json_pointer(), paths);
    if (paths.empty()) return;
    const json::json_pointer path = pick(paths);
    // Half the changes are a person's: a number a little off. The rest are an attacker's.
    if (chance(0.5)) {
      std::vector<json::json_pointer> numbers;
      for (const auto& p : paths) {
        if (document.at(p).is_number()) numbers.push_back(p);
      }
      if (!numbers.empty()) {
        json& number = document.at(pick(numbers));
        number = number.get<double>() * (1 + rng_.uniform(-0.2, 0.2)) + (chance(0.2) ? rng_.uniform(-1e-3, 1e-3) : 0.0);
        return;
      }
    }
    const int operation = static_cast<int>(below(6));
    if (path.empty()) {
      document = hostile_value();
      return;
    }
    json& parent = document.at(path.parent_pointer());
    json& value = document.at(path);
    switch (operation) {
      case 0:
      case 1:
        value = hostile_value();
        return;
      case 2:  // remove it
        if (parent.is_object()) {
          parent.erase(path.back());
        } else if (parent.is_array()) {
          parent.erase(static_cast<std::size_t>(std::stoul(path.back())));
        }
        return;
      case 3:  // multiply it
        if (parent.is_array()) {
          const json copy = value;
          const std::size_t times = pick(std::vector<std::size_t>{1, 10, 1000});
          for (std::size_t i = 0; i < times; ++i) parent.push_back(copy);
        } else {
          value = json::array({value, value});
        }
        return;
      case 4:  // retype it
        if (value.is_number()) {
          value = value.dump();
        } else if (value.is_string()) {
          value = json::array({value});
        } else {
          value = json::object({{"value", value}});
        }
        return;
      default:  // scale a number
        if (value.is_number()) {
          value = value.get<double>() * pick(std::vector<double>{-1.0, 0.0, 1e-6, 1e3, 1e12, 1e300});
        } else if (parent.is_object()) {
          parent["unexpected_" + std::to_string(below(100))] = hostile_value();
        }
        return;
    }
  }

  void mutate_text(std::string& text) {
    if (text.empty()) {
      text = hostile_token();
      return;
    }
    const std::size_t at = below(text.size());
    switch (below(5)) {
      case 0:
        text.insert(at, hostile_token());
        return;
      case 1:
        text[at] = static_cast<char>(text[at] ^ static_cast<char>(1u << below(8)));
        return;
      case 2:
        text.resize(at);
        return;
      case 3:
        text.erase(at, below(64) + 1);
        return;
      default: {
        const std::string span = text.substr(at, below(256) + 1);
        text.insert(below(text.size()), span);
        return;
      }
    }
  }

  // A seed's JSON mutated: one to three structural changes, then perhaps a textual one.
  std::string mutate_json_text(const std::string& seed_text) {
    json document = json::parse(seed_text);
    const std::size_t changes = 1 + below(3);
    for (std::size_t i = 0; i < changes; ++i) mutate_json(document);
    std::string text = document.dump(1);
    if (chance(0.15)) mutate_text(text);
    return text;
  }

  void mutate_bytes(std::string& bytes) {
    const std::size_t changes = 1 + below(4);
    for (std::size_t i = 0; i < changes && !bytes.empty(); ++i) {
      const std::size_t at = below(bytes.size());
      switch (below(4)) {
        case 0:
          bytes[at] = static_cast<char>(bytes[at] ^ static_cast<char>(1u << below(8)));
          break;
        case 1:
          bytes.resize(at);
          break;
        case 2:
          std::fill(bytes.begin() + static_cast<long>(at),
                    bytes.begin() + static_cast<long>(std::min(bytes.size(), at + 1 + below(4096))), '\0');
          break;
        default:
          bytes[at] = static_cast<char>(rng_.next());
          break;
      }
    }
  }

  double hostile_double() {
    static const std::vector<double> values = {std::nan(""), INFINITY, -INFINITY, 0.0, -1.0, 1e308, -1e308,
                                               5e-324, 1e6, 0.5, 2.0, 1e-12};
    return pick(values);
  }

 private:
  static void collect(const json& value, const json::json_pointer& at, std::vector<json::json_pointer>& out) {
    if (out.size() > 20000) return;
    out.push_back(at);
    if (value.is_object()) {
      for (auto it = value.begin(); it != value.end(); ++it) collect(it.value(), at / it.key(), out);
    } else if (value.is_array()) {
      for (std::size_t i = 0; i < value.size(); ++i) collect(value[i], at / i, out);
    }
  }

  SplitMix64 rng_;
};

bool all_finite(const std::vector<physics::Vec3>& points) {
  for (const auto& p : points) {
    if (!p.allFinite()) return false;
  }
  return true;
}

// Thrown by a child when an accepted input gave a result that cannot be right.
struct WrongResult : std::runtime_error {
  using std::runtime_error::runtime_error;
};

void write_file(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

// --- The kinds ------------------------------------------------------------------------------------

// A kind makes case files from its seeds and uses a case as a command would.
struct Kind {
  std::string name;
  std::string extension;
  std::function<void(const fs::path& work)> prepare;                       // once, before the cases
  std::function<std::string(Mutator& m)> make_case;                        // the case's bytes
  std::function<void(const fs::path& case_file, const fs::path& work)> use;  // in the child
};

std::vector<std::string> seed_texts(const std::vector<std::string>& files) {
  std::vector<std::string> out;
  for (const auto& f : files) out.push_back(read_input_file(f));
  return out;
}

std::vector<std::string> bundled(const std::string& folder, const std::vector<std::string>& names) {
  std::vector<std::string> out;
  for (const auto& n : names) out.push_back(data_dir() + "/" + folder + "/" + n);
  return out;
}

// A scene is read and then stepped a little: at most 20 steps, the frames checked for finite points.
void use_scene(const fs::path& file, const fs::path&) {
  engine::Scene scene = engine::load_scene(file.string());
  const double steps = std::min(20.0, scene.duration / scene.dt);
  scene.duration = std::max(1.0, steps) * scene.dt;
  scene.output_interval = scene.duration;
  const engine::RunResult result = engine::run_scene(scene);
  if (!result.stats.completed) return;  // a numerical fault, reported: a clean outcome
  for (const auto& frame : result.frames) {
    if (!all_finite(frame.points)) throw WrongResult("a completed run has a non-finite point at t = " + std::to_string(frame.t));
  }
}

void use_trajectory(const fs::path& file, const fs::path&) {
  const hw::ScriptedTrajectory trajectory = hw::load_trajectory(file.string());
  const double t0 = trajectory.start_time_s(), t1 = trajectory.end_time_s();
  for (int i = 0; i <= 64; ++i) {
    const hw::DeviceSample s = trajectory.evaluate(t0 + (t1 - t0) * i / 64.0 + (i == 64 ? 1.0 : 0.0));
    if (!s.direction_D.allFinite() || !std::isfinite(s.insertion_depth_m) || !std::isfinite(s.roll_rad) ||
        !(s.jaw_opening >= 0 && s.jaw_opening <= 1) || std::abs(s.direction_D.norm() - 1) > 1e-9) {
      throw WrongResult("an accepted trajectory gives an impossible sample at step " + std::to_string(i));
    }
  }
}

void use_curriculum(const fs::path& file, const fs::path&) {
  // Scenes are named relative to the bundled curricula's folder.
  const std::string text = read_input_file(file.string());
  const auto result = curriculum::validate_curriculum_text(text, file.string(), data_dir() + "/curricula");
  if (!result.problems.empty()) throw curriculum::CurriculumError(result.problems);
}

void use_result(const fs::path& file, const fs::path&) {
  const auto frames = topology::load_thread_frames(file.string());
  const json report = json::parse(topology::knot_classification_json(frames));
  if (!report.contains("type")) throw WrongResult("the classification has no type");
  (void)topology::knot_track_json(frames, file.string());
}

// A recording is replayed for at most 50 ticks, through the real-time loop and its guards.
void use_recording(const fs::path& file, const fs::path&) {
  training::SessionSpec spec = training::replay_spec(file.string());
  spec.max_duration = std::min(spec.max_duration, 0.05);
  const training::SessionResult result = training::run_session(spec);
  if (!all_finite(result.final_state.position)) throw WrongResult("the replayed thread has a non-finite node");
}

void use_database(const fs::path& file, const fs::path&) {
  run_with_database_errors([&] {
    {
      db::Database database = open_database(file.string(), DatabaseUse::kRead);
      std::vector<std::string> cohorts;
      for (const auto& t : database.list_trainees()) {
        if (std::find(cohorts.begin(), cohorts.end(), t.cohort) == cohorts.end()) cohorts.push_back(t.cohort);
        (void)database.list_progress(t.id);
      }
      for (const auto& a : database.list_attempts()) {
        (void)database.reviews_for_attempt(a.id);
        if (!std::isfinite(a.effective_score()) || a.effective_score() < 0 || a.effective_score() > 100) {
          throw WrongResult("attempt " + std::to_string(a.id) + " reads with score " + std::to_string(a.effective_score()));
        }
      }
      for (const auto& c : cohorts) {
        const db::CohortReport report = db::build_cohort_report(database, c);
        std::ostringstream sink;
        db::write_csv(report, sink);
        db::write_html(report, sink);
        sink << db::export_json_text(db::to_json(report));
        sink << db::export_json_text(db::xapi_statements(database, c));
      }
    }
    db::Database writer = open_database(file.string(), DatabaseUse::kWrite);
    writer.add_trainee({"Fuzz Case", "fuzz", std::nullopt});
    return 0;
  });
}

// The seed recording: a short scripted session on the thread-handling scene.
void prepare_recording(const fs::path& work) {
  training::SessionSpec spec;
  spec.scene_path = data_dir() + "/scenes/thread-handling.json";
  spec.devices = {"scripted:" + data_dir() + "/trajectories/thread-handling-expert-left.json",
                  "scripted:" + data_dir() + "/trajectories/thread-handling-expert-right.json"};
  spec.record_path = (work / "seed.lkrec").string();
  spec.max_duration = 0.1;
  (void)training::run_session(spec);
}

// The recording's content changed and written again with correct lengths and CRCs, so that what
// is checked is the reader's and the replay's sense, not the checksums.
std::string rewrite_recording(const hw::Recording& seed, Mutator& m, const fs::path& work) {
  hw::Recording r = seed;
  const std::size_t changes = 1 + m.below(3);
  for (std::size_t c = 0; c < changes; ++c) {
    switch (m.below(6)) {
      case 0:
        r.header.tick_rate_hz = m.hostile_double();
        break;
      case 1: {
        auto& instrument = r.header.instruments[m.below(r.header.instruments.size())];
        switch (m.below(4)) {
          case 0: instrument.name = m.pick(std::vector<std::string>{"none", "", "left", "right", "x#y"}); break;
          case 1: instrument.limits.max_force_norm_N = m.hostile_double(); break;
          case 2: instrument.limits.max_tip_speed_m_per_s = m.hostile_double(); break;
          default: instrument.limits.max_insertion_m = m.hostile_double(); break;
        }
        break;
      }
      case 2:
      case 3: {
        auto& stream = r.samples[m.below(r.samples.size())];
        if (stream.empty()) break;
        auto& s = stream[m.below(stream.size())].sample;
        switch (m.below(4)) {
          case 0: s.direction_D.x() = m.hostile_double(); break;
          case 1: s.insertion_depth_m = m.hostile_double(); break;
          case 2: s.jaw_opening = m.hostile_double(); break;
          default: s.timestamp_s = m.hostile_double(); break;
        }
        break;
      }
      case 4:
        if (!r.ticks.empty()) r.ticks[m.below(r.ticks.size())] = m.pick(std::vector<std::uint64_t>{0, 1, ~0ull, 1ull << 40});
        break;
      default: {
        if (r.events.empty()) break;
        auto& e = r.events[m.below(r.events.size())];
        const std::vector<std::string> texts = {"/dev/zero", "/", "/nonexistent.json", "",
                                                data_dir() + "/scenes/instrument-tie-long.json", "zz", "coupled"};
        e.text = m.pick(texts);
        if (m.chance(0.3)) e.instrument = static_cast<std::uint8_t>(m.below(256));
        break;
      }
    }
  }
  const fs::path out = work / "rewritten.lkrec";
  {
    hw::RecordingWriter writer(out.string(), r.header);
    std::size_t next_event = 0;
    const std::size_t n = r.header.instruments.size();
    std::vector<hw::DeviceSample> samples(n);
    std::vector<hw::ReadStatus> statuses(n);
    std::vector<hw::ForceCommand> forces(n);
    for (std::size_t k = 0; k < r.ticks.size(); ++k) {
      while (next_event < r.events.size() && r.events[next_event].tick <= r.ticks[k]) writer.write_event(r.events[next_event++]);
      for (std::size_t i = 0; i < n; ++i) {
        samples[i] = r.samples[i][k].sample;
        statuses[i] = r.samples[i][k].status;
        forces[i] = r.forces[i][k];
      }
      writer.write_tick(r.ticks[k], samples, statuses, forces);
    }
    while (next_event < r.events.size()) writer.write_event(r.events[next_event++]);
    if (m.chance(0.8)) {
      writer.close();
    } else {
      writer.flush();
    }
  }
  return read_input_file(out.string(), "recording", hw::kMaxRecordingBytes);
}

// The seed database: two cohorts, attempts with reviews, rescores and progress.
void prepare_database(const fs::path& work) {
  db::OpenOptions options;
  options.create_if_missing = true;
  db::Database database = db::Database::open((work / "seed.db").string(), options);
  const auto curriculum = database.register_curriculum({"fuzz", "1", "fnv1a64:0000000000000001", "fuzz.json"});
  const auto instructor = database.add_instructor("Dr Fuzz");
  const std::vector<std::string> cohorts = {"2026-a", "2026-b"};
  const auto start = db::TimePoint{} + std::chrono::seconds(1798000000);
  // Named once: GCC 12 warns falsely (-Wrestrict) on literals assigned to strings in this loop.
  const std::string rubric = "1";
  for (int t = 0; t < 4; ++t) {
    const auto trainee = database.add_trainee({"Trainee " + std::to_string(t), cohorts[t % 2], "staff-" + std::to_string(t)});
    for (int a = 0; a < 3; ++a) {
      db::AttemptRecord record;
      record.trainee_id = trainee.id;
      record.exercise_id = a < 2 ? "tie-single-throw" : "tie-square-knot";
      record.curriculum_hash = curriculum.content_hash;
      record.started_at = start + std::chrono::minutes(10 * (3 * t + a));
      record.ended_at = record.started_at + std::chrono::seconds(40 + 5 * a);
      record.device_left = "scripted:left";
      record.device_right = "scripted:right";
      const int n = 10 + 3 * t + a;  // two digits: 10-21
      char name[64];
      std::snprintf(name, sizeof name, "r%d.lkrec", n);
      record.recording_path = name;
      std::snprintf(name, sizeof name, "fnv1a64:00000000000000%d", n);
      record.recording_checksum = name;
      record.metrics = {{"time", {{"value", 40 + 5 * a}, {"unit", "s"}}}, {"path.left", {{"value", 0.8}, {"unit", "m"}}}};
      record.score = 60 + 10 * a;
      record.passed = a > 0;
      record.rubric_version = rubric;
      record.knot_type = a < 2 ? KnotType::kOverhand : KnotType::kSquare;
      record.throw_sequence = json::array({"single (right)"});
      db::ProgressRecord progress;
      progress.trainee_id = trainee.id;
      progress.exercise_id = record.exercise_id;
      progress.status = a > 0 ? db::ProgressStatus::kOpen : db::ProgressStatus::kLocked;
      progress.consecutive_passes = a > 0 ? 1 : 0;
      progress.total_passes = a > 0 ? 1 : 0;
      progress.attempts = a < 2 ? a + 1 : 1;
      const db::Id id = database.insert_attempt(record, {progress});
      if (a == 1) {
        db::ReviewDef review;
        review.attempt_id = id;
        review.instructor_id = instructor.id;
        review.osats = std::array<int, db::kOsatsItems>{3, 4, 3, 4, 3, 4, 3};
        review.comment = "steady";
        review.override_score = 75;
        database.add_review(review);
      }
      if (a == 2) database.add_rescore(id, {"2", 72, true, json::object(), record.ended_at});
    }
  }
}

// A damaged copy of the seed database: SQL that goes round its constraints, or its bytes.
std::string damage_database(const std::string& seed_bytes, Mutator& m, const fs::path& work) {
  const fs::path file = work / "damaged.db";
  write_file(file, seed_bytes);
  if (m.chance(0.35)) {
    std::string bytes = seed_bytes;
    m.mutate_bytes(bytes);
    return bytes;
  }
  {
    db::OpenOptions options;
    options.quick_check = false;
    db::Database database = db::Database::open(file.string(), options);
    auto& connection = database.connection();
    std::vector<std::string> tables;
    {
      auto list = connection.prepare("SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%'");
      while (list.step()) tables.push_back(list.column_text(0));
    }
    const std::string table = m.pick(tables);
    std::vector<std::string> columns;
    {
      auto info = connection.prepare("SELECT name FROM pragma_table_info(?1)");
      info.bind(1, table);
      while (info.step()) columns.push_back(info.column_text(0));
    }
    const std::string column = columns.empty() ? "rowid" : m.pick(columns);
    const std::vector<std::string> values = {
        "NULL", "-1", "0", "500", "9e999", "-9e999", "1e308", "''", "'x'", "X'FF'", "CAST(X'FFFE41' AS TEXT)",
        "'2026-99-99T99:99:99Z'", "'none'", "'NaN'", "randomblob(64)", "printf('%.*c', 100000, 'x')", "'{'", "'[]'",
        "9223372036854775807", "'surgeons'"};
    std::string sql = "PRAGMA foreign_keys = OFF; PRAGMA ignore_check_constraints = ON; ";
    switch (m.below(8)) {
      case 0: sql += "DROP TABLE " + table; break;
      case 1: sql += "ALTER TABLE " + table + " DROP COLUMN " + column; break;
      case 2: sql += "DELETE FROM " + table + " WHERE rowid % 2 = 0"; break;
      case 3: sql += "PRAGMA user_version = " + m.pick(std::vector<std::string>{"0", "1", "3", "99", "-1"}); break;
      default:
        sql += "UPDATE " + table + " SET " + column + " = " + m.pick(values) + " WHERE rowid IN (SELECT rowid FROM " +
               table + " LIMIT 1 OFFSET " + std::to_string(m.below(4)) + ")";
        break;
    }
    try {
      connection.execute_script(sql);
    } catch (const db::DatabaseError&) {
      // SQLite itself refused the change (e.g. dropping a column an index uses): the file is the seed's.
    }
  }
  return read_input_file(file.string(), "database", std::uintmax_t{1} << 30);
}

// A JSON kind: its seed files mutated by structure and then perhaps as text.
Kind json_kind(std::string name, std::vector<std::string> files, std::function<void(const fs::path&, const fs::path&)> use) {
  auto seeds = std::make_shared<std::vector<std::string>>();
  Kind kind;
  kind.name = std::move(name);
  kind.extension = ".json";
  kind.prepare = [seeds, files](const fs::path&) { *seeds = seed_texts(files); };
  kind.make_case = [seeds](Mutator& m) { return m.mutate_json_text(m.pick(*seeds)); };
  kind.use = std::move(use);
  return kind;
}

// Thread files: a simulate result (frames with contacts) and a bare point list holding a trefoil.
Kind result_kind() {
  auto seeds = std::make_shared<std::vector<std::string>>();
  Kind kind;
  kind.name = "result";
  kind.extension = ".json";
  kind.prepare = [seeds](const fs::path&) {
    engine::Scene scene = engine::load_scene(data_dir() + "/scenes/overhand-tighten.json");
    scene.duration = 0.05;
    scene.output_interval = 0.01;
    seeds->push_back(engine::to_json(engine::run_scene(scene), scene).dump());
    const json trefoil = read_json_file(data_dir() + "/cases/trefoil-pulled-into-its-jam.json");
    seeds->push_back(json{{"points", trefoil.at("shape").at("points")}}.dump());
  };
  kind.make_case = [seeds](Mutator& m) { return m.mutate_json_text(m.pick(*seeds)); };
  kind.use = use_result;
  return kind;
}

// A recording recorded for the run: half the cases its bytes damaged, half its content rewritten.
Kind recording_kind() {
  auto seed = std::make_shared<std::pair<std::string, hw::Recording>>();
  Kind kind;
  kind.name = "recording";
  kind.extension = ".lkrec";
  auto work_dir = std::make_shared<fs::path>();
  kind.prepare = [seed, work_dir](const fs::path& work) {
    *work_dir = work;
    prepare_recording(work);
    seed->first = read_input_file((work / "seed.lkrec").string(), "recording", hw::kMaxRecordingBytes);
    seed->second = hw::read_recording((work / "seed.lkrec").string());
  };
  kind.make_case = [seed, work_dir](Mutator& m) {
    if (m.chance(0.5)) {
      std::string bytes = seed->first;
      m.mutate_bytes(bytes);
      return bytes;
    }
    return rewrite_recording(seed->second, m, *work_dir);
  };
  kind.use = use_recording;
  return kind;
}

Kind database_kind() {
  auto seed = std::make_shared<std::string>();
  auto work_dir = std::make_shared<fs::path>();
  Kind kind;
  kind.name = "database";
  kind.extension = ".db";
  kind.prepare = [seed, work_dir](const fs::path& work) {
    *work_dir = work;
    prepare_database(work);
    *seed = read_input_file((work / "seed.db").string(), "database", std::uintmax_t{1} << 30);
  };
  kind.make_case = [seed, work_dir](Mutator& m) { return damage_database(*seed, m, *work_dir); };
  kind.use = use_database;
  return kind;
}

// The driver's own check: case i ends as outcome i mod 5, so a test can see each class counted.
Kind selftest_kind() {
  Kind kind;
  kind.name = "selftest";
  kind.extension = ".txt";
  kind.prepare = [](const fs::path&) {};
  auto counter = std::make_shared<int>(0);
  kind.make_case = [counter](Mutator&) { return std::to_string((*counter)++ % kOutcomes); };
  kind.use = [](const fs::path& file, const fs::path&) {
    switch (std::stoi(read_input_file(file.string()))) {
      case 0: throw InputError(file.string(), "", "refused");
      case 1: return;
      case 2: throw std::logic_error("a bug");
      case 3: raise(SIGSEGV); return;
      default: for (;;) pause();
    }
  };
  return kind;
}

std::vector<Kind> make_kinds() {
  std::vector<Kind> kinds;
  kinds.push_back(json_kind("scene",
                            bundled("scenes", {"catenary.json", "hanging-thread.json", "overhand-tighten.json",
                                               "instrument-tie.json", "needle-pass.json", "pulled-end.json"}),
                            use_scene));
  kinds.push_back(json_kind("trajectory",
                            bundled("trajectories", {"still.json", "circle.json", "tie-single-right.json",
                                                     "needle-handoff-expert-left.json"}),
                            use_trajectory));
  kinds.push_back(json_kind("curriculum", bundled("curricula", {"fls-knot-tying.json", "instrument-ties.json"}), use_curriculum));
  kinds.push_back(result_kind());
  kinds.push_back(recording_kind());
  kinds.push_back(database_kind());
  kinds.push_back(selftest_kind());
  return kinds;
}

// --- Running the cases ----------------------------------------------------------------------------

struct CaseResult {
  Outcome outcome = Outcome::kAccept;
  std::string message;
};

CaseResult run_case(const Kind& kind, const fs::path& case_file, const fs::path& work, double timeout_s) {
  int pipe_fds[2];
  if (pipe(pipe_fds) != 0) throw std::runtime_error("pipe failed");
  std::cout.flush();
  std::cerr.flush();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    close(pipe_fds[0]);
    const int null_fd = open("/dev/null", O_WRONLY);
    dup2(null_fd, 1);
    dup2(null_fd, 2);
    int code = kChildAccept;
    std::string message;
    try {
      kind.use(case_file, work);
    } catch (const WrongResult& e) {
      code = kChildInternal;
      message = std::string("accepted, but ") + e.what();
    } catch (const InputError& e) {
      code = kChildReject;
      message = e.what();
    } catch (const std::exception& e) {
      code = kChildInternal;
      message = e.what();
    }
    message = message.substr(0, 400);
    if (write(pipe_fds[1], message.data(), message.size()) < 0) code = kChildInternal;
    _exit(code);
  }
  close(pipe_fds[1]);
  fcntl(pipe_fds[0], F_SETFL, O_NONBLOCK);
  std::string message;
  auto drain = [&] {
    char buffer[512];
    ssize_t got;
    while ((got = read(pipe_fds[0], buffer, sizeof buffer)) > 0) message.append(buffer, static_cast<std::size_t>(got));
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  CaseResult result;
  for (;;) {
    drain();
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      close(pipe_fds[0]);
      return {Outcome::kHang, "still running after " + std::to_string(timeout_s) + " s"};
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  drain();
  close(pipe_fds[0]);
  result.message = message;
  if (WIFSIGNALED(status)) {
    result.outcome = Outcome::kCrash;
    result.message = std::string("signal ") + strsignal(WTERMSIG(status));
  } else if (WEXITSTATUS(status) == kChildReject) {
    result.outcome = Outcome::kReject;
  } else if (WEXITSTATUS(status) == kChildAccept) {
    result.outcome = Outcome::kAccept;
  } else {
    result.outcome = Outcome::kInternal;
  }
  return result;
}

struct Options {
  long cases = 300;
  std::uint64_t seed = 1;
  double timeout_s = 20;
  fs::path keep;
  bool verbose = false;
};

// Runs one kind; returns whether only clean rejects and accepts occurred.
bool run_kind(const Kind& kind, const Options& options) {
  const fs::path work = options.keep / (kind.name + "-work");
  fs::create_directories(work);
  const auto started = std::chrono::steady_clock::now();
  kind.prepare(work);
  Mutator mutator(options.seed ^ std::hash<std::string>{}(kind.name));
  std::array<long, kOutcomes> counts{};
  std::vector<std::string> reports;
  for (long i = 0; i < options.cases; ++i) {
    const std::string bytes = kind.make_case(mutator);
    const fs::path case_file = work / ("case" + kind.extension);
    write_file(case_file, bytes);
    const CaseResult result = run_case(kind, case_file, work, options.timeout_s);
    ++counts[static_cast<int>(result.outcome)];
    if (options.verbose) std::cout << "  case " << i << ": " << kOutcomeNames[static_cast<int>(result.outcome)] << ": " << result.message << "\n";
    if (result.outcome == Outcome::kReject || result.outcome == Outcome::kAccept) continue;
    const fs::path kept = options.keep / (kind.name + "-case-" + std::to_string(i) + kind.extension);
    write_file(kept, bytes);
    if (reports.size() < 20) {
      reports.push_back("  case " + std::to_string(i) + ": " + kOutcomeNames[static_cast<int>(result.outcome)] + ": " +
                        result.message + "\n    kept as " + kept.string());
    }
  }
  fs::remove_all(work);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  std::cout << "fuzz " << kind.name << ": " << options.cases << " cases (seed " << options.seed << ", " << std::fixed;
  std::cout.precision(1);
  std::cout << seconds << " s):";
  for (int o = 0; o < kOutcomes; ++o) std::cout << (o ? ", " : " ") << counts[o] << " " << kOutcomeNames[o];
  std::cout << "\n";
  for (const auto& r : reports) std::cout << r << "\n";
  return counts[2] == 0 && counts[3] == 0 && counts[4] == 0;
}

double parse_number(const std::string& text, const char* option, double lo, double hi) {
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (...) {
    used = 0;
  }
  if (used != text.size() || !(value >= lo && value <= hi)) {
    std::ostringstream range;
    range << lo << " to " << hi;
    throw InputError("command line", option, "expects a number from " + range.str() + ", got '" + text + "'");
  }
  return value;
}

int run(const Args& input) {
  Args args = input;
  Options options;
  const std::string cases = take_option(args, "--cases");
  const std::string seed = take_option(args, "--seed");
  const std::string timeout = take_option(args, "--timeout");
  const std::string keep = take_option(args, "--keep");
  options.verbose = take_flag(args, "--verbose");
  expect_positionals(args, 1, "one KIND");
  if (!cases.empty()) {
    const auto n = parse_whole_number(cases);
    if (!n || *n < 1 || *n > 1000000) {
      throw InputError("command line", "--cases", "expects a whole number from 1 to 1000000, got '" + cases + "'");
    }
    options.cases = static_cast<long>(*n);
  }
  options.seed = parse_seed_option(seed);
  if (!timeout.empty()) options.timeout_s = parse_number(timeout, "--timeout", 0.1, 600);
  const std::vector<Kind> kinds = make_kinds();
  std::vector<const Kind*> chosen;
  std::string names;
  for (const auto& k : kinds) {
    if (k.name != "selftest") names += (names.empty() ? "" : ", ") + k.name;
    if (k.name == args[0] || (args[0] == "all" && k.name != "selftest")) chosen.push_back(&k);
  }
  if (chosen.empty()) throw InputError("command line", "KIND", "'" + args[0] + "' is not one of " + names + ", all");
  if (keep.empty()) {
    std::string pattern = (fs::temp_directory_path() / "lapknot-fuzz-XXXXXX").string();
    if (!mkdtemp(pattern.data())) throw std::runtime_error("cannot make a directory under " + fs::temp_directory_path().string());
    options.keep = pattern;
  } else {
    options.keep = keep;
    fs::create_directories(options.keep);
  }
  bool clean = true;
  for (const Kind* k : chosen) clean = run_kind(*k, options) && clean;
  if (clean) {
    if (keep.empty()) fs::remove_all(options.keep);
    return kOk;
  }
  std::cout << "failing cases kept in " << options.keep.string() << "\n";
  return kFailed;
}

const Registrar registrar({"fuzz", "hostile variants of each input file kind, counted by outcome", kUsage, run});

}  // namespace
}  // namespace lapknot::cli::fuzz_command
