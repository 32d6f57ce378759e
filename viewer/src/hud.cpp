#include "lapknot/viewer/hud.hpp"

#include <algorithm>
#include <cstdio>
#include <string>
#include <string_view>

namespace lapknot::viewer {
namespace {

constexpr std::array<float, 4> kWhite{1, 1, 1, 1}, kAmber{1.0f, 0.75f, 0.1f, 1}, kRed{1.0f, 0.2f, 0.15f, 1},
    kGreen{0.3f, 0.9f, 0.35f, 1}, kPanel{0, 0, 0, 0.55f};

void force_bar(std::vector<OverlayQuad>& quads, const char* label, double force_N, float x, float y, float w,
               float h, int scale) {
  char text[48];
  std::snprintf(text, sizeof text, "%s %.1f N", label, force_N);
  append_rectangle(quads, x - 4, y - 4, x + w + 4, y + h + float(kCellHeight * scale) + 10, kPanel);
  append_text(quads, text, x, y, scale, kWhite);
  const float bar_y = y + float(kCellHeight * scale) + 4;
  append_rectangle(quads, x, bar_y, x + w, bar_y + h, {0.25f, 0.25f, 0.25f, 0.9f});
  const double fraction = std::clamp(force_N / kForceBarFullScale, 0.0, 1.0);
  const auto colour = force_N > kForceBarDanger ? kRed : force_N > kForceBarWarning ? kAmber : kGreen;
  if (fraction > 0) append_rectangle(quads, x, bar_y, x + w * float(fraction), bar_y + h, colour);
}

}  // namespace

void layout_hud(const engine::Snapshot& snapshot, int width, int height, std::vector<OverlayQuad>& quads) {
  quads.clear();
  // Text scale grows with the window so the display stays legible at 1080p and readable at 640x480.
  const int scale = std::max(1, std::min(width, height) / 360);
  const float margin = 8.0f * scale, line = float(kCellHeight * scale) + 4.0f * scale;
  float y = margin;
  if (!snapshot.exercise.empty()) {
    append_text(quads, snapshot.exercise, margin, y, scale + 1, kWhite);
    y += line + float(kCellHeight);
  }
  char elapsed[32];
  std::snprintf(elapsed, sizeof elapsed, "t %.1f s", snapshot.elapsed);
  append_text(quads, elapsed, margin, y, scale, kWhite);
  if (!snapshot.knot_summary.empty()) {
    // Two pieces rather than one concatenated string: nothing is allocated per frame.
    constexpr std::string_view kKnotLabel = "knot: ";
    const float x = float(width) - margin - text_width(kKnotLabel, scale) - text_width(snapshot.knot_summary, scale);
    append_text(quads, snapshot.knot_summary, append_text(quads, kKnotLabel, x, margin, scale, kWhite), margin, scale,
                kWhite);
  }
  if (!snapshot.message.empty()) {
    const float w = text_width(snapshot.message, scale + 1);
    append_text(quads, snapshot.message, (float(width) - w) / 2, margin + 2 * line, scale + 1, kAmber);
  }
  const float bar_w = float(width) * 0.25f, bar_h = 6.0f * scale;
  const float bar_y = float(height) - margin - bar_h - float(kCellHeight * scale) - 10;
  const char* labels[2] = {"L", "R"};
  for (int k = 0; k < 2; ++k) {
    const auto& tool = snapshot.instruments[k];
    if (!tool.present) continue;
    const float x = k == 0 ? margin + 4 : float(width) - margin - 4 - bar_w;
    force_bar(quads, labels[k], tool.force.norm(), x, bar_y, bar_w, bar_h, scale);
  }
}

}  // namespace lapknot::viewer
