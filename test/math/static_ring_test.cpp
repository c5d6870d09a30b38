#include "gannet/math/static_ring.hpp"

#include <gtest/gtest.h>

namespace gannet::math {
namespace {

TEST(StaticRing, FifoOrderAcrossWrapAround) {
  StaticRing<int, 3> ring;
  EXPECT_TRUE(ring.push(1));
  EXPECT_TRUE(ring.push(2));
  ring.pop();
  EXPECT_TRUE(ring.push(3));
  EXPECT_TRUE(ring.push(4));
  ASSERT_EQ(ring.size(), 3u);
  EXPECT_EQ(ring[0], 2);
  EXPECT_EQ(ring[1], 3);
  EXPECT_EQ(ring[2], 4);
  EXPECT_EQ(ring.front(), 2);
}

TEST(StaticRing, PushOnFullRefusesAndOverwriteDropsOldest) {
  StaticRing<int, 2> ring;
  ring.push(1);
  ring.push(2);
  EXPECT_FALSE(ring.push(3));
  EXPECT_EQ(ring.front(), 1);
  ring.push_overwrite(3);
  EXPECT_EQ(ring.front(), 2);
  EXPECT_EQ(ring[1], 3);
}

}  // namespace
}  // namespace gannet::math
