#pragma once
// What the heads-up display shows and where, in the trainee's words (GL-free, so the layout is
// testable):
//   top left      the exercise, the current step ("throw 2 of 3: wrap the other way"), the time
//                 against the target ("1:12 / target 1:52", red once past it)
//   top right     the throws so far ("throws: double (right), single (left)")
//   top centre    the last event message (slip, breakage, avulsion...) in amber
//   bottom        one force bar per present instrument (left instrument left, right right) with
//                 the limit marked (Snapshot::force_limit: the exercise's, else the thread's
//                 breaking load); the bar turns amber above kForceBarWarning and red above
//                 kForceBarDanger or the limit.
//   bottom centre the hint (Snapshot::hint: "Esc or Enter: end the attempt"), between the bars
//   centre        at the end (Snapshot::finished): the score out of 100, passed or not, and the
//                 rubric's reasons, one per line.
// Every line is fitted into the window: drawn smaller, then cut with "..", never off-screen.
#include <array>
#include <string>
#include <vector>

#include "lapknot/engine/snapshot.hpp"
#include "lapknot/viewer/font.hpp"

namespace lapknot::viewer {

// Display thresholds in newtons, chosen for legibility (gentle handling stays in the green); they are
// not the rubric's limits, which the assessment applies separately.
inline constexpr double kForceBarFullScale = 10.0;
inline constexpr double kForceBarWarning = 3.0;
inline constexpr double kForceBarDanger = 5.0;
inline constexpr int kMaxReasonLines = 6;

enum class HudRole { Exercise, Step, Time, Throws, Message, ForceLabel, Score, Reason, Hint };

struct HudText {
  HudRole role = HudRole::Exercise;
  std::string text;  // as drawn (possibly cut to fit)
  float x = 0, y = 0, width = 0, height = 0;  // pixels, origin top-left
  int scale = 1;
  std::array<float, 4> rgba{1, 1, 1, 1};
};

struct HudBar {
  bool present = false;
  float x = 0, y = 0, width = 0, height = 0;  // the track
  float label_y = 0;                          // top of its label above the track
  double full_scale = kForceBarFullScale;     // N at the track's right end
  double force = 0;                           // N
  float fill_x1 = 0;                          // the fill's right edge
  bool has_limit = false;
  float limit_x = 0;                          // the limit mark's centre
  std::array<float, 4> fill_rgba{};
};

struct HudLayout {
  std::vector<HudText> texts;  // reused: their strings keep their capacity
  std::size_t text_count = 0;
  std::array<HudBar, 2> bars;
  bool panel = false;  // the end-of-attempt panel behind the score
  float panel_x0 = 0, panel_y0 = 0, panel_x1 = 0, panel_y1 = 0;
  const HudText* find(HudRole role, std::size_t nth = 0) const;
};

// "1:12"; hours as "1:02:03".
std::string format_clock(double seconds);
int hud_text_scale(int width, int height);

// Lays out the display for a viewport of width x height pixels.
void layout_hud(const engine::Snapshot& snapshot, int width, int height, HudLayout& layout);
// The layout as quads (clears `quads`).
void hud_quads(const HudLayout& layout, std::vector<OverlayQuad>& quads);
// Both at once (layout kept in `layout`).
void layout_hud(const engine::Snapshot& snapshot, int width, int height, HudLayout& layout,
                std::vector<OverlayQuad>& quads);
void layout_hud(const engine::Snapshot& snapshot, int width, int height, std::vector<OverlayQuad>& quads);

}  // namespace lapknot::viewer
