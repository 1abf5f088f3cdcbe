#include "core/frame/block_grid.h"

#include <gtest/gtest.h>

namespace dtracer {
namespace {

TEST(BlockGrid, ClipsLastRowAndColumn) {
  const BlockGrid grid(100, 50, 32, 32);
  ASSERT_EQ(grid.block_count(), 8u);  // 4 columns x 2 rows
  const Block last = grid.block(7);
  EXPECT_EQ(last.x, 96u);
  EXPECT_EQ(last.y, 32u);
  EXPECT_EQ(last.width, 4u);
  EXPECT_EQ(last.height, 18u);
  const Block second_row = grid.block(4);
  EXPECT_EQ(second_row.x, 0u);
  EXPECT_EQ(second_row.y, 32u);
}

TEST(BlockGrid, BlocksCoverEveryPixelOnce) {
  const BlockGrid grid(70, 45, 16, 8);
  std::vector<int> covered(70 * 45, 0);
  for (uint32_t b = 0; b < grid.block_count(); ++b) {
    const Block block = grid.block(b);
    for (uint32_t y = block.y; y < block.y + block.height; ++y)
      for (uint32_t x = block.x; x < block.x + block.width; ++x) ++covered[y * 70 + x];
  }
  for (int c : covered) ASSERT_EQ(c, 1);
}

TEST(BlockGrid, InterleavedSharesAreEveryNthBlock) {
  const BlockGrid grid(20, 12, 8, 8);  // 3 x 2 = 6 blocks
  EXPECT_EQ(grid.interleaved_share(4, 1), (std::vector<uint32_t>{1, 5}));
  EXPECT_EQ(grid.interleaved_share(1, 0), (std::vector<uint32_t>{0, 1, 2, 3, 4, 5}));
  EXPECT_TRUE(grid.interleaved_share(8, 7).empty());
  EXPECT_EQ(grid.interleaved_share(0xffffffffu, 5), (std::vector<uint32_t>{5})) << "no wrap-around";
}

}  // namespace
}  // namespace dtracer
