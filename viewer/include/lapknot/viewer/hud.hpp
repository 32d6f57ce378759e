#pragma once
// What the heads-up display shows and where (GL-free, so the layout is testable):
//   top left      exercise name, elapsed time
//   top right     knot summary ("knot: double (right), single (left)")
//   top centre    the last event message (slip, breakage, avulsion...) in amber
//   bottom        one force bar per present instrument (left instrument left, right right),
//                 full scale kForceBarFullScale; the bar turns amber above kForceBarWarning and red
//                 above kForceBarDanger.
#include <vector>

#include "lapknot/engine/snapshot.hpp"
#include "lapknot/viewer/font.hpp"

namespace lapknot::viewer {

// Display thresholds in newtons, chosen for legibility (gentle handling stays in the green); they are
// not the rubric's limits, which the assessment applies separately.
inline constexpr double kForceBarFullScale = 10.0;
inline constexpr double kForceBarWarning = 3.0;
inline constexpr double kForceBarDanger = 5.0;

// Clears `quads` and lays out the display for a viewport of width x height pixels.
void layout_hud(const engine::Snapshot& snapshot, int width, int height, std::vector<OverlayQuad>& quads);

}  // namespace lapknot::viewer
