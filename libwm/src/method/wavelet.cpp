// Lazy polyhedral wavelet analysis and synthesis (paper §4.1, eqs. 1-4; docs/design.md §2;
// docs/algorithms.md §2.2). See wm/wavelet.hpp.
#include "wm/wavelet.hpp"

#include <string>

#include "core/parallel.hpp"
#include "wm/error.hpp"

namespace wm {
namespace {

void check_sizes(const Hierarchy& h, std::size_t positions, const Wavelets* w) {
  if (positions != 3 * std::size_t(h.num_vertices))
    throw InputError("", "positions",
                     std::to_string(positions / 3) + " vertices, the hierarchy has " + std::to_string(h.num_vertices));
  if (w && w->levels.size() != h.levels.size())
    throw InputError(
        "", "coefficients",
        std::to_string(w->levels.size()) + " levels, the hierarchy has " + std::to_string(h.levels.size()));
  for (std::size_t l = 0; l < h.levels.size(); ++l) {
    const HierarchyLevel& L = h.levels[l];
    if (L.parents.size() != 2 * L.odd.size())
      throw InputError("", "level " + std::to_string(l), "parent array length is not twice the odd vertex count");
    if (w && w->levels[l].size() != 3 * L.odd.size())
      throw InputError(
          "", "level " + std::to_string(l),
          std::to_string(w->levels[l].size()) + " coefficient values, expected " + std::to_string(3 * L.odd.size()));
    for (std::size_t i = 0; i < L.odd.size(); ++i)
      if (L.odd[i] >= h.num_vertices || L.parents[2 * i] >= h.num_vertices || L.parents[2 * i + 1] >= h.num_vertices)
        throw InputError("", "level " + std::to_string(l), "vertex index out of range");
  }
}

}  // namespace

Wavelets analyze_lazy(const Hierarchy& h, const std::vector<double>& positions) {
  check_sizes(h, positions.size(), nullptr);
  Wavelets w;
  w.levels.resize(h.levels.size());
  const double* P = positions.data();
  // Fine to coarse. The lazy analysis leaves the even vertices where they are, so every level
  // reads the input positions directly (no copy of V^l is needed).
  for (std::size_t l = h.levels.size(); l-- > 0;) {
    const HierarchyLevel& L = h.levels[l];
    std::vector<double>& out = w.levels[l];
    out.resize(3 * L.odd.size());
    detail::parallel_for(L.odd.size(), [&](std::size_t i) {
      const double* m = P + 3 * std::size_t(L.odd[i]);
      const double* p = P + 3 * std::size_t(L.parents[2 * i]);
      const double* q = P + 3 * std::size_t(L.parents[2 * i + 1]);
      for (int k = 0; k < 3; ++k) out[3 * i + k] = m[k] - 0.5 * (p[k] + q[k]);
    });
  }
  return w;
}

void synthesize_lazy(const Hierarchy& h, const Wavelets& w, std::vector<double>& positions, int from_level) {
  if (from_level < 0 || from_level > h.depth())
    throw UsageError("synthesize_lazy: level " + std::to_string(from_level) + " does not exist");
  check_sizes(h, positions.size(), &w);
  double* P = positions.data();
  // Coarse to fine: the parents of W^l are vertices of M^l, final once W^0 … W^(l-1) are done.
  for (std::size_t l = std::size_t(from_level); l < h.levels.size(); ++l) {
    const HierarchyLevel& L = h.levels[l];
    const std::vector<double>& c = w.levels[l];
    detail::parallel_for(L.odd.size(), [&](std::size_t i) {
      double* m = P + 3 * std::size_t(L.odd[i]);
      const double* p = P + 3 * std::size_t(L.parents[2 * i]);
      const double* q = P + 3 * std::size_t(L.parents[2 * i + 1]);
      for (int k = 0; k < 3; ++k) m[k] = 0.5 * (p[k] + q[k]) + c[3 * i + k];
    });
  }
}

std::vector<double> synthesized_lazy(const Hierarchy& h, const Wavelets& w, std::vector<double> positions) {
  synthesize_lazy(h, w, positions);
  return positions;
}

}  // namespace wm
