// rt::TripleBuffer: the reader gets the newest value (the initial one before any store, the same
// again when nothing new came), take() hands out a value once, and the counter of stores.
#include "telemand/rt/triple_buffer.hpp"

#include <gtest/gtest.h>

#include <cstdint>

namespace telemand::rt {
namespace {

TEST(TripleBuffer, ReaderGetsTheLatestValue) {
  struct Odd {
    double a[3];
    std::uint32_t b;
  };
  TripleBuffer<Odd> s;
  Odd out{};
  ASSERT_TRUE(s.load(out));
  EXPECT_EQ(out.b, 0u);
  EXPECT_EQ(s.stores(), 0u);
  s.store(Odd{{1, 2, 3}, 7});
  s.store(Odd{{4, 5, 6}, 8});
  ASSERT_TRUE(s.load(out));
  EXPECT_EQ(out.a[2], 6.0);
  EXPECT_EQ(out.b, 8u);
  ASSERT_TRUE(s.load(out));  // nothing new: the same value again
  EXPECT_EQ(out.b, 8u);
  for (std::uint32_t i = 10; i < 20; ++i) {
    s.store(Odd{{0, 0, 0}, i});
    if (i % 3 == 0) {
      s.load(out);
      EXPECT_EQ(out.b, i);
    }
  }
  s.load(out);
  EXPECT_EQ(out.b, 19u);
  EXPECT_EQ(s.stores(), 12u);
}

TEST(TripleBuffer, TakeHandsOutEachValueOnceAndKeepsIt) {
  TripleBuffer<int> b(7);
  EXPECT_EQ(b.take(), nullptr);  // nothing stored yet
  EXPECT_EQ(b.current(), 7);
  b.store(1);
  b.store(2);  // replaces the untaken 1
  const int* v = b.take();
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(*v, 2);
  EXPECT_EQ(b.take(), nullptr);
  b.store_with([](int& slot) { slot = 3; });
  EXPECT_EQ(*v, 2);  // the taken value stays unchanged until the next take
  ASSERT_NE(b.take(), nullptr);
  EXPECT_EQ(b.current(), 3);
  EXPECT_EQ(b.stores(), 3u);
}

}  // namespace
}  // namespace telemand::rt
