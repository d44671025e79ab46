// The allocation counter must itself be trustworthy: it sees malloc, operator new, aligned and
// container allocations, on other threads too, and it sees nothing when nothing is allocated.
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <thread>
#include <vector>

#include "support/alloc_counter.h"

namespace {

// Keeps the compiler from removing an allocation/free pair.
template <typename T>
void escape(T* pointer) {
  asm volatile("" : : "g"(pointer) : "memory");
}

TEST(SupportAllocationCounter, SeesEveryKindOfAllocation) {
  ssm::test::AllocationCounter counter;
  void* a = std::malloc(10);
  escape(a);
  std::free(a);
  EXPECT_EQ(counter.allocations(), 1u) << ssm::test::allocation_counter_mechanism();
  auto* b = new int[7];
  escape(b);
  delete[] b;
  EXPECT_EQ(counter.allocations(), 2u);
  void* c = nullptr;
  ASSERT_EQ(posix_memalign(&c, 64, 100), 0);
  escape(c);
  std::free(c);
  EXPECT_EQ(counter.allocations(), 3u);
  std::vector<double> values(1000);
  escape(values.data());
  EXPECT_EQ(counter.allocations(), 4u);
  EXPECT_GE(counter.bytes(), 10u + 28u + 100u + 8000u);
}

TEST(SupportAllocationCounter, SeesOtherThreads) {
  size_t counted = 0;
  {
    std::thread worker;  // constructed outside the counted region
    ssm::test::AllocationCounter counter;
    worker = std::thread([] {
      auto owned = std::make_unique<long[]>(64);
      escape(owned.get());
    });
    worker.join();
    counted = counter.allocations();
  }
  EXPECT_GE(counted, 1u);
}

TEST(SupportAllocationCounter, CountsNothingWhenNothingIsAllocated) {
  std::vector<int> values(100, 1);
  ssm::test::AllocationCounter counter;
  long sum = 0;
  for (int round = 0; round < 1000; ++round) {
    for (int v : values) {
      sum += v;
    }
  }
  escape(&sum);
  EXPECT_EQ(sum, 100000);
  EXPECT_EQ(counter.allocations(), 0u);
}

}  // namespace
