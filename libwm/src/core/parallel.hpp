// Private: the only place libwm touches TBB (docs/style.md practice 10).
//
// parallel_for splits [0, n) into blocks; the work of an index must not depend on which thread
// runs it. parallel_sum reduces over *fixed* blocks of kBlock indices and adds the block results
// in index order, so the floating-point result is identical for any thread count.
#pragma once

#include <cstddef>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace wm::detail {

inline constexpr std::size_t kBlock = 4096;

template <class F>
void parallel_for(std::size_t n, F&& f, std::size_t grain = 1024) {
  if (n <= grain) {
    for (std::size_t i = 0; i < n; ++i) f(i);
    return;
  }
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) f(i);
  });
}

// Deterministic sum of f(i) for T = double or any type with += and a default of zero.
template <class T, class F>
T parallel_sum(std::size_t n, F&& f) {
  std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<T> partial(blocks, T{});
  parallel_for(
      blocks,
      [&](std::size_t b) {
        T acc{};
        std::size_t end = std::min(n, (b + 1) * kBlock);
        for (std::size_t i = b * kBlock; i < end; ++i) acc += f(i);
        partial[b] = acc;
      },
      1);
  T total{};
  for (const T& p : partial) total += p;
  return total;
}

}  // namespace wm::detail
