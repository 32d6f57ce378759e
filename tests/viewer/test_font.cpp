#include "lapknot/viewer/font.hpp"

#include <gtest/gtest.h>

#include <set>

namespace lapknot::viewer {
namespace {

int lit(char c) {
  int n = 0;
  for (auto row : glyph_rows(c)) n += __builtin_popcount(row);
  return n;
}

TEST(Font, EveryPrintableGlyphButSpaceHasPixelsInsideFiveColumns) {
  EXPECT_EQ(lit(' '), 0);
  for (int c = 33; c <= 126; ++c) {
    EXPECT_GT(lit(char(c)), 0) << "character " << char(c);
    for (auto row : glyph_rows(char(c))) EXPECT_LT(row, 1 << kGlyphWidth);
  }
}

TEST(Font, DigitsAndCapitalsAreDistinct) {
  std::set<std::array<std::uint8_t, kGlyphHeight>> seen;
  for (char c : std::string("0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ")) EXPECT_TRUE(seen.insert(glyph_rows(c)).second) << c;
  EXPECT_EQ(glyph_rows('a'), glyph_rows('A'));  // lower case is drawn as capitals
  EXPECT_EQ(glyph_rows('\x01'), glyph_rows('?'));
}

TEST(Font, AtlasHoldsEachGlyphInItsCellAndASolidLastCell) {
  const auto atlas = font_atlas();
  ASSERT_EQ(atlas.size(), std::size_t(kAtlasWidth * kAtlasHeight));
  const int cell = 'K' - 32;
  const auto rows = glyph_rows('K');
  for (int y = 0; y < kCellHeight; ++y)
    for (int x = 0; x < kCellWidth; ++x) {
      const bool on = y < kGlyphHeight && x < kGlyphWidth && ((rows[y] >> (kGlyphWidth - 1 - x)) & 1);
      EXPECT_EQ(atlas[y * kAtlasWidth + cell * kCellWidth + x], on ? 255 : 0);
      EXPECT_EQ(atlas[y * kAtlasWidth + (kAtlasCells - 1) * kCellWidth + x], 255);
    }
}

TEST(Font, TextQuadsAdvanceOneCellPerCharacterAndSkipSpaces) {
  std::vector<OverlayQuad> quads;
  const float end = append_text(quads, "A B", 10, 20, 3, {1, 1, 1, 1});
  ASSERT_EQ(quads.size(), 2u);
  EXPECT_FLOAT_EQ(end, 10 + 3 * kCellWidth * 3);
  EXPECT_FLOAT_EQ(end - 10, text_width("A B", 3));
  EXPECT_FLOAT_EQ(quads[1].x0, 10 + 2 * kCellWidth * 3);
  EXPECT_FLOAT_EQ(quads[0].y1 - quads[0].y0, kCellHeight * 3);
  EXPECT_FLOAT_EQ(quads[0].u0, float(('A' - 32) * kCellWidth) / kAtlasWidth);
}

}  // namespace
}  // namespace lapknot::viewer
