// The base frame of shapes with a continuous symmetry: see refine_by_base in wm/normalize.hpp and
// docs/normalize.md "Continuous symmetries: the base frame". Not in the paper (its §4.2 assumes
// distinct principal moments).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>

#include "wm/normalize.hpp"

namespace wm {

namespace {

using V3 = Eigen::Vector3d;
using M3 = Eigen::Matrix3d;

// Relative tolerance for ties among base vertices (radii, angles, harmonic amplitudes): a mark does
// not move them at all; quantization to 14 bits (gltfpack, Draco, KHR_mesh_quantization) moves
// them by ~6·10⁻⁵ of the size, 16 times below it.
constexpr double kTie = 1e-3;
// Eigenvalues of the base vertices' covariance closer than this (relative to the largest) are
// one cluster; the surface's gap_tolerance.
constexpr double kGap = 0.01;
// A third moment of the base vertices below this (relative to λ^{3/2}) leaves the axis sign free.
constexpr double kSkew = 0.02;
constexpr int kMaxHarmonic = 64;
constexpr std::size_t kMaxFrames = 480;

// One component's base vertices in its normalized frame, in increasing vertex index, with their
// valence in M^0 (faces around them).
struct BaseSet {
  std::vector<V3> y;
  std::vector<std::uint32_t> valence;
};

M3 rows(const V3& a, const V3& b, const V3& c) {
  M3 m;
  m.row(0) = a.transpose();
  m.row(1) = b.transpose();
  m.row(2) = c.transpose();
  return m;
}

// A frame with `axis` in row axis_row and e1, e2 in the other two rows, in increasing order.
M3 place(int axis_row, const V3& axis, const V3& e1, const V3& e2) {
  V3 r[3];
  r[axis_row] = axis;
  r[axis_row == 0 ? 1 : 0] = e1;
  r[axis_row == 2 ? 1 : 2] = e2;
  return rows(r[0], r[1], r[2]);
}

// Frames about a fixed axis (unit vector, normalized frame): the first non-zero angular harmonic
// c_m = Σ r_v e^{i m φ_v} of the base vertices about the axis fixes the in-plane axis up to m
// directions 2π/m apart; each is taken with the axis' sign (both when axis_free) and both
// orientations of the second in-plane axis (a mirror). First: the direction nearest the
// lowest-indexed vertex of the largest radius, the axis as given, no mirror.
std::vector<M3> axis_frames(const BaseSet& b, const V3& axis, int axis_row, bool axis_free) {
  V3 ref = axis.unitOrthogonal(), ref2 = axis.cross(ref);
  std::vector<double> r(b.y.size()), phi(b.y.size());
  double rmax = 0, rsum = 0;
  for (std::size_t v = 0; v < b.y.size(); ++v) {
    const double p = b.y[v].dot(ref), q = b.y[v].dot(ref2);
    r[v] = std::hypot(p, q);
    phi[v] = std::atan2(q, p);
    rmax = std::max(rmax, r[v]);
    rsum += r[v];
  }
  if (!(rmax > 0)) return {};
  int m = 0;
  std::complex<double> c;
  for (int k = 1; k <= kMaxHarmonic && m == 0; ++k) {
    c = 0;
    for (std::size_t v = 0; v < r.size(); ++v) c += r[v] * std::polar(1.0, double(k) * phi[v]);
    if (std::abs(c) > kTie * rsum) m = k;
  }
  if (m == 0) return {};  // as round as the surface: no harmonic fixes the rotation
  const double two_pi = 2.0 * std::acos(-1.0), phi0 = std::arg(c) / double(m);
  std::size_t start = 0;
  while (r[start] < (1.0 - kTie) * rmax) ++start;
  const double turns = (phi[start] - phi0) * double(m) / two_pi;
  const int k0 = int(((long long)std::llround(turns) % m + m) % m);
  std::vector<M3> out;
  for (int sa = 1; sa >= (axis_free ? -1 : 1); sa -= 2)
    for (int mirror = 1; mirror >= -1; mirror -= 2)
      for (int j = 0; j < m; ++j) {
        const double a = phi0 + two_pi * double((k0 + j) % m) / double(m);
        const V3 e1 = std::cos(a) * ref + std::sin(a) * ref2, ax = double(sa) * axis;
        out.push_back(place(axis_row, ax, e1, double(mirror) * ax.cross(e1)));
      }
  return out;
}

// An isotropic base (a regular polyhedron): the frames (u1, u2⊥, ±u1×u2⊥) of each vertex u1 of the
// largest radius and the rarest valence among those, with each of its nearest such vertices u2.
std::vector<M3> pair_frames(const BaseSet& b) {
  double rmax = 0;
  for (const V3& y : b.y) rmax = std::max(rmax, y.norm());
  std::vector<std::size_t> outer;
  for (std::size_t v = 0; v < b.y.size(); ++v)
    if (b.y[v].norm() >= (1.0 - kTie) * rmax) outer.push_back(v);
  // The rarest valence (the smaller on a tie) among the outer vertices.
  std::vector<std::uint32_t> vals;
  for (std::size_t v : outer) vals.push_back(b.valence[v]);
  std::sort(vals.begin(), vals.end());
  std::uint32_t best = vals.front();
  std::size_t best_count = b.y.size() + 1;
  for (std::size_t i = 0; i < vals.size();) {
    std::size_t j = i;
    while (j < vals.size() && vals[j] == vals[i]) ++j;
    if (j - i < best_count) best_count = j - i, best = vals[i];
    i = j;
  }
  std::vector<V3> u;
  for (std::size_t v : outer)
    if (b.valence[v] == best) u.push_back(b.y[v].normalized());
  std::vector<M3> out;
  for (std::size_t i = 0; i < u.size(); ++i) {
    double nearest = 4.0;  // the smallest angle to a vertex not on the same line
    for (std::size_t j = 0; j < u.size(); ++j)
      if (j != i && u[i].cross(u[j]).norm() > kTie)
        nearest = std::min(nearest, std::acos(std::clamp(u[i].dot(u[j]), -1.0, 1.0)));
    for (std::size_t j = 0; j < u.size() && nearest < 4.0; ++j) {
      if (j == i || !(u[i].cross(u[j]).norm() > kTie)) continue;
      if (std::acos(std::clamp(u[i].dot(u[j]), -1.0, 1.0)) > nearest + kTie) continue;
      const V3 e2 = (u[j] - u[j].dot(u[i]) * u[i]).normalized();
      out.push_back(rows(u[i], e2, u[i].cross(e2)));
      out.push_back(rows(u[i], e2, -u[i].cross(e2)));
      if (out.size() > kMaxFrames) return {};
    }
  }
  return out;
}

// Three axes: the base vertices' own covariance (unit weights, about the surface's barycentre),
// then as many of its axes as are distinct; the rest as two axes or as a polyhedron.
std::vector<M3> sphere_frames(const BaseSet& b) {
  M3 C = M3::Zero();
  for (const V3& y : b.y) C += y * y.transpose();
  Eigen::SelfAdjointEigenSolver<M3> es(C / double(b.y.size()));
  V3 e[3];
  double lam[3];
  for (int k = 0; k < 3; ++k) e[k] = es.eigenvectors().col(2 - k), lam[k] = es.eigenvalues()[2 - k];
  const double l1 = std::max(lam[0], 1e-300);
  const bool gap01 = (lam[0] - lam[1]) / l1 >= kGap, gap12 = (lam[1] - lam[2]) / l1 >= kGap;
  bool free[3];
  for (int k = 0; k < 3; ++k) {
    double m3 = 0;
    for (const V3& y : b.y) m3 += std::pow(y.dot(e[k]), 3);
    m3 /= double(b.y.size());
    if (m3 < 0) e[k] = -e[k];
    free[k] = std::abs(m3) < kSkew * std::pow(std::max(lam[k], 1e-300), 1.5);
  }
  if (gap01 && gap12) {  // distinct axes: only their free signs remain
    std::vector<M3> out;
    for (int mask = 0; mask < 8; ++mask) {
      if ((mask & 1 && !free[0]) || (mask & 2 && !free[1]) || (mask & 4 && !free[2])) continue;
      out.push_back(rows(mask & 1 ? -e[0] : e[0], mask & 2 ? -e[1] : e[1], mask & 4 ? -e[2] : e[2]));
    }
    return out;
  }
  if (gap01) return axis_frames(b, e[0], 0, free[0]);
  if (gap12) return axis_frames(b, e[2], 2, free[2]);
  return pair_frames(b);
}

// The base vertices of each component, with their valence in M^0.
std::vector<BaseSet> base_sets(const Pose& pose, const std::vector<double>& y,
                               const std::vector<std::uint32_t>& faces) {
  std::vector<std::uint32_t> valence(pose.component.size(), 0);
  for (std::uint32_t v : faces)
    if (v < valence.size()) ++valence[v];
  std::vector<BaseSet> out(pose.components.size());
  for (std::size_t v = 0; v < valence.size(); ++v) {
    const std::uint32_t c = pose.component[v];
    if (valence[v] == 0 || c == kNoComponent || !pose.components[c].quartic_degenerate) continue;
    out[c].y.emplace_back(y[3 * v], y[3 * v + 1], y[3 * v + 2]);
    out[c].valence.push_back(valence[v]);
  }
  return out;
}

// The candidate frames of one component from its base (empty: none found).
std::vector<M3> candidate_frames(const ComponentPose& cp, const BaseSet& b) {
  if (b.y.size() < 3) return {};
  if (cp.cluster[2] == 0) return sphere_frames(b);
  const int axis_row = cp.cluster[1] == 0 ? 2 : 0;
  return axis_frames(b, V3::Unit(axis_row), axis_row, cp.sign_free[std::size_t(axis_row)]);
}

// Records every frame of component c relative to the first and turns its rotation by the first.
void record(ComponentPose& cp, const std::vector<M3>& frames) {
  const M3& F0 = frames.front();
  M3 R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = cp.rotation[std::size_t(3 * i + j)];
  R = F0 * R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) cp.rotation[std::size_t(3 * i + j)] = R(i, j);
  cp.base_frames.clear();
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const M3 rel = f == 0 ? M3::Identity() : M3(frames[f] * F0.transpose());
    std::array<double, 9> a{};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) a[std::size_t(3 * i + j)] = rel(i, j);
    cp.base_frames.push_back(a);
  }
}

// The positions of the refined components turned by their first frame, then their scale refitted
// to the unit cube.
void turn_and_refit(Pose& pose, std::vector<double>& y, const std::vector<std::vector<M3>>& frames) {
  std::vector<double> extent(pose.components.size(), 0.0);
  for (std::size_t v = 0; v < pose.component.size(); ++v) {
    const std::uint32_t c = pose.component[v];
    if (c == kNoComponent || frames[c].empty()) continue;
    const V3 t = frames[c].front() * V3(y[3 * v], y[3 * v + 1], y[3 * v + 2]);
    extent[c] = std::max(extent[c], t.cwiseAbs().maxCoeff());
    for (int k = 0; k < 3; ++k) y[3 * v + std::size_t(k)] = t[k];
  }
  std::vector<double> fit(pose.components.size(), 1.0);
  for (std::size_t c = 0; c < fit.size(); ++c)
    if (extent[c] > 0) fit[c] = 0.5 / extent[c];
  for (std::size_t v = 0; v < pose.component.size(); ++v) {
    const std::uint32_t c = pose.component[v];
    if (c == kNoComponent || frames[c].empty()) continue;
    for (int k = 0; k < 3; ++k) y[3 * v + std::size_t(k)] *= fit[c];
  }
  for (std::size_t c = 0; c < fit.size(); ++c) pose.components[c].scale *= fit[c];
}

}  // namespace

void refine_by_base(Pose& pose, std::vector<double>& positions, const std::vector<std::uint32_t>& base_faces) {
  const std::vector<BaseSet> sets = base_sets(pose, positions, base_faces);
  std::vector<std::vector<M3>> frames(pose.components.size());
  bool any = false;
  for (std::size_t c = 0; c < frames.size(); ++c) {
    if (!pose.components[c].quartic_degenerate) continue;
    frames[c] = candidate_frames(pose.components[c], sets[c]);
    if (frames[c].empty()) continue;
    record(pose.components[c], frames[c]);
    any = true;
  }
  if (any) turn_and_refit(pose, positions, frames);
}

}  // namespace wm
