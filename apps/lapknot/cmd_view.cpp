// `lapknot view RESULT.json`: look at a simulate result. With --png, one frame is rendered
// offscreen to a PNG (no window; works on a headless machine through EGL); without it a window
// plays the frames with the replay controls. --bench measures offscreen frames per second.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>

#include "command.hpp"
#include "lapknot/assess/knot_io.hpp"
#include "lapknot/assess/knot_throws.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/viewer/offscreen.hpp"
#include "lapknot/viewer/scene_mesh.hpp"
#include "lapknot/viewer/window.hpp"

namespace lapknot::cli::view_command {
namespace {

const char* const kUsage =
    "usage: lapknot view RESULT.json [--frame N|last] [--png OUT.png] [--size WxH] [--camera top|side|scope]\n"
    "                    [--fit thread|knot] [--diameter M] [--bench N]\n"
    "  RESULT.json   a `lapknot simulate` result (or any {\"points\": ...} thread file)\n"
    "  --png OUT     render one frame offscreen to OUT (default frame: last) and exit\n"
    "  --frame N     the frame to show (0-based) or `last`; without --png the replay starts there\n"
    "  --size WxH    image or window size in pixels, 16..8192 each (default 1280x720)\n"
    "  --camera      top (default), side, or scope (laparoscope-like, 35 degrees off vertical);\n"
    "                a picture frames its frame's thread; a replay frames all frames (a still camera)\n"
    "  --fit knot    frame only where the thread touches itself (a close-up of the knot, tails cut\n"
    "                off, drawn at its true diameter); the whole thread when it touches nowhere.\n"
    "                Default: thread (drawn 2.5 times thicker so that it shows from afar)\n"
    "  --diameter M  thread diameter in metres for drawing (default 3e-4, 3-0 suture)\n"
    "  --bench N     render N frames offscreen at --size with two instruments and a pad added,\n"
    "                print frames per second, and exit\n"
    "Replay window: Space pause/play, Left/Right scrub, Up/Down speed x2 or /2, Home/End, Esc quits.\n"
    "See docs/viewer.md.";

struct Size {
  int width = 1280, height = 720;
};

Size parse_size(const std::string& text) {
  Size size;
  if (text.empty()) return size;
  const auto x = text.find('x');
  try {
    if (x == std::string::npos) throw std::invalid_argument("no x");
    std::size_t used_w = 0, used_h = 0;
    size.width = std::stoi(text.substr(0, x), &used_w);
    size.height = std::stoi(text.substr(x + 1), &used_h);
    if (used_w != x || used_h != text.size() - x - 1) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    throw InputError("command line", "--size", "must be WIDTHxHEIGHT, e.g. 1280x720 (got '" + text + "')");
  }
  if (size.width < 16 || size.width > 8192 || size.height < 16 || size.height > 8192)
    throw InputError("command line", "--size", "each side must be in 16..8192 pixels (got '" + text + "')");
  return size;
}

viewer::CameraView parse_camera(const std::string& text) {
  if (text.empty() || text == "top") return viewer::CameraView::Top;
  if (text == "side") return viewer::CameraView::Side;
  if (text == "scope") return viewer::CameraView::Laparoscope;
  throw InputError("command line", "--camera", "must be top, side or scope (got '" + text + "')");
}

double parse_positive(const std::string& text, const char* option, double fallback, double low, double high) {
  if (text.empty()) return fallback;
  try {
    std::size_t used = 0;
    const double value = std::stod(text, &used);
    if (used == text.size() && value >= low && value <= high) return value;
  } catch (const std::exception&) {
  }
  throw InputError("command line", option,
                   "must be a number in " + std::to_string(low) + ".." + std::to_string(high) + " (got '" + text + "')");
}

std::size_t parse_frame(const std::string& text, std::size_t count) {
  if (text.empty() || text == "last") return count - 1;
  try {
    std::size_t used = 0;
    const long value = std::stol(text, &used);
    if (used == text.size() && value >= 0 && std::size_t(value) < count) return std::size_t(value);
  } catch (const std::exception&) {
  }
  throw InputError("command line", "--frame",
                   "must be `last` or a frame number in 0.." + std::to_string(count - 1) + " (got '" + text + "')");
}

// Two instruments reaching the thread's middle from left and right trocars and a pad under it:
// the geometry a knot-tying exercise draws each frame, so --bench measures a full scene.
void add_exercise_props(engine::Snapshot& s, const Eigen::Vector3d& low, const Eigen::Vector3d& high) {
  const Eigen::Vector3d centre = (low + high) / 2, extent = (high - low).cwiseMax(Eigen::Vector3d::Constant(0.01));
  for (int k = 0; k < 2; ++k) {
    auto& tool = s.instruments[k];
    const double side = k == 0 ? -1 : 1;
    tool.present = true;
    tool.pivot = centre + Eigen::Vector3d(side * 0.1, -0.03, 0.12);
    tool.tip = centre + Eigen::Vector3d(side * 0.3 * extent.x(), 0, 0.2 * extent.z());
    tool.direction = (tool.tip - tool.pivot).normalized();
    tool.jaw_opening = 0.5;
    tool.force = Eigen::Vector3d(0, 0, 1.5 + k);
  }
  s.pad.present = true;
  s.pad.size = Eigen::Vector3d(1.2 * extent.x(), 1.2 * extent.y(), 0.01);
  s.pad.centre = Eigen::Vector3d(centre.x(), centre.y(), low.z() - 0.006);
  s.pad.marks = {centre + Eigen::Vector3d(-0.01, -0.005, 0), centre + Eigen::Vector3d(0.01, -0.005, 0)};
  s.pad.slit_start = centre + Eigen::Vector3d(-0.015, 0.008, 0);
  s.pad.slit_end = centre + Eigen::Vector3d(0.015, 0.008, 0);
}

int view(const Args& input) {
  Args args = input;
  if (wants_help(args)) {
    std::cout << kUsage << "\n";
    return kOk;
  }
  const std::string png = take_option(args, "--png"), frame_text = take_option(args, "--frame");
  const Size size = parse_size(take_option(args, "--size"));
  const viewer::CameraView camera_view = parse_camera(take_option(args, "--camera"));
  const double diameter = parse_positive(take_option(args, "--diameter"), "--diameter", 3e-4, 1e-5, 5e-3);
  const int bench_frames = int(parse_positive(take_option(args, "--bench"), "--bench", 0, 1, 1e6));
  const std::string fit = take_option(args, "--fit", "thread");
  if (fit != "thread" && fit != "knot")
    throw InputError("command line", "--fit", "must be thread or knot (got '" + fit + "')");
  expect_positionals(args, 1, "one RESULT.json file");

  const auto frames = assess::load_thread_frames(args[0]);
  const std::size_t first = parse_frame(frame_text, frames.size());
  std::vector<Eigen::Vector3d> all_points;
  for (const auto& f : frames) all_points.insert(all_points.end(), f.points.begin(), f.points.end());
  // A picture frames its own frame (a close-up of the final knot); a replay frames all of them so
  // the camera stays still.
  std::vector<Eigen::Vector3d> framed = png.empty() ? all_points : frames[first].points;
  if (fit == "knot") {
    // Within 4 diameters of a part at least 6 diameters away along the thread: crossings and
    // contacts of the knot, not a node's own neighbours.
    const auto& shape = frames[first].points;
    const double link = shape.size() > 1 ? std::max((shape[1] - shape[0]).norm(), 1e-6) : diameter;
    auto core = viewer::self_contact_points(shape, 4 * diameter, std::max(2, int(6 * diameter / link) + 1));
    if (!core.empty()) framed = std::move(core);
  }
  const viewer::CameraSpec camera = viewer::framing_camera(framed, camera_view);
  const std::string label = std::filesystem::path(args[0]).stem().string();
  // The HUD's knot line as it formed: the throw tracker's reading after each frame (the stable
  // knot type, then the throws once there are any). Not needed for a benchmark.
  std::vector<std::string> knot_lines(frames.size());
  if (bench_frames == 0) {
    assess::ThrowTracker tracker;
    for (std::size_t k = 0; k < frames.size(); ++k) {
      tracker.add_frame(frames[k].time, frames[k].points);
      knot_lines[k] = tracker.throws().empty() ? tracker.current().type : tracker.summary();
    }
  }
  auto snapshot_of = [&](std::size_t k) {
    engine::Snapshot s = viewer::snapshot_from_points(frames[k].points, diameter);
    s.t = s.elapsed = frames[k].time;
    s.exercise = label;
    s.knot_summary = knot_lines[k];
    return s;
  };

  try {
    if (bench_frames > 0) {
      Eigen::Vector3d low = all_points.front(), high = all_points.front();
      for (const auto& p : all_points) low = low.cwiseMin(p), high = high.cwiseMax(p);
      std::vector<engine::Snapshot> scene;
      for (std::size_t k = 0; k < frames.size(); ++k) {
        scene.push_back(snapshot_of(k));
        add_exercise_props(scene.back(), low, high);
      }
      viewer::OffscreenContext context;
      viewer::Image image;
      context.render(scene.front(), camera, size.width, size.height);  // warm-up: shaders, buffers
      const auto start = std::chrono::steady_clock::now();
      for (int k = 0; k < bench_frames; ++k)
        image = context.render(scene[std::size_t(k) % scene.size()], camera, size.width, size.height);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::cout << "view bench: " << bench_frames << " frames of " << size.width << "x" << size.height << " ("
                << context.renderer().last_mesh().vertices.size() << " vertices, backend " << context.backend()
                << ", read back each frame) in " << seconds << " s = " << bench_frames / seconds << " frames/s\n";
      return kOk;
    }
    if (!png.empty()) {
      viewer::RenderOptions options;
      // A close-up shows the thread at its true diameter: thickened, a tight knot would look
      // interpenetrated.
      if (fit == "knot") options.scene.thread_radius_scale = 1.0;
      viewer::render_png(snapshot_of(first), camera, size.width, size.height, png, options);
      std::cout << "frame " << first << " (t = " << frames[first].time << " s) -> " << png << "\n";
      return kOk;
    }
    std::vector<engine::Snapshot> replay;
    std::vector<double> times;
    for (std::size_t k = 0; k < frames.size(); ++k) {
      replay.push_back(snapshot_of(k));
      times.push_back(frames[k].time);
    }
    viewer::WindowSpec spec;
    spec.title = "lapknot view " + label;
    spec.width = size.width;
    spec.height = size.height;
    viewer::ViewerWindow window(spec);
    viewer::ReplayControls controls(times);
    controls.seek(times[first]);
    viewer::run_replay_view(replay, window, camera, controls);
    return kOk;
  } catch (const viewer::DisplayUnavailable& e) {
    std::cerr << "lapknot view: " << e.what() << "\n";
    return kFailed;
  }
}

const Registrar registrar({"view", "look at a simulate result: a replay window, or a PNG of one frame", kUsage, view});

}  // namespace
}  // namespace lapknot::cli::view_command
