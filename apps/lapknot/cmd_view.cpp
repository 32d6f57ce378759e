// `lapknot view RESULT.json|RECORDING`: look at a simulate or run result, or at a recorded
// attempt replayed bit for bit (the whole scene: thread, needle, instruments, pad). With --png,
// one frame is rendered offscreen to a PNG (no window; works on a headless machine through EGL);
// without it a window plays the frames with the replay controls. --bench measures offscreen
// frames per second.
#include <algorithm>
#include <cctype>
#include <optional>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "command.hpp"
#include "pictures.hpp"
#include "training_cli.hpp"
#include "lapknot/topology/knot_io.hpp"
#include "lapknot/topology/knot_throws.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/viewer/offscreen.hpp"
#include "lapknot/viewer/scene_mesh.hpp"
#include "lapknot/viewer/scope.hpp"
#include "lapknot/viewer/window.hpp"

namespace lapknot::cli::view_command {
namespace {

const char* const kUsage =
    "usage: lapknot view RESULT.json|RECORDING [--frame N|last] [--png OUT.png] [--size WxH]\n"
    "                    [--camera scope|top|side] [--fit thread|knot] [--scene SCENE.json]\n"
    "                    [--exercise ID [--curriculum FILE]] [--diameter M] [--bench N]\n"
    "  RESULT.json   a `lapknot simulate` or `lapknot run --out` result (or any {\"points\": ...} thread file)\n"
    "  RECORDING     a `lapknot run --record` / `train` recording: replayed, every frame the whole scene\n"
    "  --png OUT     render one frame offscreen to OUT (default frame: last) and exit\n"
    "  --frame N     the frame to show (0-based) or `last`; without --png the replay starts there\n"
    "  --size WxH    image or window size in pixels, 16..8192 each (default 1280x720)\n"
    "  --camera      scope (default: the trainee's 30-degree laparoscope from the camera port behind\n"
    "                the instrument ports; in a window drag to orbit, wheel to insert, R/F to turn\n"
    "                the angled view), top or side (framing the frame's thread; a replay frames all)\n"
    "  --fit knot    the instructor's close-up: frame only where the thread touches itself (the\n"
    "                knot, tails cut off), drawn at its true diameter, without instruments.\n"
    "                Default: thread (drawn 2.5 times thicker so that it shows from afar)\n"
    "  --scene S     for a RESULT.json: draw S's pad and instruments (at their start pose);\n"
    "                default: the exercise's scene\n"
    "  --exercise ID the heads-up display in the trainee's words: the exercise's title, the step,\n"
    "                the time against its target, the force limit; for a RECORDING also the score\n"
    "                and its reasons on the last frame (curriculum: --curriculum, default FLS)\n"
    "  --diameter M  thread diameter in metres for drawing a RESULT.json without a scene (default 3e-4, 3-0)\n"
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
  if (text.empty() || text == "scope") return viewer::CameraView::Laparoscope;
  if (text == "top") return viewer::CameraView::Top;
  if (text == "side") return viewer::CameraView::Side;
  if (text == "scope") return viewer::CameraView::Laparoscope;
  throw InputError("command line", "--camera", "must be scope, top or side (got '" + text + "')");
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

// A recording is binary; a RESULT.json or thread file starts with '{' or '['.
bool is_recording(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw InputError(path, "", "cannot read the file");
  char c = 0;
  while (file.get(c) && std::isspace(static_cast<unsigned char>(c))) {
  }
  return file && c != '{' && c != '[';
}

// The frames of a RESULT.json as snapshots: the thread, the scene's props when a scene is known,
// the HUD's lines from the exercise and the throw tracker's reading up to each frame.
std::vector<engine::Snapshot> result_snapshots(const std::string& path, const std::string& scene_path,
                                               const curriculum::Exercise* exercise, double diameter, bool track) {
  const auto frames = topology::load_thread_frames(path);
  std::optional<engine::Scene> scene;
  const std::string scene_file = scene_path.empty() && exercise ? exercise->scene_path.string() : scene_path;
  if (!scene_file.empty()) scene = engine::load_scene(scene_file);
  TraineeHud hud = trainee_hud(exercise, scene ? &*scene : nullptr);
  if (hud.exercise.empty()) hud.exercise = std::filesystem::path(path).stem().string();
  topology::ThrowTracker tracker;
  std::vector<engine::Snapshot> out;
  for (const auto& f : frames) {
    engine::Snapshot s = viewer::snapshot_from_points(f.points, diameter);
    if (scene) add_scene_props(s, *scene);
    s.t = s.elapsed = f.time;
    if (track) tracker.add_frame(f.time, f.points);
    apply_trainee_hud(s, hud, tracker.throws().size());
    // The throws so far; before any, the tracker's stable knot type (a simulate result of a
    // pre-tied knot).
    if (track) s.knot_summary = tracker.throws().empty() ? std::string(to_string(tracker.current().type)) : tracker.summary();
    out.push_back(std::move(s));
  }
  return out;
}

// The command line's options (the exercise points into `course`, so the options are not moved).
struct ViewOptions {
  std::string png, frame_text;
  Size size;
  viewer::CameraView camera_view = viewer::CameraView::Laparoscope;
  double diameter = 3e-4;
  int bench_frames = 0;
  std::string fit, scene_path;
  std::optional<curriculum::Curriculum> course;
  const curriculum::Exercise* exercise = nullptr;
};

void take_view_options(Args& args, ViewOptions& o) {
  o.png = take_option(args, "--png");
  o.frame_text = take_option(args, "--frame");
  o.size = parse_size(take_option(args, "--size"));
  o.camera_view = parse_camera(take_option(args, "--camera"));
  o.diameter = parse_positive(take_option(args, "--diameter"), "--diameter", 3e-4, 1e-5, 5e-3);
  o.bench_frames = int(parse_positive(take_option(args, "--bench"), "--bench", 0, 1, 1e6));
  o.fit = take_option(args, "--fit", "thread");
  if (o.fit != "thread" && o.fit != "knot")
    throw InputError("command line", "--fit", "must be thread or knot (got '" + o.fit + "')");
  o.scene_path = take_option(args, "--scene");
  const std::string exercise_id = take_option(args, "--exercise");
  if (!exercise_id.empty()) {
    o.course = load_curriculum_option(args);
    o.exercise = &exercise_option(*o.course, exercise_id);
  } else if (!take_option(args, "--curriculum").empty()) {
    throw InputError("command line", "--curriculum", "goes with --exercise ID");
  }
}

// The frames to show: a recording replayed (in its own scene), or a RESULT.json's.
std::vector<engine::Snapshot> view_snapshots(const std::string& path, const ViewOptions& o) {
  if (!is_recording(path)) return result_snapshots(path, o.scene_path, o.exercise, o.diameter, o.bench_frames == 0);
  if (!o.scene_path.empty())
    throw InputError("command line", "--scene", "goes with a RESULT.json; a recording replays in its own scene");
  std::vector<engine::Snapshot> snapshots = replay_attempt(path, o.exercise).frames;
  if (snapshots.empty()) throw InputError(path, "", "the recording replays to no frames");
  return snapshots;
}

// Top and side frame the thread: a picture its own frame's, a replay all frames' (a still camera).
viewer::CameraSpec view_camera(const std::vector<engine::Snapshot>& snapshots, std::size_t first, const ViewOptions& o,
                               bool scope, bool close_up, const KnotPicture& knot_shot) {
  std::vector<Eigen::Vector3d> framed = o.png.empty() ? std::vector<Eigen::Vector3d>{} : snapshots[first].thread;
  if (o.png.empty())
    for (const auto& s : snapshots) framed.insert(framed.end(), s.thread.begin(), s.thread.end());
  return scope      ? viewer::scope_camera(viewer::default_scope(snapshots[first]))
         : close_up ? viewer::framing_camera(knot_shot.focus, o.camera_view)
                    : viewer::framing_camera(framed, o.camera_view);
}

// --bench N: offscreen frames per second, with instruments and a pad added where a frame has none.
int bench(const std::vector<engine::Snapshot>& snapshots, const viewer::CameraSpec& camera, const Size& size, int bench_frames) {
  std::vector<engine::Snapshot> scene = snapshots;
  Eigen::Vector3d low = scene.front().thread.front(), high = low;
  for (const auto& s : scene)
    for (const auto& p : s.thread) low = low.cwiseMin(p), high = high.cwiseMax(p);
  for (auto& s : scene)
    if (!s.pad.present) add_exercise_props(s, low, high);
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

// The replay window, from frame `first`: the scope's own controls, or a still camera.
int play(const std::vector<engine::Snapshot>& snapshots, std::size_t first, const viewer::CameraSpec& camera, bool scope,
         const Size& size, const std::string& label) {
  std::vector<double> times;
  for (const auto& s : snapshots) times.push_back(s.t);
  viewer::WindowSpec spec;
  spec.title = "lapknot view " + label;
  spec.width = size.width;
  spec.height = size.height;
  viewer::ViewerWindow window(spec);
  viewer::ReplayControls controls(times);
  controls.seek(times[first]);
  if (scope) {
    viewer::ScopeControls scope_controls(viewer::default_scope(snapshots[first]));
    viewer::run_replay_view(snapshots, window, scope_controls, controls);
  } else {
    viewer::run_replay_view(snapshots, window, camera, controls);
  }
  return kOk;
}

int view(const Args& input) {
  Args args = input;
  if (wants_help(args)) {
    std::cout << kUsage << "\n";
    return kOk;
  }
  ViewOptions o;
  take_view_options(args, o);
  expect_positionals(args, 1, "one RESULT.json or RECORDING file");
  const std::vector<engine::Snapshot> snapshots = view_snapshots(args[0], o);
  const std::size_t first = parse_frame(o.frame_text, snapshots.size());
  const bool close_up = o.fit == "knot";
  // The instructor's close-up: the thread (true size) and the pad, framed on the knot.
  const KnotPicture knot_shot = knot_picture(snapshots[first]);
  const bool scope = o.camera_view == viewer::CameraView::Laparoscope && !close_up;
  const viewer::CameraSpec camera = view_camera(snapshots, first, o, scope, close_up, knot_shot);
  const std::string label = std::filesystem::path(args[0]).stem().string();
  try {
    if (o.bench_frames > 0) return bench(snapshots, camera, o.size, o.bench_frames);
    if (!o.png.empty()) {
      if (close_up)
        viewer::render_png(knot_shot.snapshot, camera, o.size.width, o.size.height, o.png, knot_shot.options);
      else
        viewer::render_png(snapshots[first], camera, o.size.width, o.size.height, o.png);
      std::cout << "frame " << first << " (t = " << snapshots[first].t << " s) -> " << o.png << "\n";
      return kOk;
    }
    return play(snapshots, first, camera, scope, o.size, label);
  } catch (const viewer::DisplayUnavailable& e) {
    std::cerr << "lapknot view: " << e.what() << "\n";
    return kFailed;
  }
}

const Registrar registrar({"view", "look at a simulate result: a replay window, or a PNG of one frame", kUsage, view});

}  // namespace
}  // namespace lapknot::cli::view_command
