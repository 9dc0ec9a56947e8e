// Pose normalization; see wm/normalize.hpp for the equations and docs/normalize.md for the
// fourth-moment refinement of degenerate clusters.
#include "wm/normalize.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "core/parallel.hpp"
#include "wm/error.hpp"

namespace wm {

namespace {

using V3 = Eigen::Vector3d;
using M3 = Eigen::Matrix3d;

V3 at(const std::vector<double>& p, std::uint32_t v) { return V3(p[3 * v], p[3 * v + 1], p[3 * v + 2]); }

// Per component sums are accumulated face by face in face order: sequential and O(F), which is
// a few milliseconds for a million faces, and deterministic.
struct Acc {
  double area = 0;
  V3 first = V3::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  V3 third = V3::Zero();
  V3 fourth = V3::Zero();
  double extent = 0;
};

// ---- the fourth-moment tensor ---------------------------------------------------------------

// The 15 unique entries of a symmetric 3×3×3×3 tensor (a ≤ b ≤ c ≤ d) and how often each occurs
// among the 81 (4!/multiplicities).
constexpr int kTuple[15][4] = {{0, 0, 0, 0}, {0, 0, 0, 1}, {0, 0, 0, 2}, {0, 0, 1, 1}, {0, 0, 1, 2},
                               {0, 0, 2, 2}, {0, 1, 1, 1}, {0, 1, 1, 2}, {0, 1, 2, 2}, {0, 2, 2, 2},
                               {1, 1, 1, 1}, {1, 1, 1, 2}, {1, 1, 2, 2}, {1, 2, 2, 2}, {2, 2, 2, 2}};
constexpr double kMult[15] = {1, 4, 4, 6, 12, 6, 4, 12, 12, 4, 1, 4, 6, 4, 1};
using Sym4 = std::array<double, 15>;
using Full4 = std::array<double, 81>;  // index 27a + 9b + 3c + d

int unique_index(int a, int b, int c, int d) {
  int s[4] = {a, b, c, d};
  std::sort(s, s + 4);
  for (int e = 0; e < 15; ++e)
    if (kTuple[e][0] == s[0] && kTuple[e][1] == s[1] && kTuple[e][2] == s[2] && kTuple[e][3] == s[3]) return e;
  return -1;  // unreachable
}

Full4 to_full(const Sym4& u) {
  Full4 t{};
  for (int i = 0; i < 81; ++i)
    t[std::size_t(i)] = u[std::size_t(unique_index(i / 27, (i / 9) % 3, (i / 3) % 3, i % 3))];
  return t;
}

double t4(const Full4& t, int a, int b, int c, int d) { return t[std::size_t(27 * a + 9 * b + 3 * c + d)]; }

// ∫ (v·z)⁴ dA from the unique entries.
double quartic_along(const Sym4& u, const V3& v) {
  double s = 0;
  for (int e = 0; e < 15; ++e)
    s += kMult[e] * u[std::size_t(e)] * v[kTuple[e][0]] * v[kTuple[e][1]] * v[kTuple[e][2]] * v[kTuple[e][3]];
  return s;
}

// The tensor in the frame whose rows are Q's rows: T'_abcd = Σ Q_ai Q_bj Q_ck Q_dl T_ijkl, one mode
// at a time.
Full4 rotate(const Full4& t, const M3& Q) {
  Full4 a = t, b{};
  const int stride[4] = {27, 9, 3, 1};
  for (int m = 0; m < 4; ++m) {
    b.fill(0.0);
    for (int i = 0; i < 81; ++i) {
      int x = (i / stride[m]) % 3;
      for (int y = 0; y < 3; ++y) b[std::size_t(i + (y - x) * stride[m])] += Q(y, x) * a[std::size_t(i)];
    }
    a = b;
  }
  return a;
}

// Adds a_T·(1/a_T)∫_T z⊗z⊗z⊗z dA. About the centroid g, with d_i = p_i − g (Σ d_i = 0) and
// w = Σ λ_i d_i: E[w⊗w] = Q2/12, E[w⊗w⊗w] = K3/30, E[w⁴] = Sym(Q2⊗Q2)/120 + Q4/60
// (Q2 = Σ d_i d_iᵀ, K3 = Σ d_i^⊗3, Q4 = Σ d_i^⊗4), from (A/15)·h4 written in power sums:
// h4 = (P1⁴ + 6P1²P2 + 3P2² + 8P1P3 + 6P4)/24 with P1 = 0.
void add_moment4(const V3& p, const V3& q, const V3& r, double area, Sym4& out) {
  const V3 g = (p + q + r) / 3.0;
  const V3 d[3] = {p - g, q - g, r - g};
  const M3 Q2 = d[0] * d[0].transpose() + d[1] * d[1].transpose() + d[2] * d[2].transpose();
  const M3 M = Q2 / 12.0;
  auto K = [&](int a, int b, int c) {
    return d[0][a] * d[0][b] * d[0][c] + d[1][a] * d[1][b] * d[1][c] + d[2][a] * d[2][b] * d[2][c];
  };
  for (int e = 0; e < 15; ++e) {
    const int a = kTuple[e][0], b = kTuple[e][1], c = kTuple[e][2], f = kTuple[e][3];
    double q4 = 0;
    for (const V3& v : d) q4 += v[a] * v[b] * v[c] * v[f];
    double val = g[a] * g[b] * g[c] * g[f];
    val += g[a] * g[b] * M(c, f) + g[a] * g[c] * M(b, f) + g[a] * g[f] * M(b, c) + g[b] * g[c] * M(a, f) +
           g[b] * g[f] * M(a, c) + g[c] * g[f] * M(a, b);
    val += (g[a] * K(b, c, f) + g[b] * K(a, c, f) + g[c] * K(a, b, f) + g[f] * K(a, b, c)) / 30.0;
    val += (Q2(a, b) * Q2(c, f) + Q2(a, c) * Q2(b, f) + Q2(a, f) * Q2(b, c)) / 360.0 + q4 / 60.0;
    out[std::size_t(e)] += area * val;
  }
}

// Σ_{a+b+c=4} x^a y^b z^c.
double h4(double x, double y, double z) {
  double x2 = x * x, y2 = y * y, z2 = z * z;
  return x2 * x2 + y2 * y2 + z2 * z2 + x2 * x * (y + z) + y2 * y * (x + z) + z2 * z * (x + y) + x2 * y2 + x2 * z2 +
         y2 * z2 + x * y * z * (x + y + z);
}

// ---- rotation inside a cluster ---------------------------------------------------------------

struct ClusterFrame {
  M3 Q = M3::Identity();  // rows: the new axes in the PCA frame
  bool degenerate = false;
};

// Two axes i, j: F(θ) = Σ ∫ u⁴ over u = c z_i + s z_j, v = −s z_i + c z_j is, exactly,
// N − P/4 − Q + (P/4 − Q)·cos 4θ − S·sin 4θ with P = ∫(z_j² − z_i²)², Q = ∫z_i²z_j²,
// S = ∫z_i z_j (z_j² − z_i²), N = ∫(z_i² + z_j²)²: its maximum is closed form, its curvature
// there 16·amplitude.
ClusterFrame refine_pair(const Sym4& u, int i, int j, double tol) {
  const Full4 t = to_full(u);
  const double Tiiii = t4(t, i, i, i, i), Tiiij = t4(t, i, i, i, j), Tiijj = t4(t, i, i, j, j),
               Tijjj = t4(t, i, j, j, j), Tjjjj = t4(t, j, j, j, j);
  const double P = Tiiii - 2 * Tiijj + Tjjjj, S = Tijjj - Tiiij, N = Tiiii + 2 * Tiijj + Tjjjj;
  const double A = P / 4 - Tiijj, B = -S;
  ClusterFrame out;
  if (!(16.0 * std::hypot(A, B) >= tol * N)) {
    out.degenerate = true;  // a round section: keep the PCA axes
    return out;
  }
  const double th = std::atan2(B, A) / 4.0, c = std::cos(th), s = std::sin(th);
  out.Q(i, i) = c;
  out.Q(i, j) = s;
  out.Q(j, i) = -s;
  out.Q(j, j) = c;
  return out;
}

// Σ_k T'_kkkk, its gradient and Hessian with respect to ω, where the frame's axes e_k become
// exp([ω]×)·e_k (second-order expansion, exact at ω = 0):
//   g = 4 Σ_k e_k × t_k,   H = 2 Σ_k [e_k t_kᵀ + t_k e_kᵀ − 2 T'_kkkk I + 6 [e_k]×ᵀ M_k [e_k]×],
// with t_k = T'_kkk·, M_k = T'_kk··.
void local_model(const Full4& tc, double& value, V3& g, M3& H) {
  value = 0;
  g.setZero();
  H.setZero();
  for (int k = 0; k < 3; ++k) {
    V3 e = V3::Unit(k), tk;
    M3 Mk, X;
    for (int a = 0; a < 3; ++a) {
      tk[a] = t4(tc, k, k, k, a);
      for (int b = 0; b < 3; ++b) Mk(a, b) = t4(tc, k, k, a, b);
    }
    X << 0, -e[2], e[1], e[2], 0, -e[0], -e[1], e[0], 0;
    const double tkkkk = t4(tc, k, k, k, k);
    value += tkkkk;
    g += 4.0 * e.cross(tk);
    H += 2.0 * (e * tk.transpose() + tk * e.transpose() - 2.0 * tkkkk * M3::Identity() + 6.0 * X.transpose() * Mk * X);
  }
}

double frame_quartic(const Sym4& u, const M3& Q) {
  return quartic_along(u, Q.row(0).transpose()) + quartic_along(u, Q.row(1).transpose()) +
         quartic_along(u, Q.row(2).transpose());
}

struct Extremum {
  M3 Q;
  double value = 0;
  V3 curvature = V3::Zero();  // eigenvalues of −sign·H: ≥ 0 at a strict extremum, increasing
};

// Newton ascent of sign·F on SO(3) from Q, with the Hessian's eigenvalues replaced by their
// magnitudes (so every step goes uphill) and a halving line search; converges to roundoff.
Extremum polish(const Full4& t, const Sym4& u, M3 Q, double sign, double N) {
  const double floor = 1e-9 * N;
  for (int iter = 0; iter < 60; ++iter) {
    double value;
    V3 g;
    M3 H;
    local_model(rotate(t, Q), value, g, H);
    Eigen::SelfAdjointEigenSolver<M3> es(sign * H);
    V3 coeff = es.eigenvectors().transpose() * (sign * g);
    for (int i = 0; i < 3; ++i) coeff[i] /= std::max(std::abs(es.eigenvalues()[i]), floor);
    V3 step = es.eigenvectors() * coeff;
    if (step.norm() > 0.3) step *= 0.3 / step.norm();
    if (!(step.norm() > 1e-15)) break;
    const double phi = sign * value;
    bool accepted = false;
    for (int half = 0; half < 40 && !accepted; ++half, step *= 0.5) {
      M3 E = Eigen::AngleAxisd(step.norm(), step.normalized()).toRotationMatrix();
      M3 Qn = E.transpose() * Q;
      if (sign * frame_quartic(u, Qn) >= phi - 1e-15 * N) {
        Q = Qn;
        accepted = true;
      }
    }
    if (!accepted || step.norm() < 1e-14) break;
  }
  Extremum out;
  out.Q = Q;
  double value;
  V3 g;
  M3 H;
  local_model(rotate(t, Q), value, g, H);
  out.value = value;
  out.curvature = Eigen::SelfAdjointEigenSolver<M3>(-sign * H).eigenvalues();
  return out;
}

// Three axes: F over all of SO(3). F is invariant under the 24 rotations of the cube group
// applied to the frame (they permute and flip its axes), so a grid over that group's fundamental
// zone in Rodrigues space (|ρ_k| ≤ √2 − 1, Σ|ρ_k| ≤ 1; 1,300 rotations about 10° apart) sees every
// basin; the best few grid points for the maximum and for the minimum are polished. F's mean
// over SO(3) is 3N/5 (N = ∫|z|⁴): the extremum farther from it is kept. (For a cube's surface F
// is largest for the frame turned 180° about a body diagonal, a frame four times ambiguous even
// up to signed permutations; its smallest value is the cube's own frame.)
ClusterFrame refine_triple(const Sym4& u, double tol) {
  const Full4 t = to_full(u);
  const double N = u[0] + u[10] + u[14] + 2.0 * (u[3] + u[5] + u[12]);
  struct Sample {
    double value;
    int index;
  };
  std::vector<Sample> samples;
  std::vector<M3> grid;
  const int n = 5;
  const double h = std::sqrt(2.0) - 1.0;
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j)
      for (int k = -n; k <= n; ++k) {
        V3 rho = h / n * V3(i, j, k);
        if (rho.lpNorm<1>() > 1.0 + 1e-12) continue;
        M3 Q = Eigen::Quaterniond(1.0, rho[0], rho[1], rho[2]).normalized().toRotationMatrix();
        samples.push_back({frame_quartic(u, Q), int(grid.size())});
        grid.push_back(Q);
      }
  // Best grid points first; ties by grid order, so the choice is deterministic.
  std::stable_sort(samples.begin(), samples.end(), [](const Sample& a, const Sample& b) { return a.value > b.value; });
  const int kStarts = 3;
  Extremum best[2];
  for (int side = 0; side < 2; ++side) {
    const double sign = side == 0 ? 1.0 : -1.0;
    for (int s = 0; s < kStarts; ++s) {
      const Sample& start = side == 0 ? samples[std::size_t(s)] : samples[samples.size() - 1 - std::size_t(s)];
      Extremum e = polish(t, u, grid[std::size_t(start.index)], sign, N);
      if (s == 0 || sign * e.value > sign * best[side].value) best[side] = e;
    }
  }
  const double mean = 0.6 * N;
  const Extremum& chosen = best[0].value - mean >= mean - best[1].value ? best[0] : best[1];
  ClusterFrame out;
  if (!(chosen.curvature[2] >= tol * N)) {
    out.degenerate = true;  // F is flat: a sphere; keep the PCA axes
    return out;
  }
  out.Q = chosen.Q;
  out.degenerate = !(chosen.curvature[0] >= tol * N);  // fixed only in part (an axisymmetric quartic)
  return out;
}

}  // namespace

std::array<double, 15> triangle_moment4(const std::array<double, 3>& p, const std::array<double, 3>& q,
                                        const std::array<double, 3>& r) {
  V3 a(p[0], p[1], p[2]), b(q[0], q[1], q[2]), c(r[0], r[1], r[2]);
  Sym4 out{};
  add_moment4(a, b, c, 0.5 * (b - a).cross(c - a).norm(), out);
  return out;
}

namespace {

// The moments of one pose computation: per component accumulators, the rotation being built, and
// the component of each face.
struct PoseWork {
  const Mesh& mesh;
  const NormalizeOptions& options;
  Pose& pose;
  std::vector<Acc> acc;
  std::vector<Eigen::Matrix3d> R;
  std::uint32_t face_comp(std::size_t f) const { return pose.component[mesh.faces[3 * f]]; }
  V3 corner(std::size_t f, int k) const { return at(mesh.positions, mesh.faces[3 * f + std::size_t(k)]); }
};

// Pass 1: area and area-weighted barycentre of each component.
void area_and_barycentre(PoseWork& pw, const std::string& file) {
  for (std::size_t f = 0; f < pw.mesh.num_faces(); ++f) {
    V3 p = pw.corner(f, 0), q = pw.corner(f, 1), r = pw.corner(f, 2);
    double a = 0.5 * (q - p).cross(r - p).norm();
    Acc& c = pw.acc[pw.face_comp(f)];
    c.area += a;
    c.first += a * (p + q + r) / 3.0;
    pw.pose.components[pw.face_comp(f)].faces++;
  }
  for (std::uint32_t c = 0; c < pw.acc.size(); ++c) {
    if (!(pw.acc[c].area > 0))
      throw InputError(file, "component " + std::to_string(c), "zero surface area: its pose is undefined");
    pw.acc[c].first /= pw.acc[c].area;
  }
}

// Pass 2: continuous covariance about the barycentre (centred first, docs/algorithms.md §3.1).
void covariance(PoseWork& pw) {
  for (std::size_t f = 0; f < pw.mesh.num_faces(); ++f) {
    Acc& c = pw.acc[pw.face_comp(f)];
    V3 p = pw.corner(f, 0) - c.first, q = pw.corner(f, 1) - c.first, r = pw.corner(f, 2) - c.first;
    double a = 0.5 * (q - p).cross(r - p).norm();
    V3 s = p + q + r;
    c.second += (a / 12.0) * (p * p.transpose() + q * q.transpose() + r * r.transpose() + s * s.transpose());
  }
}

// Eigen-decomposition of each covariance: axes by decreasing eigenvalue, and the clusters of
// eigenvalues too close to tell apart. True if some component has such a cluster.
bool principal_axes(PoseWork& pw) {
  bool any_cluster = false;
  for (std::uint32_t c = 0; c < pw.acc.size(); ++c) {
    Eigen::Matrix3d C = pw.acc[c].second / pw.acc[c].area;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    ComponentPose& cp = pw.pose.components[c];
    for (int k = 0; k < 3; ++k) {
      cp.eigenvalues[std::size_t(k)] = es.eigenvalues()[2 - k];
      pw.R[c].row(k) = es.eigenvectors().col(2 - k).transpose();
    }
    double l1 = std::max(cp.eigenvalues[0], 1e-300);
    for (int k = 1; k < 3; ++k) {
      bool joined =
          (cp.eigenvalues[std::size_t(k - 1)] - cp.eigenvalues[std::size_t(k)]) / l1 < pw.options.gap_tolerance;
      cp.cluster[std::size_t(k)] = joined ? cp.cluster[std::size_t(k - 1)] : std::uint8_t(k);
      cp.tie[std::size_t(k)] = cp.cluster[std::size_t(k)];  // provisional; split below by the quartic
      if (joined) cp.axes_unstable = any_cluster = true;
    }
  }
  return any_cluster;
}

// The rotation inside a degenerate cluster from the fourth-moment tensor u (PCA frame, per unit
// area), and the order of its axes by decreasing fourth moment; ties (relative difference below
// quartic_tolerance) are interchangeable.
void refine_cluster(ComponentPose& cp, const Sym4& u, const NormalizeOptions& options, Eigen::Matrix3d& R) {
  ClusterFrame cf;
  if (cp.cluster[2] == 0) cf = refine_triple(u, options.quartic_tolerance);
  else
    cf = cp.cluster[1] == 0 ? refine_pair(u, 0, 1, options.quartic_tolerance)
                            : refine_pair(u, 1, 2, options.quartic_tolerance);
  cp.quartic_degenerate = cf.degenerate;
  double q4[3];
  for (int k = 0; k < 3; ++k) q4[k] = quartic_along(u, cf.Q.row(k).transpose());
  int order[3] = {0, 1, 2};
  const int lo = cp.cluster[2] == 0 || cp.cluster[1] == 0 ? 0 : 1, hi = cp.cluster[2] == 2 ? 1 : 2;
  std::stable_sort(order + lo, order + hi + 1, [&](int a, int b) { return q4[a] > q4[b]; });
  M3 Qs;
  for (int k = 0; k < 3; ++k) Qs.row(k) = cf.Q.row(order[k]);
  for (int k = lo + 1; k <= hi; ++k) {
    double x = q4[order[k - 1]], y = q4[order[k]];
    cp.tie[std::size_t(k)] =
        x - y <= options.quartic_tolerance * std::max(x, y) ? cp.tie[std::size_t(k - 1)] : std::uint8_t(k);
  }
  R = Qs * R;
}

// Pass 2b, only for components with a degenerate cluster: the fourth-moment tensor in the PCA
// frame, then each cluster refined by it.
void refine_clusters(PoseWork& pw) {
  const std::size_t count = pw.acc.size();
  std::vector<Sym4> m4(count, Sym4{});
  for (std::size_t f = 0; f < pw.mesh.num_faces(); ++f) {
    std::uint32_t ci = pw.face_comp(f);
    if (!pw.pose.components[ci].axes_unstable) continue;
    const Acc& c = pw.acc[ci];
    const Eigen::Matrix3d& R = pw.R[ci];
    V3 p = R * (pw.corner(f, 0) - c.first), q = R * (pw.corner(f, 1) - c.first), r = R * (pw.corner(f, 2) - c.first);
    add_moment4(p, q, r, 0.5 * (q - p).cross(r - p).norm(), m4[ci]);
  }
  for (std::uint32_t c = 0; c < count; ++c) {
    ComponentPose& cp = pw.pose.components[c];
    if (!cp.axes_unstable) continue;
    Sym4 u = m4[c];
    for (double& x : u) x /= pw.acc[c].area;
    refine_cluster(cp, u, pw.options, pw.R[c]);
  }
}

// Pass 3: exact third and fourth moments along each axis: ∫u³ over a triangle =
// (A/10)(Σu_i³ + Σ_{i≠j}u_i²u_j + u1u2u3), ∫u⁴ = (A/15)·h4(u1, u2, u3); then each axis turned
// so that its third moment is positive, with the skewness and kurtosis reported.
void orient_by_third_moment(PoseWork& pw) {
  for (std::size_t f = 0; f < pw.mesh.num_faces(); ++f) {
    std::uint32_t ci = pw.face_comp(f);
    Acc& c = pw.acc[ci];
    V3 p = pw.corner(f, 0) - c.first, q = pw.corner(f, 1) - c.first, r = pw.corner(f, 2) - c.first;
    double a = 0.5 * (q - p).cross(r - p).norm();
    V3 u1 = pw.R[ci] * p, u2 = pw.R[ci] * q, u3 = pw.R[ci] * r;
    for (int k = 0; k < 3; ++k) {
      double x = u1[k], y = u2[k], z = u3[k];
      double s = x * x * x + y * y * y + z * z * z + x * x * (y + z) + y * y * (x + z) + z * z * (x + y) + x * y * z;
      c.third[k] += a / 10.0 * s;
      c.fourth[k] += a / 15.0 * h4(x, y, z);
    }
  }
  for (std::uint32_t c = 0; c < pw.acc.size(); ++c) {
    ComponentPose& cp = pw.pose.components[c];
    const Acc& ac = pw.acc[c];
    for (int k = 0; k < 3; ++k) {
      const std::size_t ks = std::size_t(k);
      double m3 = ac.third[k] / ac.area;
      if (m3 < 0) pw.R[c].row(k) *= -1.0;
      double lam = std::max(cp.eigenvalues[ks], 1e-300);
      cp.skewness[ks] = std::abs(m3) / std::pow(lam, 1.5);
      cp.kurtosis[ks] = ac.fourth[k] / ac.area / (lam * lam);
      cp.sign_free[ks] = cp.skewness[ks] < pw.options.skew_tolerance;
      if (cp.sign_free[ks]) cp.sign_unstable = true;
    }
    for (int i = 0; i < 3; ++i) {
      cp.centre[std::size_t(i)] = ac.first[i];
      for (int j = 0; j < 3; ++j) cp.rotation[std::size_t(3 * i + j)] = pw.R[c](i, j);
    }
    cp.area = ac.area;
  }
}

// Uniform scale: the largest |y_ik| over the component's vertices maps to 1/2.
void uniform_scale(PoseWork& pw) {
  for (std::size_t v = 0; v < pw.mesh.num_vertices(); ++v) {
    std::uint32_t c = pw.pose.component[v];
    if (c == kNoComponent) continue;
    V3 y = pw.R[c] * (at(pw.mesh.positions, std::uint32_t(v)) - pw.acc[c].first);
    pw.acc[c].extent = std::max(pw.acc[c].extent, y.cwiseAbs().maxCoeff());
    pw.pose.components[c].vertices++;
  }
  for (std::uint32_t c = 0; c < pw.acc.size(); ++c) pw.pose.components[c].scale = 1.0 / (2.0 * pw.acc[c].extent);
}

}  // namespace

Pose compute_pose(const Mesh& mesh, const NormalizeOptions& options, const std::string& file) {
  Pose pose;
  std::uint32_t count = 0;
  pose.component = vertex_components(mesh, &count);
  pose.components.resize(count);
  PoseWork pw{mesh, options, pose, std::vector<Acc>(count), std::vector<Eigen::Matrix3d>(count)};
  area_and_barycentre(pw, file);
  covariance(pw);
  if (principal_axes(pw)) refine_clusters(pw);
  orient_by_third_moment(pw);
  uniform_scale(pw);
  return pose;
}

std::vector<std::array<double, 9>> frame_variants(const ComponentPose& pose) {
  if (!pose.base_frames.empty()) return pose.base_frames;
  std::vector<std::array<double, 9>> out;
  int perm[3] = {0, 1, 2};
  do {
    bool ok = true;
    for (int k = 0; k < 3; ++k) ok = ok && pose.tie[std::size_t(perm[k])] == pose.tie[std::size_t(k)];
    if (!ok) continue;
    for (int mask = 0; mask < 8; ++mask) {
      bool allowed = true;
      for (int k = 0; k < 3; ++k)
        if ((mask >> k & 1) && !pose.sign_free[std::size_t(perm[k])]) allowed = false;
      if (!allowed) continue;
      std::array<double, 9> P{};
      for (int k = 0; k < 3; ++k) P[std::size_t(3 * k + perm[k])] = (mask >> k & 1) ? -1.0 : 1.0;
      out.push_back(P);
    }
  } while (std::next_permutation(perm, perm + 3));
  return out;
}

std::vector<double> apply_pose(const Pose& pose, const std::vector<double>& x) {
  std::vector<double> y(x);
  detail::parallel_for(pose.component.size(), [&](std::size_t v) {
    std::uint32_t c = pose.component[v];
    if (c == kNoComponent) return;
    const ComponentPose& cp = pose.components[c];
    double d[3] = {x[3 * v] - cp.centre[0], x[3 * v + 1] - cp.centre[1], x[3 * v + 2] - cp.centre[2]};
    for (int i = 0; i < 3; ++i)
      y[3 * v + i] =
          cp.scale * (cp.rotation[3 * i] * d[0] + cp.rotation[3 * i + 1] * d[1] + cp.rotation[3 * i + 2] * d[2]);
  });
  return y;
}

std::vector<double> apply_inverse_pose(const Pose& pose, const std::vector<double>& y) {
  std::vector<double> x(y);
  detail::parallel_for(pose.component.size(), [&](std::size_t v) {
    std::uint32_t c = pose.component[v];
    if (c == kNoComponent) return;
    const ComponentPose& cp = pose.components[c];
    const double* q = &y[3 * v];
    for (int j = 0; j < 3; ++j)
      x[3 * v + j] =
          (cp.rotation[j] * q[0] + cp.rotation[3 + j] * q[1] + cp.rotation[6 + j] * q[2]) / cp.scale + cp.centre[j];
  });
  return x;
}

}  // namespace wm
