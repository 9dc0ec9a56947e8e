// The residual feature of the detector (docs/detection.md "Residual feature"): the modulus of a
// coefficient minus the mean modulus of its k nearest application points in other map cells.
// Exact k-nearest search on a uniform grid hashed by cell. See wm/detect.hpp.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <utility>
#include <vector>

#include "core/parallel.hpp"
#include "wm/detect.hpp"

namespace wm {

namespace {

constexpr std::int64_t kGridMax = (std::int64_t(1) << 20) - 1;  // grid coordinates in [0, 2^20)

bool finite3(const double* p) { return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]); }

// A uniform grid over the finite points, kept as the points sorted by grid cell (key =
// x·2^40 + y·2^20 + z) with their coordinates, moduli and map cells in that order: the points of
// one grid column (x, y) with z in [z0, z1] are one run of the arrays, within the column's run.
class Grid {
public:
  Grid(const std::vector<double>& points, const std::vector<double>& moduli, const std::vector<std::uint32_t>& cells,
       std::size_t k) {
    const std::size_t n = moduli.size();
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    std::size_t finite = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!finite3(&points[3 * i])) continue;
      ++finite;
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], points[3 * i + a]);
        hi[a] = std::max(hi[a], points[3 * i + a]);
      }
    }
    double diag = 0.0;
    for (int a = 0; a < 3; ++a) {
      origin_[a] = finite ? lo[a] : 0.0;
      if (finite) diag = std::max(diag, hi[a] - lo[a]);
    }
    // Points lie on a surface: a grid cell of side 1.5·diag·√(k/n) holds about k of them.
    // Only the speed depends on this choice, never the result.
    h_ = finite ? 1.5 * diag * std::sqrt(double(k) / double(finite)) : 1.0;
    if (!(h_ > 0.0) || !std::isfinite(h_)) h_ = 1.0;
    if (diag / h_ > double(kGridMax)) h_ = diag / double(kGridMax);
    std::vector<std::pair<std::uint64_t, std::uint32_t>> order;
    order.reserve(finite);
    for (std::size_t i = 0; i < n; ++i)
      if (finite3(&points[3 * i])) order.emplace_back(key(coords(&points[3 * i])), static_cast<std::uint32_t>(i));
    std::sort(order.begin(), order.end());
    const std::size_t m = order.size();
    keys_.resize(m);
    index.resize(m);
    xyz.resize(3 * m);
    f.resize(m);
    cell.resize(m);
    for (std::size_t s = 0; s < m; ++s) {
      const std::uint32_t i = order[s].second;
      keys_[s] = order[s].first;
      index[s] = i;
      for (int a = 0; a < 3; ++a) xyz[3 * s + a] = points[3 * std::size_t(i) + a];
      f[s] = moduli[i];
      cell[s] = cells[i];
    }
    for (int a = 0; a < 3; ++a) extent_[a] = finite ? cell_coord(hi[a], a) : 0;
    // First sorted point of each column (x, y): at most (2·√(n/k) + 1)² columns.
    const std::size_t ny = std::size_t(extent_[1]) + 1, columns = (std::size_t(extent_[0]) + 1) * ny;
    column_start_.assign(columns + 1, 0);
    for (std::size_t s = 0; s < m; ++s) ++column_start_[std::size_t(keys_[s] >> 40) * ny + std::size_t((keys_[s] >> 20) & 0xFFFFF) + 1];
    for (std::size_t c = 0; c < columns; ++c) column_start_[c + 1] += column_start_[c];
  }

  std::size_t size() const { return index.size(); }
  std::array<std::int64_t, 3> coords(const double* p) const {
    return {cell_coord(p[0], 0), cell_coord(p[1], 1), cell_coord(p[2], 2)};
  }
  double side() const { return h_; }
  double origin(int a) const { return origin_[a]; }
  std::int64_t extent(int a) const { return extent_[a]; }

  // The run [first, last) of the sorted points in grid cells (x, y, z0…z1) (clipped to the grid).
  std::pair<std::size_t, std::size_t> column(std::int64_t x, std::int64_t y, std::int64_t z0, std::int64_t z1) const {
    if (x < 0 || x > extent_[0] || y < 0 || y > extent_[1]) return {0, 0};
    z0 = std::max<std::int64_t>(z0, 0);
    z1 = std::min(z1, extent_[2]);
    if (z0 > z1) return {0, 0};
    const std::size_t c = std::size_t(x) * (std::size_t(extent_[1]) + 1) + std::size_t(y);
    std::size_t b = column_start_[c], e = column_start_[c + 1];
    const std::uint64_t first = key({x, y, z0}), last = key({x, y, z1});
    while (b < e && keys_[b] < first) ++b;  // columns are short: a few grid cells of a surface
    while (e > b && keys_[e - 1] > last) --e;
    return {b, e};
  }

  // In sorted order: the original index, coordinates, modulus and map cell of each point.
  std::vector<std::uint32_t> index;
  std::vector<double> xyz, f;
  std::vector<std::uint32_t> cell;

private:
  std::int64_t cell_coord(double v, int a) const {
    const double c = std::floor((v - origin_[a]) / h_);
    return std::clamp<std::int64_t>(static_cast<std::int64_t>(c), 0, kGridMax);
  }
  static std::uint64_t key(const std::array<std::int64_t, 3>& g) {
    return (std::uint64_t(g[0]) << 40) | (std::uint64_t(g[1]) << 20) | std::uint64_t(g[2]);
  }

  double origin_[3] = {0, 0, 0};
  double h_ = 1.0;
  std::int64_t extent_[3] = {0, 0, 0};
  std::vector<std::uint64_t> keys_;
  std::vector<std::size_t> column_start_;
};

// The k best candidates of one query, kept sorted by (d², x, y, z, modulus): a total order on
// distinct (point, modulus) pairs, so the selection is a function of the geometry alone.
class Nearest {
public:
  Nearest(const Grid& grid, std::size_t k) : g_(grid), k_(k), d2_(k + 1), slot_(k + 1) {}
  void reset(const double* q) {
    q_ = q;
    count_ = 0;
  }
  void offer(std::size_t s) {
    const double* p = &g_.xyz[3 * s];
    const double dx = p[0] - q_[0], dy = p[1] - q_[1], dz = p[2] - q_[2];
    const double d2 = dx * dx + dy * dy + dz * dz;
    if (count_ == k_ && !less(d2, s, d2_[k_ - 1], slot_[k_ - 1])) return;
    std::size_t at = count_ < k_ ? count_++ : k_ - 1;
    while (at > 0 && less(d2, s, d2_[at - 1], slot_[at - 1])) {
      d2_[at] = d2_[at - 1];
      slot_[at] = slot_[at - 1];
      --at;
    }
    d2_[at] = d2;
    slot_[at] = s;
  }
  bool full() const { return count_ == k_; }
  double worst_d2() const { return full() ? d2_[k_ - 1] : INFINITY; }
  // Mean modulus of the selection, summed in selection order; `fallback` if it is empty.
  double mean(double fallback) const {
    if (count_ == 0) return fallback;
    double sum = 0.0;
    for (std::size_t c = 0; c < count_; ++c) sum += g_.f[slot_[c]];
    return sum / double(count_);
  }

private:
  bool less(double da, std::size_t a, double db, std::size_t b) const {
    if (da != db) return da < db;
    const double* pa = &g_.xyz[3 * a];
    const double* pb = &g_.xyz[3 * b];
    for (int c = 0; c < 3; ++c)
      if (pa[c] != pb[c]) return pa[c] < pb[c];
    return g_.f[a] < g_.f[b];
  }
  const Grid& g_;
  std::size_t k_, count_ = 0;
  const double* q_ = nullptr;
  std::vector<double> d2_;
  std::vector<std::size_t> slot_;
};

// Squared distance from v to the interval [a, b].
double gap2(double v, double a, double b) {
  const double d = v < a ? a - v : (v > b ? v - b : 0.0);
  return d * d;
}

// Mean modulus of the k nearest points to sorted point s whose map cell differs from its own:
// shells of grid cells at Chebyshev distance r = 0, 1, 2, … (cells farther than the current k-th
// distance skipped) until the k-th distance is within the distance from the query to the outside
// of the cube searched (every nearer point has been seen), or a full scan once a shell would cost
// more than that.
double neighbour_mean(std::size_t s, const Grid& grid, Nearest& best) {
  const double* q = &grid.xyz[3 * s];
  best.reset(q);
  const std::uint32_t own = grid.cell[s];
  auto offer_run = [&](std::pair<std::size_t, std::size_t> run) {
    for (std::size_t j = run.first; j < run.second; ++j)
      if (j != s && (own == kNoCell || grid.cell[j] != own)) best.offer(j);
  };
  const std::array<std::int64_t, 3> g = grid.coords(q);
  const double h = grid.side();
  auto lo = [&](int a, std::int64_t c) { return grid.origin(a) + double(c) * h; };
  const std::int64_t rmax = std::max({grid.extent(0), grid.extent(1), grid.extent(2)});
  for (std::int64_t r = 0; r <= rmax; ++r) {
    if (r > 1 && double(2 * r + 1) * double(2 * r + 1) > double(grid.size())) {
      best.reset(q);
      offer_run({0, grid.size()});
      break;
    }
    for (std::int64_t x = g[0] - r; x <= g[0] + r; ++x) {
      const double dx2 = gap2(q[0], lo(0, x), lo(0, x + 1));
      for (std::int64_t y = g[1] - r; y <= g[1] + r; ++y) {
        const double dxy2 = dx2 + gap2(q[1], lo(1, y), lo(1, y + 1));
        if (dxy2 > best.worst_d2()) continue;
        if (std::abs(x - g[0]) == r || std::abs(y - g[1]) == r) {
          offer_run(grid.column(x, y, g[2] - r, g[2] + r));
        } else {
          for (std::int64_t z : {g[2] - r, g[2] + r})
            if (dxy2 + gap2(q[2], lo(2, z), lo(2, z + 1)) <= best.worst_d2()) offer_run(grid.column(x, y, z, z));
        }
      }
    }
    // Distance from q to the outside of the cube of cells searched (a side beyond the grid holds
    // no point: it does not count).
    double reach = INFINITY;
    for (int a = 0; a < 3; ++a) {
      if (g[a] - r > 0) reach = std::min(reach, q[a] - lo(a, g[a] - r));
      if (g[a] + r < grid.extent(a)) reach = std::min(reach, lo(a, g[a] + r + 1) - q[a]);
    }
    if (reach == INFINITY || (best.full() && best.worst_d2() <= reach * reach)) break;
  }
  return best.mean(0.0);
}

}  // namespace

std::vector<double> residual_features(const std::vector<double>& moduli, const std::vector<double>& points,
                                      const std::vector<std::uint32_t>& cells, std::size_t k) {
  const std::size_t n = moduli.size();
  if (points.size() != 3 * n || cells.size() != n)
    throw std::invalid_argument("residual: moduli, points and cells differ in size");
  if (k == 0) throw std::invalid_argument("residual: k must be at least 1");
  if (n >= kNoCell) throw std::invalid_argument("residual: too many coefficients in one band");
  const Grid grid(points, moduli, cells, k);
  // A point that is not finite keeps its modulus (it has no cell, so the detector ignores it).
  std::vector<double> r(moduli);
  const std::size_t m = grid.size();
  const std::size_t blocks = (m + detail::kBlock - 1) / detail::kBlock;
  detail::parallel_for(
      blocks,
      [&](std::size_t b) {
        Nearest best(grid, k);
        const std::size_t end = std::min(m, (b + 1) * detail::kBlock);
        for (std::size_t s = b * detail::kBlock; s < end; ++s) r[grid.index[s]] = grid.f[s] - neighbour_mean(s, grid, best);
      },
      1);
  return r;
}

}  // namespace wm
