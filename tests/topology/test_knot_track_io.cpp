// `lapknot knot track` on a RESULT.json: frames with their contact pairs through the tracker, the
// throw events printed; bad contact pairs named by frame and index.
#include "lapknot/topology/knot_track_io.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "knot_motion_support.hpp"
#include "knot_test_support.hpp"
#include "lapknot/common/error.hpp"

namespace lapknot::topology {
namespace {

using namespace testing;
using nlohmann::json;

json frame_json(double t, const Thread& points, const std::vector<std::pair<int, int>>& contacts) {
  json p = json::array(), c = json::array();
  for (const auto& x : points) p.push_back({x.x(), x.y(), x.z()});
  for (const auto& [a, b] : contacts) c.push_back({a, b});
  return {{"t", t}, {"points", p}, {"contacts", c}};
}

TEST(KnotTrackIo, ResultFramesGiveTheThrowEventsWithTheirGaussCodes) {
  const Thread knot = with_noise(suture({right_trefoil()}, 24), 41);
  json frames = json::array();
  double t = 0;
  for (const Thread& s : morphing(with_noise(straightened(knot), 42), knot, 100)) frames.push_back(frame_json(t += 0.005, s, {}));
  const auto touching = contacts_within(knot, 1e9);
  for (int k = 0; k < 10; ++k) frames.push_back(frame_json(t += 0.005, knot, touching));
  const auto parsed = parse_thread_frames(json{{"frames", frames}}.dump(), "result.json");
  ASSERT_EQ(parsed.back().contacts.size(), touching.size());
  const json out = json::parse(knot_track_json(parsed, "result.json"));
  EXPECT_EQ(out["frames"], parsed.size());
  ASSERT_EQ(out["events"].size(), 2u) << out.dump(1);
  EXPECT_EQ(out["events"][0]["event"], "formed");
  EXPECT_EQ(out["events"][0]["throw"]["sense"], "right");
  EXPECT_EQ(out["events"][1]["event"], "laid-down");
  EXPECT_EQ(out["events"][1]["knot"], "overhand");
  EXPECT_FALSE(out["events"][1]["tight_crossings"].empty());
  EXPECT_EQ(out["final"]["knot"], "overhand");
  const std::string gauss = out["final"]["gauss"];
  EXPECT_EQ(2 * out["final"]["crossings"].get<int>(), static_cast<int>(std::count(gauss.begin(), gauss.end(), ' ')) + 1);
}

TEST(KnotTrackIo, BadContactPairsAndFramesAreNamed) {
  const Thread line = straightened(suture({right_trefoil()}));
  auto message = [&](const json& frames) {
    try {
      knot_track_json(parse_thread_frames(json{{"frames", frames}}.dump(), "r.json"), "r.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  json bad = json::array({frame_json(0, line, {{3, 500}})});
  EXPECT_NE(message(bad).find("frames[0].contacts[0]: link indices must lie in 0..118"), std::string::npos) << message(bad);
  Thread repeated = line;
  repeated[5] = repeated[4];
  json twice = json::array({frame_json(0, line, {}), frame_json(0.01, repeated, {})});
  EXPECT_NE(message(twice).find("r.json: frames[1].points[5]"), std::string::npos) << message(twice);
}

}  // namespace
}  // namespace lapknot::topology
