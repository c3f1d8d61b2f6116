// LatestSlot: the newest value wins and overwritten ones are counted; a producer much faster than
// the consumer (the consumer only ever sees increasing values and always ends on the last one);
// Take's timeout; Close unblocks a waiting Take, refuses later Puts, and still hands out the last
// value put before it.
#include "gpos/pipeline/latest_frame.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

namespace gpos::pipeline {
namespace {

using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

TEST(LatestSlotTest, NewestWinsAndDropsAreCounted) {
  LatestSlot<int> slot;
  EXPECT_FALSE(slot.TryTake().has_value());
  EXPECT_TRUE(slot.Put(1));
  EXPECT_TRUE(slot.Put(2));
  EXPECT_TRUE(slot.Put(3));
  EXPECT_EQ(slot.dropped_count(), 2);
  EXPECT_EQ(slot.TryTake(), 3);
  EXPECT_FALSE(slot.TryTake().has_value());  // each value once
  EXPECT_TRUE(slot.Put(4));
  EXPECT_EQ(slot.Take(milliseconds(0)), 4);
  EXPECT_EQ(slot.put_count(), 4);
  EXPECT_EQ(slot.taken_count(), 2);
  EXPECT_EQ(slot.dropped_count(), 2);
}

TEST(LatestSlotTest, TakeTimesOutWhenNothingArrives) {
  LatestSlot<int> slot;
  const auto t0 = Clock::now();
  EXPECT_FALSE(slot.Take(milliseconds(30)).has_value());
  const auto waited = Clock::now() - t0;
  EXPECT_GE(waited, milliseconds(29));
  EXPECT_LT(waited, milliseconds(2000));
  EXPECT_FALSE(slot.closed());
}

TEST(LatestSlotTest, FastProducerSlowConsumerGetsTheNewest) {
  LatestSlot<std::vector<int>> slot;  // a non-trivial payload, as a frame is
  constexpr int kN = 20000;
  std::thread producer([&] {
    for (int i = 0; i < kN; ++i) {
      EXPECT_TRUE(slot.Put(std::vector<int>(16, i)));
      if (i % 1000 == 0) std::this_thread::sleep_for(milliseconds(1));
    }
    slot.Close();
  });
  std::vector<int> got;
  while (true) {
    std::optional<std::vector<int>> v = slot.Take(milliseconds(1000));
    if (!v) break;
    ASSERT_EQ(v->size(), 16u);
    got.push_back(v->front());
    std::this_thread::sleep_for(milliseconds(2));  // a slow stage
  }
  producer.join();
  EXPECT_TRUE(slot.closed());
  ASSERT_FALSE(got.empty());
  for (size_t i = 1; i < got.size(); ++i) ASSERT_LT(got[i - 1], got[i]) << "never an older value";
  EXPECT_EQ(got.back(), kN - 1) << "the last value put before Close is not lost";
  EXPECT_LT(got.size(), static_cast<size_t>(kN) / 10) << "the consumer is much slower";
  EXPECT_EQ(slot.put_count(), kN);
  EXPECT_EQ(slot.taken_count(), static_cast<int64_t>(got.size()));
  EXPECT_EQ(slot.dropped_count(), kN - static_cast<int64_t>(got.size()));
}

TEST(LatestSlotTest, CloseUnblocksAWaitingTake) {
  LatestSlot<int> slot;
  std::atomic<bool> returned{false};
  std::optional<int> result = 42;
  Clock::duration waited{};
  std::thread consumer([&] {
    const auto t0 = Clock::now();
    result = slot.Take(std::chrono::seconds(10));
    waited = Clock::now() - t0;
    returned = true;
  });
  std::this_thread::sleep_for(milliseconds(50));
  EXPECT_FALSE(returned.load());
  slot.Close();
  consumer.join();
  EXPECT_FALSE(result.has_value());
  EXPECT_LT(waited, std::chrono::seconds(2));
  EXPECT_FALSE(slot.Put(7)) << "Put after Close is refused";
  EXPECT_FALSE(slot.TryTake().has_value());
  EXPECT_EQ(slot.dropped_count(), 0);
}

TEST(LatestSlotTest, CloseKeepsTheLastValue) {
  LatestSlot<int> slot;
  ASSERT_TRUE(slot.Put(5));
  slot.Close();
  EXPECT_EQ(slot.Take(milliseconds(10)), 5);
  EXPECT_FALSE(slot.Take(milliseconds(10)).has_value());
}

}  // namespace
}  // namespace gpos::pipeline
