// wm/threads.hpp — limit the number of worker threads libwm uses (docs/cli.md --threads).
//
// Results never depend on the thread count (docs/design.md §12): parallel reductions use fixed
// blocks. This only trades speed for cores.
#pragma once

#include <memory>

namespace wm {

// While alive, libwm uses at most `threads` threads (0 = all cores).
class ThreadLimit {
public:
  explicit ThreadLimit(int threads);
  ~ThreadLimit();
  ThreadLimit(const ThreadLimit&) = delete;
  ThreadLimit& operator=(const ThreadLimit&) = delete;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

int hardware_threads();

}  // namespace wm

#include <cstddef>
#include <functional>

namespace wm {
// Runs f(0) … f(n−1) in parallel (across input files in the tools). f must not depend on which
// thread runs it; exceptions propagate (the first one thrown is rethrown).
void parallel_each(std::size_t n, const std::function<void(std::size_t)>& f);
}  // namespace wm
