// Reading thread files and writing the classification JSON.
#include "lapknot/topology/knot_io.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "lapknot/topology/knot_samples.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/common/input_file.hpp"

namespace lapknot::topology {
namespace {

std::string field_of(const std::string& text) {
  try {
    parse_thread_frames(text, "thread.json");
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), "thread.json");
    return e.field();
  }
  return "no error";
}

TEST(KnotIo, ReadsBarePointsAndResultFiles) {
  const auto frames = parse_thread_frames(R"({"points": [[0, 0, 0], [1, 2, 3]]})", "x");
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].points[1], Eigen::Vector3d(1, 2, 3));
  const auto result = parse_thread_frames(
      R"({"frames": [{"t": 0.5, "points": [[0,0,0],[1,0,0]], "twist": [0, 0], "forces": {}},
                     {"points": [[0,0,0],[0,1,0]]}], "stats": {"steps": 2}})",
      "x");
  ASSERT_EQ(result.size(), 2u);
  EXPECT_DOUBLE_EQ(result[0].time, 0.5);
  EXPECT_DOUBLE_EQ(result[1].time, 1.0);  // no "t": the frame index
}

TEST(KnotIo, NamesTheBadField) {
  EXPECT_EQ(field_of("not json"), "line 1, column 2");
  EXPECT_EQ(field_of("[1, 2]"), "");
  EXPECT_EQ(field_of(R"({"stats": {}})"), "points");
  EXPECT_EQ(field_of(R"({"points": [[0,0,0]]})"), "points");
  EXPECT_EQ(field_of(R"({"points": [[0,0,0],[0,0,0]]})"), "points");
  EXPECT_EQ(field_of(R"({"points": [[0,0,0],[1,"a",0]]})"), "points[1][1]");
  EXPECT_EQ(field_of(R"({"points": [[0,0,0],[1,0]]})"), "points[1]");
  EXPECT_EQ(field_of(R"({"points": {"x": 1}})"), "points");
  EXPECT_EQ(field_of(R"({"frames": []})"), "frames");
  EXPECT_EQ(field_of(R"({"frames": [{"t": 0}]})"), "frames[0].points");
  EXPECT_EQ(field_of(R"({"frames": [{"t": "soon", "points": [[0,0,0],[1,0,0]]}]})"), "frames[0].t");
  EXPECT_EQ(field_of(R"({"frames": [{"points": [[0,0,0],[1,0,0]]}, 3]})"), "frames[1]");
  EXPECT_THROW(load_thread_frames("/nonexistent/thread.json"), InputError);
}

// Issue 28.5: a number no double holds is bad input naming its field, not an internal error.
TEST(KnotIo, OutOfRangeNumbersAreBadInputNamingTheField) {
  EXPECT_EQ(field_of(R"({"points": [[0,0,0],[1,1e999,0]]})"), "points[1][1]");
  EXPECT_EQ(field_of(R"({"frames": [{"points": [[0,0,0],[1,0,0]]}, {"t": -1e999, "points": []}]})"), "frames[1].t");
  // A coordinate a double holds but no thread has (the fuzzer's -9223372036854775807 m made the
  // projection's crossings inconsistent and the Jones polynomial's exponent check fail).
  EXPECT_EQ(field_of(R"({"points": [[0,0,0],[1,0,-9223372036854775807]]})"), "points[1][2]");
  EXPECT_EQ(field_of(R"({"points": [[0,0,0],[10.5,0,0]]})"), "points[1][0]");
  EXPECT_NO_THROW(parse_thread_frames(R"({"points": [[-10,0,0],[10,0,0]]})", "thread.json"));
}

// Issue 28.12: a directory given as the file says so (it said "unexpected end of input").
TEST(KnotIo, ADirectoryIsNamedAsOne) {
  try {
    load_thread_frames("/tmp");
    ADD_FAILURE() << "read a directory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/tmp: is a directory"), std::string::npos) << e.what();
  }
}

// Issue 28.10: every JSON reader read /dev/zero until memory ran out, and a file's size and frame
// count were unbounded. A file over 64 MiB is refused before it is read; so are too many frames.
TEST(KnotIo, RefusesFilesAndFrameCountsPastTheLimits) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("lapknot-big-" + std::to_string(::getpid()) + ".json")).string();
  std::ofstream(path) << "{}";
  std::filesystem::resize_file(path, kMaxInputFileBytes + 1);  // sparse: costs no disk
  try {
    load_thread_frames(path);
    ADD_FAILURE() << "read a file over the size limit";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), path);
    EXPECT_NE(std::string(e.what()).find("may have at most 67108864 bytes (64 MiB)"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
  try {
    load_thread_frames("/dev/zero");
    ADD_FAILURE() << "read /dev/zero";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is not a regular file"), std::string::npos) << e.what();
  }
  // The count is refused before any frame is read, so the frames can be the cheapest JSON values
  // (whole frames made this test take 100 s under ASan).
  std::string frames = R"({"frames": [0)";
  frames.reserve(2 * kMaxThreadFrames + 20);
  for (std::size_t i = 1; i <= kMaxThreadFrames; ++i) frames += ",0";
  frames += "]}";
  try {
    parse_thread_frames(frames, "thread.json");
    ADD_FAILURE() << "read more frames than the limit";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "frames");
    EXPECT_NE(std::string(e.what()).find("has 100001 frames; allowed 1 to 100000"), std::string::npos) << e.what();
  }
}

TEST(KnotIo, ClassificationJsonCarriesTheRequiredFields) {
  const auto square = tied_along_line({torus_knot(2, 3, 60), mirror_image(torus_knot(2, 3, 60))});
  const nlohmann::json out = nlohmann::json::parse(knot_classification_json({{0.0, square}}));
  EXPECT_EQ(out["type"], "square");
  EXPECT_EQ(out["factors"], nlohmann::json({"3_1", "3_1*"}));
  EXPECT_EQ(out["chirality"], nlohmann::json({"right", "left"}));
  EXPECT_EQ(out["crossings"], 6);
  EXPECT_EQ(out["writhe"], 0);
  EXPECT_EQ(out["determinant"], 9);
  // Jones of the square knot: V(3_1) V(3_1*) = (t + t^3 - t^4)(t^-1 + t^-3 - t^-4).
  EXPECT_EQ(out["jones"], "-t^-3 + t^-2 - t^-1 + 3 - t + t^2 - t^3");
  EXPECT_EQ(out["jones_coefficients"]["min_exponent"], -3);
  EXPECT_FALSE(out.contains("throws"));

  // Several frames: the last is classified, and the throws are listed.
  const auto one = tied_along_line({torus_knot(2, 3, 60)});
  std::vector<ThreadFrame> frames;
  for (int k = 0; k < 4; ++k) frames.push_back({0.01 * k, one});
  for (int k = 4; k < 8; ++k) frames.push_back({0.01 * k, square});
  const nlohmann::json attempt = nlohmann::json::parse(knot_classification_json(frames));
  EXPECT_EQ(attempt["type"], "square");
  EXPECT_EQ(attempt["frames"], 8);
  ASSERT_EQ(attempt["throws"].size(), 2u);
  EXPECT_EQ(attempt["throws"][1]["sense"], "left");
  EXPECT_EQ(attempt["throws"][1]["alternates"], true);
}

}  // namespace
}  // namespace lapknot::topology
