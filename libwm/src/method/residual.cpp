// The residual feature of the detector (docs/detection.md "Residual feature"): the modulus of a
// coefficient minus the mean modulus of its k nearest application points in other map cells,
// every point tied at the k-th distance included. Exact search on a uniform grid (points sorted
// by grid cell), the 3×3×3 cells around each query first. See wm/detect.hpp.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include "core/parallel.hpp"
#include "wm/detect.hpp"

namespace wm {

namespace {

// Distances within kTieTolerance × the points' extent of the k-th one count as ties (far above
// the rounding of a normalized frame, ~1e-16, far below any real spacing of a mesh's points).
constexpr double kTieTolerance = 1e-9;

// The block searched first around a query's grid cell: the cells within this Chebyshev distance.
constexpr std::int64_t kBlockRadius = 1;

constexpr double kSideFactor = 1.0;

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
    // Points lie on a surface: a grid cell of side kSideFactor·diag·√(k/n) holds about k of them.
    // Only the speed depends on this choice, never the result.
    h_ = finite ? kSideFactor * diag * std::sqrt(double(k) / double(finite)) : 1.0;
    if (!(h_ > 0.0) || !std::isfinite(h_)) h_ = 1.0;
    if (diag / h_ > double(kGridMax)) h_ = diag / double(kGridMax);
    delta_ = kTieTolerance * diag;
    std::vector<std::pair<std::uint64_t, std::uint32_t>> order;
    order.reserve(finite);
    for (std::size_t i = 0; i < n; ++i)
      if (finite3(&points[3 * i])) order.emplace_back(key(coords(&points[3 * i])), static_cast<std::uint32_t>(i));
    std::sort(order.begin(), order.end());
    const std::size_t m = order.size();
    keys_.resize(m);
    index.resize(m);
    for (auto* v : {&x, &y, &z, &f}) v->resize(m);
    cell.resize(m);
    for (std::size_t s = 0; s < m; ++s) {
      const std::uint32_t i = order[s].second;
      keys_[s] = order[s].first;
      index[s] = i;
      x[s] = points[3 * std::size_t(i)];
      y[s] = points[3 * std::size_t(i) + 1];
      z[s] = points[3 * std::size_t(i) + 2];
      f[s] = moduli[i];
      cell[s] = cells[i];
    }
    for (int a = 0; a < 3; ++a) extent_[a] = finite ? cell_coord(hi[a], a) : 0;
    // First sorted point of each column (x, y): at most (2·√(n/k) + 1)² columns.
    const std::size_t ny = std::size_t(extent_[1]) + 1, columns = (std::size_t(extent_[0]) + 1) * ny;
    column_start_.assign(columns + 1, 0);
    for (std::size_t s = 0; s < m; ++s)
      ++column_start_[std::size_t(keys_[s] >> 40) * ny + std::size_t((keys_[s] >> 20) & 0xFFFFF) + 1];
    for (std::size_t c = 0; c < columns; ++c) column_start_[c + 1] += column_start_[c];
  }

  std::size_t size() const { return index.size(); }
  std::array<std::int64_t, 3> coords(const double* p) const {
    return {cell_coord(p[0], 0), cell_coord(p[1], 1), cell_coord(p[2], 2)};
  }
  // The grid cell of sorted point s (from its sort key: the same as coords of its point).
  std::array<std::int64_t, 3> coords_of(std::size_t s) const {
    const std::uint64_t k = keys_[s];
    return {std::int64_t(k >> 40), std::int64_t((k >> 20) & 0xFFFFF), std::int64_t(k & 0xFFFFF)};
  }
  double side() const { return h_; }
  // δ of the tie rule: kTieTolerance × the largest extent of the points.
  double tie_tolerance() const { return delta_; }
  double origin(int a) const { return origin_[a]; }
  std::int64_t extent(int a) const { return extent_[a]; }

  // The run [first, last) of the sorted points in grid cells (gx, gy, z0…z1) (clipped to the grid).
  std::pair<std::size_t, std::size_t> column(std::int64_t gx, std::int64_t gy, std::int64_t z0, std::int64_t z1) const {
    if (gx < 0 || gx > extent_[0] || gy < 0 || gy > extent_[1]) return {0, 0};
    z0 = std::max<std::int64_t>(z0, 0);
    z1 = std::min(z1, extent_[2]);
    if (z0 > z1) return {0, 0};
    const std::size_t c = std::size_t(gx) * (std::size_t(extent_[1]) + 1) + std::size_t(gy);
    std::size_t b = column_start_[c], e = column_start_[c + 1];
    const std::uint64_t first = key({gx, gy, z0}), last = key({gx, gy, z1});
    const auto begin = keys_.begin();
    const auto lo = std::lower_bound(begin + std::ptrdiff_t(b), begin + std::ptrdiff_t(e), first);
    const auto hi = std::upper_bound(lo, begin + std::ptrdiff_t(e), last);
    return {std::size_t(lo - begin), std::size_t(hi - begin)};
  }

  // Squared distance from q to sorted point j (the one formula of the search: ties are decided
  // on these exact numbers).
  double d2(std::size_t j, const double* q) const {
    const double dx = x[j] - q[0], dy = y[j] - q[1], dz = z[j] - q[2];
    return dx * dx + dy * dy + dz * dz;
  }

  // In sorted order: the original index, coordinates (by axis), modulus and map cell of each point.
  std::vector<std::uint32_t> index;
  std::vector<double> x, y, z, f;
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
  double delta_ = 0.0;
  std::int64_t extent_[3] = {0, 0, 0};
  std::vector<std::uint64_t> keys_;
  std::vector<std::size_t> column_start_;
};

// Two doubles, one SSE2 register where there is one: the distances of a block are computed two
// at a time with exactly the operations of Grid::d2 (the same numbers, bit for bit).
typedef double Pair __attribute__((vector_size(16)));

// The sorted points of the grid cells within Chebyshev distance kBlockRadius of one grid cell,
// copied once (coordinates by axis) for all the queries of that cell, which are consecutive in
// sorted order. The query's own column comes first, so that the nearest candidates come early.
class Block {
public:
  // Fills the block around grid cell g unless it holds it already.
  void load(const Grid& grid, const std::array<std::int64_t, 3>& g) {
    if (loaded_ && g == g_) return;
    loaded_ = true;
    g_ = g;
    // The runs of the 3×3 columns (z within kBlockRadius), the query's own column first.
    const std::int64_t b = kBlockRadius;
    std::size_t count = 0, runs = 0;
    runs_[runs++] = grid.column(g[0], g[1], g[2] - b, g[2] + b);
    for (std::int64_t gx = g[0] - b; gx <= g[0] + b; ++gx)
      for (std::int64_t gy = g[1] - b; gy <= g[1] + b; ++gy)
        if (gx != g[0] || gy != g[1]) runs_[runs++] = grid.column(gx, gy, g[2] - b, g[2] + b);
    for (const auto& [first, last] : runs_) count += last - first;
    first_ = runs_[0].first;
    for (auto* v : {&x, &y, &z, &f}) v->resize(count);
    cell.resize(count);
    d2.resize(count + 1);
    std::size_t t = 0;
    for (const auto& [first, last] : runs_)
      for (std::size_t j = first; j < last; ++j, ++t) {
        x[t] = grid.x[j];
        y[t] = grid.y[j];
        z[t] = grid.z[j];
        f[t] = grid.f[j];
        cell[t] = grid.cell[j];
      }
  }
  std::size_t size() const { return f.size(); }
  // The entry of sorted point s, a point of the block's own grid cell.
  std::size_t entry_of(std::size_t s) const { return s - first_; }
  // d2[t] = squared distance from q to entry t (Grid::d2's formula), two entries at a time.
  void distances(const double* q) {
    const std::size_t n = size();
    const Pair qx = {q[0], q[0]}, qy = {q[1], q[1]}, qz = {q[2], q[2]};
    std::size_t t = 0;
    for (; t + 2 <= n; t += 2) {
      Pair px, py, pz;
      std::memcpy(&px, &x[t], sizeof px);
      std::memcpy(&py, &y[t], sizeof py);
      std::memcpy(&pz, &z[t], sizeof pz);
      const Pair dx = px - qx, dy = py - qy, dz = pz - qz;
      const Pair d = dx * dx + dy * dy + dz * dz;
      std::memcpy(&d2[t], &d, sizeof d);
    }
    for (; t < n; ++t) {
      const double dx = x[t] - q[0], dy = y[t] - q[1], dz = z[t] - q[2];
      d2[t] = dx * dx + dy * dy + dz * dz;
    }
  }
  std::vector<double> x, y, z, f;
  std::vector<std::uint32_t> cell;  // map cell
  std::vector<double> d2;           // of the last distances() call

private:
  static constexpr std::size_t kRuns = (2 * kBlockRadius + 1) * (2 * kBlockRadius + 1);
  std::array<std::pair<std::size_t, std::size_t>, kRuns> runs_{};
  bool loaded_ = false;
  std::size_t first_ = 0;
  std::array<std::int64_t, 3> g_{};
};

// The neighbours of one query: the k smallest squared distances of the candidates offered so
// far (increasing), and, for the candidates found beyond the first block, every one (squared
// distance, modulus) that may still lie within δ of the k-th distance. N(i) = every candidate at
// distance ≤ d_k + δ, d_k the k-th smallest: tied points (a regular grid) are all taken, whichever
// of them the last bits of the coordinates put first, so N(i) does not depend on the pose or on
// the order of the points. Buffers are reused across queries.
class Selection {
public:
  Selection(std::size_t k, double delta) : k_(k), delta_(delta), top_(k) {}
  void reset() {
    count_ = 0;
    bound2_ = INFINITY;
    list_.clear();
    near_count_ = 0;
  }
  // The block's candidates (squared distances d2, map cells c; a NaN distance is never a
  // candidate, nor is an entry of map cell `excluded`), as offer() takes them: those within the
  // bound so far are listed (by entry), and enter the k smallest if nearer than the k-th.
  void scan_block(const double* d2, const std::uint32_t* c, std::size_t n, std::uint64_t excluded) {
    near_.resize(n);
    std::uint32_t* near = near_.data();
    std::size_t t = 0, m = 0;
    for (; t < n && count_ < k_; ++t)
      if (d2[t] <= INFINITY && c[t] != excluded) {
        near[m++] = std::uint32_t(t);
        insert(d2[t]);
      }
    settle();
    double worst = count_ == k_ ? top_[k_ - 1] : INFINITY, bound2 = bound2_;
    for (; t < n; ++t) {
      const double d = d2[t];
      if (d <= bound2 && c[t] != excluded) {
        near[m++] = std::uint32_t(t);
        if (d < worst) {
          insert(d);
          settle();
          worst = top_[k_ - 1];
          bound2 = bound2_;
        }
      }
    }
    near_count_ = m;
  }
  // A candidate from beyond the block: listed if it may still be in N(i).
  void offer(double d2, double f) {
    if (d2 > bound2_) return;
    list_.emplace_back(d2, f);
    if (count_ == k_ && d2 >= top_[k_ - 1]) return;
    insert(d2);
    settle();
  }
  // Squared distance beyond which no candidate can enter N(i) any more.
  double bound2() const { return bound2_; }
  // k-th distance + δ (infinite while fewer than k candidates were seen).
  double radius() const { return count_ == k_ ? std::sqrt(top_[k_ - 1]) + delta_ : INFINITY; }
  // Mean modulus of N(i) from the block's entries (when given: the search started from the
  // block) and the listed candidates, summed in increasing order of modulus (the same sum for
  // the same set, whatever the order the candidates came in), into `out`; false if there is no
  // candidate.
  bool mean(const Block* block, const double* d2, double& out) {
    const double b2 = bound2_;
    values_.clear();
    if (block)
      for (std::size_t e = 0; e < near_count_; ++e) {
        const std::uint32_t t = near_[e];
        if (d2[t] <= b2) values_.push_back(block->f[t]);
      }
    for (const auto& [dist2, f] : list_)
      if (dist2 <= b2) values_.push_back(f);
    if (values_.empty()) return false;
    std::sort(values_.begin(), values_.end());
    double sum = 0.0;
    for (double f : values_) sum += f;
    out = sum / double(values_.size());
    return true;
  }

private:
  static double square(double x) { return x * x; }
  void insert(double d2) {
    std::size_t at = count_ < k_ ? count_++ : k_ - 1;
    while (at > 0 && d2 < top_[at - 1]) {
      top_[at] = top_[at - 1];
      --at;
    }
    top_[at] = d2;
  }
  void settle() {
    if (count_ == k_) bound2_ = square(std::sqrt(top_[k_ - 1]) + delta_);
  }
  std::size_t k_, count_ = 0;
  double delta_, bound2_ = INFINITY;
  std::vector<double> top_;
  std::vector<std::pair<double, double>> list_;
  std::vector<std::uint32_t> near_;  // listed entries of the block (the first near_count_)
  std::size_t near_count_ = 0;
  std::vector<double> values_;
};

// Squared distance from v to the interval [a, b].
double gap2(double v, double a, double b) {
  const double d = v < a ? a - v : (v > b ? v - b : 0.0);
  return d * d;
}

// The search state of one query: sorted point s, its coordinates, map cell and grid cell.
struct Query {
  const Grid& grid;
  std::size_t s;
  std::array<double, 3> q;
  std::uint32_t own;
  std::array<std::int64_t, 3> g;

  Query(const Grid& gr, std::size_t sorted)
      : grid(gr),
        s(sorted),
        q{gr.x[sorted], gr.y[sorted], gr.z[sorted]},
        own(gr.cell[sorted]),
        g(gr.coords_of(sorted)) {}
  bool candidate(std::size_t j) const { return j != s && (own == kNoCell || grid.cell[j] != own); }
  // The map cell whose entries are left out: none if the query has none (no entry has 2^32).
  std::uint64_t excluded() const { return own == kNoCell ? std::uint64_t(1) << 32 : own; }
  double lo(int a, std::int64_t c) const { return grid.origin(a) + double(c) * grid.side(); }
  // Distance from q to the outside of the cube of grid cells at Chebyshev distance ≤ r (a side
  // beyond the grid holds no point: it does not count).
  double reach(std::int64_t r) const {
    double out = INFINITY;
    for (int a = 0; a < 3; ++a) {
      if (g[a] - r > 0) out = std::min(out, q[a] - lo(a, g[a] - r));
      if (g[a] + r < grid.extent(a)) out = std::min(out, lo(a, g[a] + r + 1) - q[a]);
    }
    return out;
  }
  // Every nearer candidate has been seen once the radius of N(i) is within reach(r).
  bool done(const Selection& best, std::int64_t r) const {
    const double out = reach(r);
    return out == INFINITY || best.radius() <= out;
  }
};

// Offers the candidates of the grid cells at Chebyshev distance exactly r from the query's
// (cells whose nearest point is beyond the current bound skipped).
void offer_shell(const Query& qu, std::int64_t r, Selection& best) {
  const Grid& grid = qu.grid;
  auto offer_run = [&](std::pair<std::size_t, std::size_t> run) {
    for (std::size_t j = run.first; j < run.second; ++j)
      if (qu.candidate(j)) best.offer(grid.d2(j, qu.q.data()), grid.f[j]);
  };
  const std::array<std::int64_t, 3>& g = qu.g;
  for (std::int64_t x = g[0] - r; x <= g[0] + r; ++x) {
    const double dx2 = gap2(qu.q[0], qu.lo(0, x), qu.lo(0, x + 1));
    for (std::int64_t y = g[1] - r; y <= g[1] + r; ++y) {
      const double dxy2 = dx2 + gap2(qu.q[1], qu.lo(1, y), qu.lo(1, y + 1));
      if (dxy2 > best.bound2()) continue;
      if (std::abs(x - g[0]) == r || std::abs(y - g[1]) == r) {
        offer_run(grid.column(x, y, g[2] - r, g[2] + r));
      } else {
        for (std::int64_t z : {g[2] - r, g[2] + r})
          if (dxy2 + gap2(qu.q[2], qu.lo(2, z), qu.lo(2, z + 1)) <= best.bound2()) offer_run(grid.column(x, y, z, z));
      }
    }
  }
}

// Mean modulus of N(i) for sorted point s (see Selection), 0 if there is no candidate at all:
// 1. the distances to the block around its grid cell (shared by the queries of that cell), its
//    own entry made NaN (no comparison holds), and the k nearest of them;
// 2. if the radius of N(i) reaches beyond the block (a nearer candidate may lie outside), shells
//    of grid cells at Chebyshev distance r = kBlockRadius + 1, … until it does not, or a full
//    scan (which replaces the block) once a shell would cost more than that;
// 3. the mean over the block's entries and the listed candidates within the final bound.
double neighbour_mean(std::size_t s, const Grid& grid, Block& block, Selection& best) {
  const Query qu(grid, s);
  const std::uint64_t excluded = qu.excluded();
  // 1. The block.
  block.load(grid, qu.g);
  block.distances(qu.q.data());
  block.d2[block.entry_of(s)] = std::numeric_limits<double>::quiet_NaN();
  best.reset();
  best.scan_block(block.d2.data(), block.cell.data(), block.size(), excluded);
  // 2. Further shells while a nearer candidate may lie outside.
  bool from_block = true;
  if (best.radius() > qu.reach(kBlockRadius)) {
    const std::int64_t rmax = std::max({grid.extent(0), grid.extent(1), grid.extent(2)});
    for (std::int64_t r = kBlockRadius; !qu.done(best, r) && r < rmax; ++r) {
      if (double(2 * r + 3) * double(2 * r + 3) > double(grid.size())) {
        best.reset();
        from_block = false;
        for (std::size_t j = 0; j < grid.size(); ++j)
          if (qu.candidate(j)) best.offer(grid.d2(j, qu.q.data()), grid.f[j]);
        break;
      }
      offer_shell(qu, r + 1, best);
    }
  }
  // 3. The mean.
  double mean = 0.0;
  return best.mean(from_block ? &block : nullptr, block.d2.data(), mean) ? mean : 0.0;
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
        Selection best(k, grid.tie_tolerance());
        Block block;
        const std::size_t end = std::min(m, (b + 1) * detail::kBlock);
        for (std::size_t s = b * detail::kBlock; s < end; ++s)
          r[grid.index[s]] = grid.f[s] - neighbour_mean(s, grid, block, best);
      },
      1);
  return r;
}

}  // namespace wm
