#pragma once
// A tiny built-in bitmap font (5x7 pixel glyphs for printable ASCII, lower case drawn as capitals)
// and the screen-space quads the overlay draws: text glyphs and solid rectangles share one texture
// atlas, so the whole heads-up display is one draw call.
//
// The atlas is kAtlasCells cells of kCellWidth x kCellHeight texels in a row: cell c holds the
// glyph of character 32 + c, with one blank column and row of spacing; the last cell is solid and
// is what a rectangle samples.
#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

namespace lapknot::viewer {

inline constexpr int kGlyphWidth = 5, kGlyphHeight = 7;
inline constexpr int kCellWidth = 6, kCellHeight = 8;
inline constexpr int kAtlasCells = 96;  // characters 32..126, then the solid cell
inline constexpr int kAtlasWidth = kAtlasCells * kCellWidth, kAtlasHeight = kCellHeight;

// Rows top to bottom; bit 4 is the leftmost column. Characters outside 32..126 draw as '?'.
std::array<std::uint8_t, kGlyphHeight> glyph_rows(char c);
// The atlas as 8-bit coverage (0 or 255), row-major, top row first.
std::vector<std::uint8_t> font_atlas();

struct OverlayQuad {
  float x0, y0, x1, y1;  // pixels, origin top-left, y down
  float u0, v0, u1, v1;  // atlas texture coordinates
  float r, g, b, a;
};

// Appends one quad per non-space character of `text`, top-left corner at (x, y), each font pixel
// `scale` screen pixels. Returns the x just past the text.
float append_text(std::vector<OverlayQuad>& quads, std::string_view text, float x, float y, int scale,
                  std::array<float, 4> rgba);
float text_width(std::string_view text, int scale);
void append_rectangle(std::vector<OverlayQuad>& quads, float x0, float y0, float x1, float y1,
                      std::array<float, 4> rgba);

}  // namespace lapknot::viewer
