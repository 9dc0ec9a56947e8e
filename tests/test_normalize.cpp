// Pose normalization (docs/design.md §4): invariance to similarity transforms and to vertex/face
// order, exact inverse, the formulas against closed forms and quadrature, and the fourth-moment
// frame of shapes with equal eigenvalues (cube, square prism, sphere) with its variants.
#include <doctest/doctest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "test_support.hpp"
#include "wm/document.hpp"
#include "wm/error.hpp"
#include "wm/normalize.hpp"
#include "wm/subdivide.hpp"
#include "wm/threads.hpp"
#include "wm/wmc.hpp"

namespace {

// An asymmetric closed shape: a displaced, subdivided icosahedron (all skewnesses well away
// from zero, distinct eigenvalues), so that the frame is well defined.
wm::Mesh lumpy() {
  wm::Mesh m = wmtest::icosahedron();
  m = wmtest::subdivide_midpoint_simple(wmtest::subdivide_midpoint_simple(m));
  for (std::size_t v = 0; v < m.num_vertices(); ++v) {
    double* p = &m.positions[3 * v];
    double r = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    double x = p[0] / r, y = p[1] / r, z = p[2] / r;
    double f = (1.0 + 0.3 * x + 0.4 * x * x * x + 0.25 * y * y * y + 0.2 * z * z * z + 0.1 * x * y + 0.15 * y * z) / r;
    p[0] *= 2.0 * f;
    p[1] *= 1.3 * f;
    p[2] *= 0.7 * f;
  }
  return m;
}

Eigen::Matrix3d random_rotation(wmtest::Rng& rng) {
  Eigen::Quaterniond q(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5);
  return q.normalized().toRotationMatrix();
}

wm::Mesh similarity(const wm::Mesh& m, const Eigen::Matrix3d& R, double s, const Eigen::Vector3d& t) {
  wm::Mesh o = m;
  for (std::size_t v = 0; v < m.num_vertices(); ++v) {
    Eigen::Vector3d p(m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]);
    Eigen::Vector3d q = s * (R * p) + t;
    for (int k = 0; k < 3; ++k) o.positions[3 * v + k] = q[k];
  }
  return o;
}

// Shuffles vertices and faces and rotates corners; perm[new] = old vertex.
wm::Mesh shuffle(const wm::Mesh& m, wmtest::Rng& rng, std::vector<std::uint32_t>& perm) {
  return wmtest::shuffled(m, rng, &perm);
}

// A random rotation, uniform scale in [0.01, 100.01) and translation in [-500, 500)³, then a
// vertex/face shuffle; perm[new] = old vertex.
wm::Mesh randomly_moved(const wm::Mesh& m, wmtest::Rng& rng, std::vector<std::uint32_t>& perm) {
  Eigen::Matrix3d R = random_rotation(rng);
  double s = 0.01 + 100.0 * rng.uniform();
  Eigen::Vector3d t(1000 * (rng.uniform() - 0.5), 1000 * (rng.uniform() - 0.5), 1000 * (rng.uniform() - 0.5));
  return shuffle(similarity(m, R, s, t), rng, perm);
}

double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

}  // namespace

TEST_CASE("normalize: barycentre and covariance of a unit square are the closed forms") {
  wm::Mesh sq = wmtest::grid_patch(1);  // [0,1]² in z = 0, two triangles
  wm::Pose pose = wm::compute_pose(sq);
  REQUIRE(pose.components.size() == 1);
  const auto& c = pose.components[0];
  CHECK(c.area == doctest::Approx(1.0).epsilon(1e-15));
  CHECK(c.centre[0] == doctest::Approx(0.5).epsilon(1e-15));
  CHECK(c.centre[1] == doctest::Approx(0.5).epsilon(1e-15));
  CHECK(c.centre[2] == doctest::Approx(0.0));
  // ∫(x−½)² over the unit square = 1/12 on both in-plane axes, 0 across.
  CHECK(c.eigenvalues[0] == doctest::Approx(1.0 / 12).epsilon(1e-12));
  CHECK(c.eigenvalues[1] == doctest::Approx(1.0 / 12).epsilon(1e-12));
  CHECK(std::abs(c.eigenvalues[2]) < 1e-15);
  CHECK(c.axes_unstable);  // a square has no preferred in-plane axis, and says so
}

TEST_CASE("normalize: the barycentre is area-weighted, not vertex-weighted (eq. 5 with 1/A)") {
  // A unit square whose right half is split into many small triangles: the vertex mean moves
  // right, the area-weighted barycentre stays at the centre.
  wm::Mesh m = wmtest::grid_patch(8);
  wm::Mesh dense = m;
  for (int j = 0; j < 3; ++j) dense = wmtest::subdivide_midpoint_simple(dense);
  wm::Pose pose = wm::compute_pose(dense);
  CHECK(pose.components[0].centre[0] == doctest::Approx(0.5).epsilon(1e-14));
  CHECK(pose.components[0].centre[1] == doctest::Approx(0.5).epsilon(1e-14));
}

TEST_CASE("normalize: the result fits the unit cube centred at the barycentre") {
  wm::Mesh m = lumpy();
  wm::Pose pose = wm::compute_pose(m);
  auto y = wm::apply_pose(pose, m.positions);
  double ext = 0;
  for (double v : y) ext = std::max(ext, std::abs(v));
  CHECK(ext == doctest::Approx(0.5).epsilon(1e-15));
  // Barycentre of the normalized mesh is the origin and its covariance is diagonal, decreasing.
  wm::Mesh n = m;
  n.positions = y;
  wm::Pose p2 = wm::compute_pose(n);
  for (int k = 0; k < 3; ++k) CHECK(std::abs(p2.components[0].centre[k]) < 1e-15);
  for (int i = 0; i < 3; ++i)
    CHECK(std::abs(std::abs(p2.components[0].rotation[4 * i]) - 1.0) < 1e-12);  // identity up to nothing
  CHECK(p2.components[0].eigenvalues[0] > p2.components[0].eigenvalues[1]);
  CHECK(p2.components[0].eigenvalues[1] > p2.components[0].eigenvalues[2]);
  CHECK_FALSE(p2.components[0].sign_unstable);
}

TEST_CASE("normalize: invariant to rotation, translation, uniform scale, and vertex/face order") {
  wm::Mesh m = lumpy();
  wm::Pose p0 = wm::compute_pose(m);
  CHECK_FALSE(p0.components[0].sign_unstable);
  CHECK_FALSE(p0.components[0].axes_unstable);
  auto y0 = wm::apply_pose(p0, m.positions);
  wmtest::Rng rng(20041022);
  for (int trial = 0; trial < 10; ++trial) {
    std::vector<std::uint32_t> perm;
    wm::Mesh moved = randomly_moved(m, rng, perm);
    wm::Pose p = wm::compute_pose(moved);
    auto y = wm::apply_pose(p, moved.positions);
    double worst = 0;
    for (std::size_t i = 0; i < perm.size(); ++i)
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(y[3 * i + k] - y0[3 * perm[i] + k]));
    CAPTURE(trial);
    CHECK(worst < 1e-9);
  }
}

TEST_CASE("normalize: mirror images normalize to the same frame (signs from the third moment)") {
  wm::Mesh m = lumpy();
  wm::Mesh mirror = m;
  for (std::size_t v = 0; v < m.num_vertices(); ++v) mirror.positions[3 * v] *= -1;
  auto y0 = wm::apply_pose(wm::compute_pose(m), m.positions);
  auto y1 = wm::apply_pose(wm::compute_pose(mirror), mirror.positions);
  CHECK(max_abs_diff(y0, y1) < 1e-12);
}

TEST_CASE("normalize: the inverse restores the input to 1e-12 of the bounding-box diagonal") {
  wmtest::Rng rng(7);
  wm::Mesh m = similarity(lumpy(), random_rotation(rng), 37.0, Eigen::Vector3d(5e3, -2e3, 1e2));
  wm::Pose p = wm::compute_pose(m);
  auto back = wm::apply_inverse_pose(p, wm::apply_pose(p, m.positions));
  CHECK(max_abs_diff(back, m.positions) < 1e-12 * wm::bbox_diagonal(m));
}

TEST_CASE("normalize: each connected component gets its own frame, loose vertices are kept") {
  wm::Mesh a = lumpy();
  wmtest::Rng rng(3);
  wm::Mesh b = similarity(a, random_rotation(rng), 0.2, Eigen::Vector3d(10, 0, 0));
  wm::Mesh both = a;
  std::uint32_t off = std::uint32_t(a.num_vertices());
  both.positions.insert(both.positions.end(), b.positions.begin(), b.positions.end());
  for (std::uint32_t f : b.faces) both.faces.push_back(f + off);
  both.positions.insert(both.positions.end(), {42.0, 43.0, 44.0});  // a vertex of no face
  wm::Pose p = wm::compute_pose(both);
  REQUIRE(p.components.size() == 2);
  CHECK(p.component.back() == wm::kNoComponent);
  auto y = wm::apply_pose(p, both.positions);
  auto ya = wm::apply_pose(wm::compute_pose(a), a.positions);
  double worst = 0;
  for (std::size_t i = 0; i < a.num_vertices(); ++i)
    for (int k = 0; k < 3; ++k) {
      worst = std::max(worst, std::abs(y[3 * i + k] - ya[3 * i + k]));
      worst = std::max(worst, std::abs(y[3 * (off + i) + k] - ya[3 * i + k]));
    }
  CHECK(worst < 1e-9);
  CHECK(y[y.size() - 3] == 42.0);
  CHECK(y[y.size() - 1] == 44.0);
}

TEST_CASE("normalize: a zero-area component is an input error naming it") {
  wm::Mesh m;
  m.positions = {0, 0, 0, 1, 1, 1, 2, 2, 2};
  m.faces = {0, 1, 2};
  try {
    wm::compute_pose(m, {}, "flat.obj");
    FAIL("expected InputError");
  } catch (const wm::InputError& e) {
    CHECK(std::string(e.what()) == "flat.obj:component 0: zero surface area: its pose is undefined");
  }
}

TEST_CASE("normalize: bit-identical for 1 thread and for all threads") {
  wm::Mesh m = lumpy();
  for (int k = 0; k < 2; ++k) m = wmtest::subdivide_midpoint_simple(m);
  std::vector<double> a, b;
  {
    wm::ThreadLimit one(1);
    a = wm::apply_pose(wm::compute_pose(m), m.positions);
  }
  b = wm::apply_pose(wm::compute_pose(m), m.positions);
  CHECK(a == b);
}

// ---- degenerate eigenvalues: the fourth-moment frame and its variants -------------------------

namespace {

// An a×b×c box centred at the origin, 8 vertices and 12 triangles.
wm::Mesh box(double a, double b, double c) {
  wm::Mesh m;
  for (int i = 0; i < 8; ++i) {
    m.positions.push_back((i & 1 ? 0.5 : -0.5) * a);
    m.positions.push_back((i & 2 ? 0.5 : -0.5) * b);
    m.positions.push_back((i & 4 ? 0.5 : -0.5) * c);
  }
  m.faces = {0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6, 0, 1, 5, 0, 5, 4,
             2, 6, 7, 2, 7, 3, 0, 4, 6, 0, 6, 2, 1, 3, 7, 1, 7, 5};
  return m;
}

// A closed n-gon prism of radius 1 and length `length` along x (fans for the caps).
wm::Mesh prism(int n, double length) {
  wm::Mesh m;
  const double pi = std::acos(-1.0);
  for (int e = 0; e < 2; ++e)
    for (int i = 0; i < n; ++i)
      m.positions.insert(m.positions.end(),
                         {(e ? 0.5 : -0.5) * length, std::cos(2 * pi * i / n), std::sin(2 * pi * i / n)});
  m.positions.insert(m.positions.end(), {-0.5 * length, 0, 0, 0.5 * length, 0, 0});
  const auto N = std::uint32_t(n);
  for (std::uint32_t i = 0; i < N; ++i) {
    std::uint32_t j = (i + 1) % N;
    m.faces.insert(m.faces.end(), {i, j, N + j, i, N + j, N + i, 2 * N, j, i, 2 * N + 1, N + i, N + j});
  }
  return m;
}

Eigen::Matrix3d rotation_of(const wm::ComponentPose& c) {
  Eigen::Matrix3d R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = c.rotation[std::size_t(3 * i + j)];
  return R;
}

Eigen::Matrix3d matrix_of(const std::array<double, 9>& a) {
  Eigen::Matrix3d M;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) M(i, j) = a[std::size_t(3 * i + j)];
  return M;
}

// The smallest angle (degrees) between the frame `b` and a variant P·R of `a`'s frame, both in
// world coordinates (∞ if no variant has the same handedness).
double angle_to_variants(const wm::ComponentPose& a, const Eigen::Matrix3d& b) {
  double best = 1e300;
  for (const auto& P : wm::frame_variants(a)) {
    Eigen::Matrix3d D = b * (matrix_of(P) * rotation_of(a)).transpose();
    if (D.determinant() < 0) continue;
    double c = std::clamp((D.trace() - 1.0) / 2.0, -1.0, 1.0);
    best = std::min(best, std::acos(c) * 180.0 / std::acos(-1.0));
  }
  return best;
}

// max_i |y1[i] − P·y0[perm[i]]| minimised over the variants P of pose0's component 0.
double distance_up_to_variants(const wm::ComponentPose& c0, const std::vector<double>& y0,
                               const std::vector<double>& y1, const std::vector<std::uint32_t>& perm) {
  double best = 1e300;
  for (const auto& P : wm::frame_variants(c0)) {
    double worst = 0;
    for (std::size_t i = 0; i < perm.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        double v = 0;
        for (int j = 0; j < 3; ++j) v += P[std::size_t(3 * k + j)] * y0[3 * perm[i] + std::size_t(j)];
        worst = std::max(worst, std::abs(y1[3 * i + std::size_t(k)] - v));
      }
    best = std::min(best, worst);
  }
  return best;
}

wm::Mesh jitter(wm::Mesh m, double amplitude, wmtest::Rng& rng) {
  for (double& x : m.positions) x += amplitude * (2.0 * rng.uniform() - 1.0);
  return m;
}

// Random similarity and shuffle of `m`: the normalized positions must agree with those of `m`
// up to one variant, within 1e-9 of the unit cube.
double worst_invariance(const wm::Mesh& m, int trials, std::uint64_t seed) {
  wm::Pose p0 = wm::compute_pose(m);
  auto y0 = wm::apply_pose(p0, m.positions);
  wmtest::Rng rng(seed);
  double worst = 0;
  for (int trial = 0; trial < trials; ++trial) {
    std::vector<std::uint32_t> perm;
    wm::Mesh moved = randomly_moved(m, rng, perm);
    wm::Pose p = wm::compute_pose(moved);
    worst = std::max(worst, distance_up_to_variants(p0.components[0], y0, wm::apply_pose(p, moved.positions), perm));
  }
  return worst;
}

// Frame of `m` turned by `R`, with noise of `amplitude` per coordinate, against the clean frame
// turned alike: the largest angle (degrees) to a variant over `trials` noise draws.
double worst_noise_angle(const wm::Mesh& m, double amplitude, int trials, std::uint64_t seed) {
  wmtest::Rng rng(seed);
  double worst = 0;
  for (int trial = 0; trial < trials; ++trial) {
    wm::Mesh turned = similarity(m, random_rotation(rng), 1.0, Eigen::Vector3d(0.3, -0.2, 0.1));
    wm::Pose clean = wm::compute_pose(turned);
    wm::Pose noisy = wm::compute_pose(jitter(turned, amplitude, rng));
    worst = std::max(worst, angle_to_variants(clean.components[0], rotation_of(noisy.components[0])));
  }
  return worst;
}

std::array<double, 3> arr3(const Eigen::Vector3d& v) { return {v[0], v[1], v[2]}; }

}  // namespace

TEST_CASE("normalize: the triangle fourth moment is (A/15)·h4 and matches a quadrature") {
  // Gauss-Legendre 4 × 4 on the collapsed square (exact up to degree 7), against the closed
  // form for ∫u⁴ and against every one of the 15 mixed entries.
  const double xg[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563, 0.8611363115940526};
  const double wg[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461, 0.3478548451374538};
  const int tuple[15][4] = {{0, 0, 0, 0}, {0, 0, 0, 1}, {0, 0, 0, 2}, {0, 0, 1, 1}, {0, 0, 1, 2},
                            {0, 0, 2, 2}, {0, 1, 1, 1}, {0, 1, 1, 2}, {0, 1, 2, 2}, {0, 2, 2, 2},
                            {1, 1, 1, 1}, {1, 1, 1, 2}, {1, 1, 2, 2}, {1, 2, 2, 2}, {2, 2, 2, 2}};
  const double mult[15] = {1, 4, 4, 6, 12, 6, 4, 12, 12, 4, 1, 4, 6, 4, 1};
  wmtest::Rng rng(15);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Vector3d p, q, r, v;
    for (int k = 0; k < 3; ++k) {
      p[k] = 4 * rng.uniform() - 1;
      q[k] = 4 * rng.uniform() - 1;
      r[k] = 4 * rng.uniform() - 1;
      v[k] = rng.uniform() - 0.5;
    }
    const double area = 0.5 * (q - p).cross(r - p).norm();
    std::array<double, 15> quad{};
    double quad_u4 = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        double s = 0.5 * (1 + xg[i]), t = 0.5 * (1 + xg[j]);
        Eigen::Vector3d x = p + s * (q - p) + s * t * (r - q);
        double w = 0.25 * wg[i] * wg[j] * 2 * area * s;  // Jacobian 2A·s
        for (int e = 0; e < 15; ++e)
          quad[std::size_t(e)] += w * x[tuple[e][0]] * x[tuple[e][1]] * x[tuple[e][2]] * x[tuple[e][3]];
        quad_u4 += w * std::pow(v.dot(x), 4);
      }
    double u1 = v.dot(p), u2 = v.dot(q), u3 = v.dot(r), h4 = 0;
    for (int a = 0; a <= 4; ++a)
      for (int b = 0; a + b <= 4; ++b) h4 += std::pow(u1, a) * std::pow(u2, b) * std::pow(u3, 4 - a - b);
    CAPTURE(trial);
    CHECK(area / 15 * h4 == doctest::Approx(quad_u4).epsilon(1e-12));
    auto m4 = wm::triangle_moment4(arr3(p), arr3(q), arr3(r));
    double scale = 0, contracted = 0;
    for (double x : quad) scale = std::max(scale, std::abs(x));
    for (int e = 0; e < 15; ++e) {
      CHECK(std::abs(m4[std::size_t(e)] - quad[std::size_t(e)]) < 1e-12 * scale);
      contracted += mult[e] * m4[std::size_t(e)] * v[tuple[e][0]] * v[tuple[e][1]] * v[tuple[e][2]] * v[tuple[e][3]];
    }
    CHECK(contracted == doctest::Approx(quad_u4).epsilon(1e-12));
  }
}

TEST_CASE("normalize: a cube's frame is its own, 48 variants, and invariant up to them") {
  wm::Mesh cube = wm::subdivide_midpoint(box(1, 1, 1), 2);
  wm::Pose p = wm::compute_pose(cube);
  const auto& c = p.components[0];
  CHECK(c.axes_unstable);
  CHECK_FALSE(c.quartic_degenerate);
  CHECK(c.cluster == std::array<std::uint8_t, 3>{{0, 0, 0}});
  CHECK(c.tie == std::array<std::uint8_t, 3>{{0, 0, 0}});
  CHECK(c.sign_free == std::array<bool, 3>{{true, true, true}});
  // The axes are the cube's face normals (PCA alone gives arbitrary ones), and the fourth
  // moment along each is the closed form: (7/240) / (5/36)² = 1.512.
  CHECK(angle_to_variants(c, Eigen::Matrix3d::Identity()) < 1e-9);
  for (int k = 0; k < 3; ++k) CHECK(c.kurtosis[std::size_t(k)] == doctest::Approx(1.512).epsilon(1e-12));
  auto v = wm::frame_variants(c);
  REQUIRE(v.size() == 48);
  CHECK(v[0] == std::array<double, 9>{{1, 0, 0, 0, 1, 0, 0, 0, 1}});
  std::sort(v.begin(), v.end());
  CHECK(std::adjacent_find(v.begin(), v.end()) == v.end());  // all distinct
  for (const auto& P : v) {
    Eigen::Matrix3d M = matrix_of(P);
    CHECK((M * M.transpose() - Eigen::Matrix3d::Identity()).norm() == 0.0);  // signed permutations
  }
  double worst = worst_invariance(cube, 10, 48);
  MESSAGE("cube: worst normalized-position difference up to a variant " << worst);
  CHECK(worst < 1e-9);
}

TEST_CASE("normalize: the cube's frame is continuous: 1e-4 noise turns it by far less than 0.01 degree") {
  wm::Mesh cube = wm::subdivide_midpoint(box(1, 1, 1), 3);
  double worst = worst_noise_angle(cube, 1e-4, 8, 7);
  MESSAGE("cube, noise 1e-4 of the side: worst frame angle to a variant " << worst << " degree");
  CHECK(worst < 0.01);
  // Near-cube boxes (eigen-gaps below gap_tolerance, so PCA alone would be unstable) get the
  // box's own axes: the fourth moment's extremum is its symmetric frame.
  wm::Pose p = wm::compute_pose(wm::subdivide_midpoint(box(1, 1.002, 1.004), 1));
  CHECK(p.components[0].cluster == std::array<std::uint8_t, 3>{{0, 0, 0}});
  CHECK(angle_to_variants(p.components[0], Eigen::Matrix3d::Identity()) < 1e-9);
}

TEST_CASE("normalize: cube_subd.obj (shared data) has 48 variants and a frame stable under 4e-4 noise") {
  REQUIRE_MESSAGE(wmtest::have_shared_data(), "shared data missing: " << wmtest::shared_data());
  wm::Document doc = wm::read_document_file(wmtest::shared_data() + "/draco-testdata-meshes/cube_subd.obj");
  wm::Pose p = wm::compute_pose(doc.mesh);
  REQUIRE(p.components.size() == 1);
  const auto& c = p.components[0];
  CHECK(c.eigenvalues[0] == doctest::Approx(5.0 / 36).epsilon(1e-3));
  CHECK(c.eigenvalues[2] == doctest::Approx(5.0 / 36).epsilon(1e-3));
  CHECK_FALSE(c.quartic_degenerate);
  CHECK(wm::frame_variants(c).size() == 48);
  double side = 2 * (0.5 / c.scale);  // the largest half-extent is the half side
  double worst = worst_noise_angle(doc.mesh, 4e-4 * side, 6, 4);
  MESSAGE("cube_subd.obj, noise 4e-4 of the side: worst frame angle to a variant " << worst << " degree");
  CHECK(worst < 0.02);
  // The stream keeps what frame_variants needs.
  wm::Stream s;
  s.source = doc;
  s.pose = p;
  s.positions = wm::apply_pose(p, doc.mesh.positions);
  wm::Stream back = wm::read_wmc(wm::write_wmc(s), "cube.wmc");
  REQUIRE(back.pose.has_value());
  const auto& b = back.pose->components[0];
  CHECK(b.kurtosis == c.kurtosis);
  CHECK(b.sign_free == c.sign_free);
  CHECK(b.cluster == c.cluster);
  CHECK(b.tie == c.tie);
  CHECK(b.quartic_degenerate == c.quartic_degenerate);
  CHECK(wm::frame_variants(b) == wm::frame_variants(c));
}

TEST_CASE("normalize: an asymmetric shape has exactly one variant, the identity") {
  wm::Pose p = wm::compute_pose(lumpy());
  const auto& c = p.components[0];
  CHECK_FALSE(c.axes_unstable);
  CHECK_FALSE(c.quartic_degenerate);
  CHECK(c.cluster == std::array<std::uint8_t, 3>{{0, 1, 2}});
  CHECK(c.tie == std::array<std::uint8_t, 3>{{0, 1, 2}});
  auto v = wm::frame_variants(c);
  REQUIRE(v.size() == 1);
  CHECK(v[0] == std::array<double, 9>{{1, 0, 0, 0, 1, 0, 0, 0, 1}});
  // A box with distinct sides and no skewness: the 8 sign flips, nothing else.
  wm::Pose b = wm::compute_pose(wm::subdivide_midpoint(box(1.6, 1.0, 0.6), 1));
  CHECK_FALSE(b.components[0].axes_unstable);
  auto vb = wm::frame_variants(b.components[0]);
  CHECK(vb.size() == 8);
  for (const auto& P : vb)
    for (int k = 0; k < 3; ++k) CHECK(std::abs(P[std::size_t(4 * k)]) == 1.0);  // diagonal
}

TEST_CASE("normalize: a square prism's angle about its long axis is fixed by the fourth moment") {
  wm::Mesh bar = wm::subdivide_midpoint(box(2, 1, 1), 2);
  wm::Pose p = wm::compute_pose(bar);
  const auto& c = p.components[0];
  CHECK(c.cluster == std::array<std::uint8_t, 3>{{0, 1, 1}});
  CHECK(c.tie == std::array<std::uint8_t, 3>{{0, 1, 1}});
  CHECK_FALSE(c.quartic_degenerate);
  CHECK(wm::frame_variants(c).size() == 16);  // the square's 8 symmetries × the flip of the long axis
  // The long axis is x; the other two are the section's diagonals (where ∫u⁴ + v⁴ is largest).
  CHECK(std::abs(c.rotation[0]) == doctest::Approx(1.0).epsilon(1e-12));
  for (int k = 1; k < 3; ++k) {
    CHECK(std::abs(c.rotation[std::size_t(3 * k + 1)]) == doctest::Approx(std::sqrt(0.5)).epsilon(1e-12));
    CHECK(std::abs(c.rotation[std::size_t(3 * k + 2)]) == doctest::Approx(std::sqrt(0.5)).epsilon(1e-12));
  }
  double worst = worst_invariance(bar, 6, 16);
  MESSAGE("square prism: worst normalized-position difference up to a variant " << worst);
  CHECK(worst < 1e-9);
  double angle = worst_noise_angle(wm::subdivide_midpoint(box(2, 1, 1), 3), 1e-4, 6, 9);
  MESSAGE("square prism, noise 1e-4: worst frame angle to a variant " << angle << " degree");
  CHECK(angle < 0.01);
}

TEST_CASE("normalize: where the fourth moment is flat too (sphere, round bar), PCA is kept and flagged") {
  wm::Mesh sphere = wmtest::subdivide_midpoint_simple(wmtest::subdivide_midpoint_simple(wmtest::icosahedron()));
  for (std::size_t v = 0; v < sphere.num_vertices(); ++v) {
    double* x = &sphere.positions[3 * v];
    double r = std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    for (int k = 0; k < 3; ++k) x[k] /= r;
  }
  wm::Pose s = wm::compute_pose(sphere);
  CHECK(s.components[0].cluster == std::array<std::uint8_t, 3>{{0, 0, 0}});
  CHECK(s.components[0].quartic_degenerate);
  CHECK(wm::frame_variants(s.components[0]).size() == 48);
  // A 16-gon bar: two equal eigenvalues, and a section whose fourth moment has no 4θ term.
  wm::Pose b = wm::compute_pose(prism(16, 3.0));
  CHECK(b.components[0].cluster == std::array<std::uint8_t, 3>{{0, 1, 1}});
  CHECK(b.components[0].quartic_degenerate);
  // A round bar as long as it is wide (three equal eigenvalues): the quartic fixes the bar's
  // axis, not the turn about it; flagged, with the axis kept.
  wm::Pose r = wm::compute_pose(prism(64, 1.667));
  CHECK(r.components[0].cluster == std::array<std::uint8_t, 3>{{0, 0, 0}});
  CHECK(r.components[0].quartic_degenerate);
  double along = 0;
  for (int k = 0; k < 3; ++k) along = std::max(along, std::abs(r.components[0].rotation[std::size_t(3 * k)]));
  CHECK(along == doctest::Approx(1.0).epsilon(1e-9));
  // The same construction with 4 sides is a square bar, which the fourth moment does fix.
  CHECK_FALSE(wm::compute_pose(prism(4, 3.0)).components[0].quartic_degenerate);
}

TEST_CASE("normalize: the cube's frame is bit-identical for 1 thread and for all threads") {
  wm::Mesh m = wm::subdivide_midpoint(box(1, 1, 1), 3);
  wm::Pose a, b;
  {
    wm::ThreadLimit one(1);
    a = wm::compute_pose(m);
  }
  b = wm::compute_pose(m);
  CHECK(a.components[0].rotation == b.components[0].rotation);
}
