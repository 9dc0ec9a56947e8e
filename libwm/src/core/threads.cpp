#include "wm/threads.hpp"

#include <tbb/global_control.h>
#include <tbb/info.h>

namespace wm {

struct ThreadLimit::Impl {
  tbb::global_control control;
  explicit Impl(int n) : control(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(n)) {}
};

ThreadLimit::ThreadLimit(int threads) {
  if (threads > 0) impl_ = std::make_unique<Impl>(threads);
}
ThreadLimit::~ThreadLimit() = default;

int hardware_threads() { return tbb::info::default_concurrency(); }

}  // namespace wm

#include "core/parallel.hpp"

namespace wm {
void parallel_each(std::size_t n, const std::function<void(std::size_t)>& f) { detail::parallel_for(n, f, 1); }
}  // namespace wm
