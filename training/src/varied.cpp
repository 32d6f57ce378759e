#include "lapknot/training/varied.hpp"

#include <algorithm>
#include <filesystem>

#include "lapknot/engine/json_reader.hpp"
#include "lapknot/hw/scripted.hpp"
#include "lapknot/training/session.hpp"

namespace lapknot::training {

std::vector<ExpertRun> load_experts(const std::string& path) {
  const nlohmann::json doc = engine::Reader::parse_file(path);
  const engine::Reader top(doc, path);
  top.expect_object({"schema_version", "description", "experts"});
  if (top.at("schema_version").integer_in(1, 1) != 1) top.fail("unsupported schema_version");
  const std::filesystem::path folder = std::filesystem::path(path).parent_path();
  const auto resolve = [&](const engine::Reader& r) {
    std::filesystem::path file = r.string();
    if (file.empty()) r.fail("must name a file");
    return (file.is_relative() ? folder / file : file).string();
  };
  const engine::Reader list = top.at("experts");
  std::vector<ExpertRun> experts;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const engine::Reader e = list.at(k);
    e.expect_object({"exercise", "scene", "left", "right", "knot", "duration"});
    ExpertRun run;
    run.exercise = e.at("exercise").string();
    if (run.exercise.empty()) e.at("exercise").fail("must be an exercise id");
    for (const ExpertRun& before : experts) {
      if (before.exercise == run.exercise) e.at("exercise").fail("'" + run.exercise + "' is listed twice");
    }
    run.scene_path = resolve(e.at("scene"));
    run.trajectory_paths = {resolve(e.at("left")), resolve(e.at("right"))};
    if (!e.at("knot").value().is_null()) {
      std::string refusal;
      run.knot = find_knot_type(e.at("knot").string(), kNamedKnots, &refusal);
      if (!run.knot) e.at("knot").fail(refusal);
    }
    run.duration_s = e.at("duration").number_in(0, 3600, true);
    experts.push_back(std::move(run));
  }
  return experts;
}

double varied_duration(const ExpertRun& expert, const hw::HandVariation& person) {
  return expert.duration_s / person.tempo + person.delay_s + person.pause_s;
}

VariedRun run_varied(const ExpertRun& expert, std::uint64_t seed, const hw::VariationRanges& ranges, bool coupled) {
  std::array<hw::ScriptedTrajectory, 2> scripts = {hw::load_trajectory(expert.trajectory_paths[0]),
                                                   hw::load_trajectory(expert.trajectory_paths[1])};
  hw::VariationRanges person_ranges = ranges;
  person_ranges.script_duration_s = std::max(scripts[0].end_time_s(), scripts[1].end_time_s());
  VariedRun run;
  run.seed = seed;
  std::array<std::unique_ptr<hw::VariedDevice>, 2> devices;
  SessionSpec spec;
  spec.scene_path = expert.scene_path;
  for (int i = 0; i < 2; ++i) {
    run.hands[i] = hw::draw_variation(seed, person_ranges, i);
    devices[i] = std::make_unique<hw::VariedDevice>(std::make_unique<hw::ScriptedDevice>(std::move(scripts[i])), run.hands[i]);
    devices[i]->open();
    spec.device_objects[i] = devices[i].get();
  }
  spec.max_duration = varied_duration(expert, run.hands[0]);
  spec.loop.couple_instruments = coupled;
  const SessionResult session = run_session(spec);
  run.physics_faults = session.stats.physics_faults;
  run.breakage = std::any_of(session.events.begin(), session.events.end(),
                             [](const engine::LoopEvent& e) { return e.kind == hw::EventKind::breakage; });
  run.stopped_because = session.stats.stopped_because;
  run.knot_type = session.knot.final.type;
  run.knot_tied = expert.knot && run.knot_type == *expert.knot;
  run.wall_s = session.stats.wall_seconds;
  for (auto& device : devices) device->close();
  return run;
}

}  // namespace lapknot::training
