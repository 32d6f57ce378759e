#pragma once
// Heap allocation counting for "no allocation per tick" tests. The replacement operator new that
// counts lives in test_guard.cpp (one per program).
namespace lapknot::hw::test {

void count_allocations(bool on);
long allocation_count();  // since the last count_allocations(true)

}  // namespace lapknot::hw::test
