#pragma once
// Measurement commands (vary, ties) run many independent sessions: run_in_order() runs job k =
// 0..count-1 on `threads` threads and hands each result to `print` in job order as soon as it and
// every earlier one are ready. run_session keeps all its state in the call, so sessions may run
// side by side; each is deterministic, so what is printed does not depend on the thread count.
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

namespace lapknot::cli {

template <typename Result>
std::vector<Result> run_in_order(std::size_t count, int threads, const std::function<Result(std::size_t)>& run,
                                 const std::function<void(std::size_t, const Result&)>& print) {
  std::vector<std::optional<Result>> results(count);
  std::mutex lock;
  std::condition_variable ready;
  std::size_t next = 0;
  std::exception_ptr failure;
  const auto worker = [&] {
    for (;;) {
      std::size_t k;
      {
        std::lock_guard<std::mutex> guard(lock);
        if (next >= count || failure) return;
        k = next++;
      }
      try {
        Result r = run(k);
        std::lock_guard<std::mutex> guard(lock);
        results[k] = std::move(r);
      } catch (...) {
        std::lock_guard<std::mutex> guard(lock);
        if (!failure) failure = std::current_exception();
      }
      ready.notify_all();
    }
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < threads; ++i) pool.emplace_back(worker);
  for (std::size_t printed = 0; printed < count; ++printed) {
    std::unique_lock<std::mutex> guard(lock);
    ready.wait(guard, [&] { return results[printed].has_value() || failure; });
    if (failure) break;
    guard.unlock();
    print(printed, *results[printed]);
  }
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  std::vector<Result> out;
  out.reserve(count);
  for (auto& r : results) out.push_back(std::move(*r));
  return out;
}

}  // namespace lapknot::cli
