#include "lapknot/viewer/hud.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>

namespace lapknot::viewer {
namespace {

constexpr std::array<float, 4> kWhite{1, 1, 1, 1}, kAmber{1.0f, 0.75f, 0.1f, 1}, kRed{1.0f, 0.2f, 0.15f, 1},
    kGreen{0.3f, 0.9f, 0.35f, 1}, kPanel{0, 0, 0, 0.55f}, kStep{1.0f, 0.95f, 0.6f, 1}, kTrack{0.25f, 0.25f, 0.25f, 0.9f},
    kLimit{1, 1, 1, 1};

float text_height(int scale) { return float(kCellHeight * scale); }

// Adds a line of text, at most max_width wide: at `scale`, else smaller, else cut with "..".
// align: 0 left at x, 1 right-aligned ending at x, 2 centred on x.
HudText& add_text(HudLayout& layout, HudRole role, std::string_view text, float x, float y, int scale, float max_width,
                  std::array<float, 4> rgba, int align = 0) {
  if (layout.text_count == layout.texts.size()) layout.texts.emplace_back();
  HudText& line = layout.texts[layout.text_count++];
  line.role = role;
  line.rgba = rgba;
  while (scale > 1 && text_width(text, scale) > max_width) --scale;
  line.text.assign(text);
  if (text_width(line.text, scale) > max_width) {
    const auto fits = std::size_t(std::max(0.0f, max_width / float(kCellWidth * scale)));
    line.text.resize(fits > 2 ? fits - 2 : 0);
    line.text += "..";
  }
  line.scale = scale;
  line.width = text_width(line.text, scale);
  line.height = text_height(scale);
  line.x = align == 1 ? x - line.width : align == 2 ? x - line.width / 2 : x;
  line.y = y;
  return line;
}

void layout_bar(HudLayout& layout, int k, const engine::InstrumentView& tool, double limit, float x, float y, float w,
                float h, int scale) {
  HudBar& bar = layout.bars[std::size_t(k)];
  bar.present = true;
  bar.force = tool.force.norm();
  bar.has_limit = limit > 0;
  bar.full_scale = bar.has_limit ? std::max(kForceBarFullScale, 1.25 * limit) : kForceBarFullScale;
  char text[64];
  if (bar.has_limit)
    std::snprintf(text, sizeof text, "%s %.1f N  (limit %.3g N)", k == 0 ? "left" : "right", bar.force, limit);
  else
    std::snprintf(text, sizeof text, "%s %.1f N", k == 0 ? "left" : "right", bar.force);
  add_text(layout, HudRole::ForceLabel, text, x, y, scale, w, kWhite);
  bar.label_y = y;
  bar.x = x;
  bar.y = y + text_height(scale) + 4;
  bar.width = w;
  bar.height = h;
  bar.fill_x1 = x + w * float(std::clamp(bar.force / bar.full_scale, 0.0, 1.0));
  bar.limit_x = x + w * float(std::clamp(limit / bar.full_scale, 0.0, 1.0));
  const bool over = bar.has_limit && bar.force > limit;
  bar.fill_rgba = over || bar.force > kForceBarDanger ? kRed : bar.force > kForceBarWarning ? kAmber : kGreen;
}

}  // namespace

const HudText* HudLayout::find(HudRole role, std::size_t nth) const {
  for (std::size_t k = 0; k < text_count; ++k)
    if (texts[k].role == role && nth-- == 0) return &texts[k];
  return nullptr;
}

std::string format_clock(double seconds) {
  const long total = std::lround(std::max(0.0, seconds));
  char text[32];
  if (total >= 3600)
    std::snprintf(text, sizeof text, "%ld:%02ld:%02ld", total / 3600, total / 60 % 60, total % 60);
  else
    std::snprintf(text, sizeof text, "%ld:%02ld", total / 60, total % 60);
  return text;
}

int hud_text_scale(int width, int height) {
  // Grows with the window: legible at 1080p (4), readable at 800x450 and 640x480 (2).
  return std::max(1, (std::min(width, height) + 150) / 300);
}

void layout_hud(const engine::Snapshot& snapshot, int width, int height, HudLayout& layout) {
  layout.text_count = 0;
  layout.bars = {};
  layout.panel = false;
  const int scale = hud_text_scale(width, height);
  const float W = float(width), H = float(height);
  const float margin = 8.0f * float(scale), gap = 4.0f * float(scale);
  const float column = W - 2 * margin;
  float y = margin;
  // Top right first: the throws so far, kept to the right 45 %; the exercise name shares that row.
  float top_right_width = 0;
  if (!snapshot.knot_summary.empty()) {
    std::string line = "throws: ";
    line += snapshot.knot_summary;
    top_right_width = add_text(layout, HudRole::Throws, line, W - margin, y, scale, 0.45f * W, kWhite, 1).width;
  }
  if (!snapshot.exercise.empty()) {
    const float room = column - (top_right_width > 0 ? top_right_width + 2 * margin : 0);
    y += add_text(layout, HudRole::Exercise, snapshot.exercise, margin, y, scale + 1, room, kWhite).height + gap;
  } else if (top_right_width > 0) {
    y += text_height(scale) + gap;
  }
  if (!snapshot.step.empty()) y += add_text(layout, HudRole::Step, snapshot.step, margin, y, scale, column, kStep).height + gap;
  {
    std::string clock = format_clock(snapshot.elapsed);
    const bool late = snapshot.target_time > 0 && snapshot.elapsed > snapshot.target_time;
    if (snapshot.target_time > 0) {
      clock += " / target ";
      clock += format_clock(snapshot.target_time);
    }
    y += add_text(layout, HudRole::Time, clock, margin, y, scale, column, late ? kRed : kWhite).height + gap;
  }
  if (!snapshot.message.empty())
    y += add_text(layout, HudRole::Message, snapshot.message, W / 2, y, scale + 1, column, kAmber, 2).height + gap;

  const float bar_w = W * 0.3f, bar_h = 6.0f * float(scale);
  const float bars_top = H - margin - bar_h - text_height(scale) - 4;
  for (int k = 0; k < 2; ++k) {
    const auto& tool = snapshot.instruments[std::size_t(k)];
    if (!tool.present) continue;
    const float x = k == 0 ? margin + 4 : W - margin - 4 - bar_w;
    layout_bar(layout, k, tool, snapshot.force_limit, x, bars_top, bar_w, bar_h, scale);
  }

  if (!snapshot.hint.empty()) {
    // Between the force bars, on their label's row (the bars take 30 % of the width each side).
    const float room = W - 2 * (margin + 4 + bar_w) - 2 * margin;
    add_text(layout, HudRole::Hint, snapshot.hint, W / 2, bars_top, scale, std::max(room, 0.3f * W), kWhite, 2);
  }

  if (snapshot.finished && snapshot.score >= 0) {
    // The end of the attempt: the score, then the rubric's reasons, in a panel standing on the
    // force bars (the knot, at the view's centre, stays in sight).
    char headline[64];
    std::snprintf(headline, sizeof headline, "score %.0f / 100: %s", snapshot.score,
                  snapshot.passed ? "passed" : "not passed");
    const float panel_w = std::min(column, 0.7f * W);
    const float bottom = bars_top - 2 * gap, top_limit = y + gap;
    const float inner = panel_w - 4 * gap, reason_h = text_height(scale) + gap;
    // As many reasons as fit between the top lines and the bars (at most kMaxReasonLines).
    const float headline_h = text_height(scale + 1) + 2 * gap;
    const auto room = int(std::max(0.0f, (bottom - top_limit - headline_h - 3 * gap) / reason_h));
    const int shown = std::min({room, kMaxReasonLines, int(snapshot.score_reasons.size())});
    layout.panel = true;
    layout.panel_x0 = (W - panel_w) / 2;
    layout.panel_x1 = (W + panel_w) / 2;
    layout.panel_y1 = bottom;
    layout.panel_y0 = std::max(top_limit, bottom - headline_h - float(shown) * reason_h - 3 * gap);
    float line_y = layout.panel_y0 + 2 * gap;
    line_y += add_text(layout, HudRole::Score, headline, W / 2, line_y, scale + 1, inner,
                       snapshot.passed ? kGreen : kRed, 2).height + 2 * gap;
    for (int k = 0; k < shown; ++k)
      line_y += add_text(layout, HudRole::Reason, snapshot.score_reasons[std::size_t(k)], layout.panel_x0 + 2 * gap,
                         line_y, scale, inner, kWhite).height + gap;
  }
}

void hud_quads(const HudLayout& layout, std::vector<OverlayQuad>& quads) {
  quads.clear();
  if (layout.panel) append_rectangle(quads, layout.panel_x0, layout.panel_y0, layout.panel_x1, layout.panel_y1, kPanel);
  for (const HudBar& bar : layout.bars) {
    if (!bar.present) continue;
    append_rectangle(quads, bar.x - 4, bar.label_y - 4, bar.x + bar.width + 4, bar.y + bar.height + 4, kPanel);
    append_rectangle(quads, bar.x, bar.y, bar.x + bar.width, bar.y + bar.height, kTrack);
    if (bar.fill_x1 > bar.x) append_rectangle(quads, bar.x, bar.y, bar.fill_x1, bar.y + bar.height, bar.fill_rgba);
    if (bar.has_limit)
      append_rectangle(quads, bar.limit_x - 1.5f, bar.y - 3, bar.limit_x + 1.5f, bar.y + bar.height + 3, kLimit);
  }
  for (std::size_t k = 0; k < layout.text_count; ++k) {
    const HudText& line = layout.texts[k];
    append_text(quads, line.text, line.x, line.y, line.scale, line.rgba);
  }
}

void layout_hud(const engine::Snapshot& snapshot, int width, int height, HudLayout& layout,
                std::vector<OverlayQuad>& quads) {
  layout_hud(snapshot, width, height, layout);
  hud_quads(layout, quads);
}

void layout_hud(const engine::Snapshot& snapshot, int width, int height, std::vector<OverlayQuad>& quads) {
  HudLayout layout;
  layout_hud(snapshot, width, height, layout, quads);
}

}  // namespace lapknot::viewer
