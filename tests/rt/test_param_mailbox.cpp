// rt::ParamMailbox: hand-over semantics (newest wins, nothing until a post, the taken set stays
// put), allocation-free take(), and the two-thread stress (also built under TSan:
// rt_test_param_mailbox_tsan).
#include <gtest/gtest.h>

#include "common/alloc_guard.hpp"
#include "rt/param_mailbox_stress.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/param_mailbox.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

using telemand::rt::ParamMailbox;

TEST(ParamMailbox, NothingUntilAPostThenTheNewest) {
  ParamMailbox<int> box(7);
  EXPECT_EQ(box.current(), 7);
  EXPECT_EQ(box.take(), nullptr);
  box.post(1);
  box.post(2);
  box.post(3);
  const int* p = box.take();
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(*p, 3);  // 1 and 2 were replaced before anyone took them
  EXPECT_EQ(box.current(), 3);
  EXPECT_EQ(box.take(), nullptr);
  EXPECT_EQ(box.posted(), 3u);
}

TEST(ParamMailbox, TakenSetStaysUnchangedWhileTheProducerPosts) {
  ParamMailbox<int> box(0);
  box.post(10);
  const int* held = box.take();
  ASSERT_NE(held, nullptr);
  // Three slots: however many posts follow, none writes the consumer's slot.
  for (int i = 11; i < 100; ++i) box.post(i);
  EXPECT_EQ(*held, 10);
  const int* next = box.take();
  ASSERT_NE(next, nullptr);
  EXPECT_EQ(*next, 99);
}

TEST(ParamMailbox, PostWithWritesInPlace) {
  ParamMailbox<std::array<int, 4>> box;
  box.post_with([](std::array<int, 4>& a) { a = {1, 2, 3, 4}; });
  const auto* a = box.take();
  ASSERT_NE(a, nullptr);
  EXPECT_EQ((*a)[3], 4);
}

TEST(ParamMailbox, TakeAllocatesNothing) {
  if (!telemand::test::AllocGuard::kActive) GTEST_SKIP() << "allocation guard inactive under sanitizers";
  ParamMailbox<telemand::rt::Matrix6> box(telemand::rt::Matrix6::Identity());
  box.post(telemand::rt::Matrix6::Constant(2.0));
  telemand::test::AllocGuard guard;
  const auto* m = box.take();
  const auto* none = box.take();
  EXPECT_EQ(guard.allocations(), 0u);
  ASSERT_NE(m, nullptr);
  EXPECT_EQ((*m)(5, 5), 2.0);
  EXPECT_EQ(none, nullptr);
}

TEST(ParamMailbox, TwoThreadStressNeverTearsOrGoesBack) {
  const std::uint64_t kPosts = 200000;
  const auto r = telemand::test::run_mailbox_stress(kPosts);
  EXPECT_GT(r.taken, 0u);
  EXPECT_EQ(r.torn, 0u);
  EXPECT_EQ(r.backwards, 0u);
  EXPECT_EQ(r.changed, 0u);
  EXPECT_EQ(r.last, kPosts);  // the final post is always delivered
}
