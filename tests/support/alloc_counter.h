// Counts heap allocations, to prove that kernel solve/query calls allocate nothing
// (the pattern of Eigen's test/nomalloc.cpp, but for every allocation of the process).
//
//   ssm::test::AllocationCounter counter;   // starts counting, on every thread
//   run_queries();
//   EXPECT_EQ(counter.allocations(), 0u);
//
// Normal builds interpose malloc/calloc/realloc/memalign & co. (forwarding to glibc's
// __libc_* entry points), so allocations from libstdc++, Embree, TBB and OpenMesh are seen as
// well as our own. ASan builds cannot interpose malloc (ASan owns it) and use ASan's
// malloc hooks instead. Only link this into test programs.
#pragma once

#include <cstddef>

namespace ssm::test {

class AllocationCounter {
 public:
  AllocationCounter();
  ~AllocationCounter();
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;

  // Allocations (malloc, calloc, realloc, aligned variants, operator new) since construction.
  size_t allocations() const;
  // Bytes requested by those allocations.
  size_t bytes() const;

 private:
  size_t start_allocations_;
  size_t start_bytes_;
};

// Which mechanism is in use: "interposed-malloc" or "asan-hooks".
const char* allocation_counter_mechanism();

}  // namespace ssm::test
