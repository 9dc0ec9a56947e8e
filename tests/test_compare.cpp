// Tests of the distortion metrics (wm/compare.hpp) and the wm-compare tool.
#include <doctest/doctest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "test_support.hpp"
#include "wm/attack.hpp"
#include "wm/compare.hpp"
#include "wm/document.hpp"
#include "wm/error.hpp"
#include "wm/threads.hpp"

using wmtest::run;
using wmtest::tool;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }
std::string sample() { return wmtest::source_dir() + "/data/cube_subd.obj"; }

wm::Mesh noisy_torus(int n, std::uint64_t seed, double amount = 0.01) {
  wm::Mesh m = wmtest::torus(n, n);
  wmtest::Rng rng(seed);
  for (double& x : m.positions) x += amount * (rng.uniform() - 0.5);
  return m;
}

// Reference point-triangle distance by a different route: project on the plane; inside (by
// barycentric signs) → the plane distance, else the nearest of the three segments.
double seg2(const double* p, const double* a, const double* b) {
  double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  double t = (ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / (ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]);
  t = std::min(1.0, std::max(0.0, t));
  double d[3] = {ap[0] - t * ab[0], ap[1] - t * ab[1], ap[2] - t * ab[2]};
  return d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
}
double reference_distance2(const double* p, const double* a, const double* b, const double* c) {
  double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
  double nn = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
  double ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  double h = (ap[0] * n[0] + ap[1] * n[1] + ap[2] * n[2]) / nn;
  double f[3] = {p[0] - h * n[0], p[1] - h * n[1], p[2] - h * n[2]};  // foot on the plane
  auto side = [&](const double* x, const double* y) {
    double e[3] = {y[0] - x[0], y[1] - x[1], y[2] - x[2]}, w[3] = {f[0] - x[0], f[1] - x[1], f[2] - x[2]};
    double cr[3] = {e[1] * w[2] - e[2] * w[1], e[2] * w[0] - e[0] * w[2], e[0] * w[1] - e[1] * w[0]};
    return cr[0] * n[0] + cr[1] * n[1] + cr[2] * n[2];
  };
  if (side(a, b) >= 0 && side(b, c) >= 0 && side(c, a) >= 0) return h * h * nn;
  return std::min({seg2(p, a, b), seg2(p, b, c), seg2(p, c, a)});
}

}  // namespace

TEST_CASE("compare: point-triangle distance agrees with a reference in every region") {
  wmtest::Rng rng(11);
  for (int i = 0; i < 20000; ++i) {
    double t[9], p[3];
    for (double& x : t) x = rng.uniform() * 2 - 1;
    for (double& x : p) x = rng.uniform() * 4 - 2;
    const double got = wm::point_triangle_squared_distance(p, t, t + 3, t + 6);
    const double ref = reference_distance2(p, t, t + 3, t + 6);
    CHECK(got == doctest::Approx(ref).epsilon(1e-9).scale(1e-12));
  }
  // Exact cases: a point above the interior, beyond a vertex, beside an edge.
  const double a[3] = {0, 0, 0}, b[3] = {1, 0, 0}, c[3] = {0, 1, 0};
  const double p1[3] = {0.25, 0.25, 2}, p2[3] = {-3, -4, 0}, p3[3] = {0.5, -2, 0};
  CHECK(wm::point_triangle_squared_distance(p1, a, b, c) == 4.0);
  CHECK(wm::point_triangle_squared_distance(p2, a, b, c) == 25.0);
  CHECK(wm::point_triangle_squared_distance(p3, a, b, c) == 4.0);
  // A degenerate triangle (all on a line) is measured as segments.
  const double d[3] = {2, 0, 0};
  const double p4[3] = {1, 1, 0};
  CHECK(wm::point_triangle_squared_distance(p4, a, b, d) == 1.0);
  CHECK(wm::point_triangle_squared_distance(p4, a, a, a) == 2.0);
}

TEST_CASE("compare: the BVH gives exactly the brute-force minimum, near and far") {
  wm::Mesh m = noisy_torus(30, 2, 0.05);
  wm::TriangleBvh bvh(m);
  CHECK(bvh.num_triangles() == m.num_faces());
  wmtest::Rng rng(4);
  for (int i = 0; i < 300; ++i) {
    const double r = i < 200 ? 2.0 : 50.0;
    double p[3] = {(rng.uniform() - 0.5) * r, (rng.uniform() - 0.5) * r, (rng.uniform() - 0.5) * r};
    double brute = HUGE_VAL;
    for (std::size_t f = 0; f < m.num_faces(); ++f)
      brute = std::min(brute, wm::point_triangle_squared_distance(p, &m.positions[3 * m.faces[3 * f]],
                                                                  &m.positions[3 * m.faces[3 * f + 1]],
                                                                  &m.positions[3 * m.faces[3 * f + 2]]));
    CHECK(bvh.squared_distance(p) == brute);
  }
  wm::Mesh empty;
  CHECK(std::isinf(wm::TriangleBvh(empty).squared_distance(m.positions.data())));
}

TEST_CASE("compare: identical meshes give zero everywhere") {
  wm::Mesh m = noisy_torus(20, 1);
  wm::Comparison r = wm::compare_meshes(m, m, wm::CompareOptions{20000, 0});
  CHECK(r.same_connectivity);
  CHECK(r.max == 0);
  CHECK(r.mean == 0);
  CHECK(r.rms == 0);
  CHECK(r.hausdorff == 0);
  CHECK(r.mean_distance == 0);
  CHECK(r.rms_distance == 0);
  CHECK(r.mrms_percent == 0);
  CHECK(r.bbox_diagonal == doctest::Approx(wm::bbox_diagonal(m)));
  CHECK(r.a_to_b.samples == 0);  // identical: nothing to sample
  // One coordinate changed by one ulp: no longer identical, and the figures are tiny but sampled.
  wm::Mesh n = m;
  n.positions[0] = std::nextafter(n.positions[0], 10.0);
  wm::Comparison s = wm::compare_meshes(m, n, wm::CompareOptions{20000, 0});
  CHECK(s.a_to_b.samples == 20000);
  CHECK(s.a_to_b.vertex_samples == m.num_vertices());
  CHECK(s.max > 0);
  CHECK(s.hausdorff < 1e-12);
}

TEST_CASE("compare: a translated copy is displaced by exactly |t|") {
  wm::Mesh a = noisy_torus(16, 3), b = a;
  wm::translate(b, wm::TranslateOptions{{0.03, -0.04, 0.12}});
  wm::Comparison r = wm::compare_meshes(a, b, wm::CompareOptions{5000, 1});
  CHECK(r.same_connectivity);
  CHECK(r.max == doctest::Approx(0.13).epsilon(1e-12));
  CHECK(r.mean == doctest::Approx(0.13).epsilon(1e-12));
  CHECK(r.rms == doctest::Approx(0.13).epsilon(1e-12));
  CHECK(r.hausdorff <= 0.13 + 1e-12);  // the surfaces are never farther apart than |t|
  REQUIRE(r.vertex_values.size() == a.num_vertices());
  for (double v : r.vertex_values) CHECK(v == doctest::Approx(0.13).epsilon(1e-12));
  // A flat patch lifted along its normal: every surface distance is exactly the lift.
  wm::Mesh g = wmtest::grid_patch(6), h = g;
  wm::translate(h, wm::TranslateOptions{{0, 0, 0.1}});
  wm::Comparison s = wm::compare_meshes(g, h, wm::CompareOptions{5000, 2});
  CHECK(s.hausdorff == doctest::Approx(0.1).epsilon(1e-12));
  CHECK(s.mean_distance == doctest::Approx(0.1).epsilon(1e-12));
  CHECK(s.rms_distance == doctest::Approx(0.1).epsilon(1e-12));
  CHECK(s.a_to_b.mean == doctest::Approx(0.1).epsilon(1e-12));
  CHECK(s.b_to_a.mean == doctest::Approx(0.1).epsilon(1e-12));
  CHECK(s.mrms_percent == doctest::Approx(100 * 0.1 / std::sqrt(2.0)).epsilon(1e-12));
}

TEST_CASE("compare: a mesh against its own midpoint subdivision has Hausdorff distance 0") {
  for (const wm::Mesh& a : {wmtest::icosahedron(), noisy_torus(12, 5, 0.05)}) {
    wm::Mesh b = wmtest::subdivide_midpoint_simple(a);
    wm::Comparison r = wm::compare_meshes(a, b, wm::CompareOptions{20000, 3});
    CHECK_FALSE(r.same_connectivity);
    CHECK(std::isnan(r.max));
    CHECK(std::isnan(r.mean));
    CHECK(std::isnan(r.rms));
    CHECK(r.hausdorff < 1e-12);
    CHECK(r.rms_distance < 1e-12);
    CHECK(r.b_to_a.vertex_samples == b.num_vertices());
    // The same subdivision with its new vertices pushed out is detected.
    wm::Mesh c = b;
    for (std::size_t v = a.num_vertices(); v < c.num_vertices(); ++v) c.positions[3 * v + 2] += 0.01;
    CHECK(wm::compare_meshes(a, c, wm::CompareOptions{20000, 3}).hausdorff > 1e-3);
  }
}

TEST_CASE("compare: the mean and RMS estimate the surface integrals") {
  // A: the unit square z = 0; B: the same grid on the plane z = 0.1·x. Away from the edge x = 1,
  // d(p, B) = 0.1·x/√1.01, so mean(A→B) ≈ 0.05/√1.01 and rms ≈ 0.1/√(3·1.01).
  wm::Mesh a = wmtest::grid_patch(20), b = a;
  for (std::size_t v = 0; v < b.num_vertices(); ++v) b.positions[3 * v + 2] = 0.1 * b.positions[3 * v];
  wm::Comparison r = wm::compare_meshes(a, b, wm::CompareOptions{100000, 7});
  CHECK(r.a_to_b.mean == doctest::Approx(0.05 / std::sqrt(1.01)).epsilon(2e-3));
  CHECK(r.a_to_b.rms == doctest::Approx(0.1 / std::sqrt(3 * 1.01)).epsilon(2e-3));
  CHECK(r.same_connectivity);
  CHECK(r.max == doctest::Approx(0.1));                   // vertex (1, y): displaced by 0.1 in z
  CHECK(r.mean == doctest::Approx(0.05).epsilon(1e-12));  // mean of 0.1·x over the 21 grid columns
}

TEST_CASE("compare: results are bit-identical for any thread count, the seed changes the samples") {
  wm::Mesh a = noisy_torus(40, 8), b = a;
  wm::add_noise(b, wm::NoiseOptions{0.2});
  wm::Comparison one, all, other;
  {
    wm::ThreadLimit limit(1);
    one = wm::compare_meshes(a, b, wm::CompareOptions{30000, 5});
  }
  all = wm::compare_meshes(a, b, wm::CompareOptions{30000, 5});
  other = wm::compare_meshes(a, b, wm::CompareOptions{30000, 6});
  CHECK(one.hausdorff == all.hausdorff);
  CHECK(one.mean_distance == all.mean_distance);
  CHECK(one.rms_distance == all.rms_distance);
  CHECK(one.mrms_percent == all.mrms_percent);
  CHECK(one.rms == all.rms);
  CHECK(one.vertex_values == all.vertex_values);
  CHECK(other.mean_distance != all.mean_distance);
  CHECK(other.mean_distance == doctest::Approx(all.mean_distance).epsilon(0.02));
}

TEST_CASE("compare: bad input is InputError naming the mesh, zero samples is UsageError") {
  wm::Mesh a = wmtest::icosahedron(), flat;
  flat.positions = {0, 0, 0, 1, 0, 0, 2, 0, 0};
  flat.faces = {0, 1, 2};  // zero area
  try {
    wm::compare_meshes(a, flat, {}, "a.obj", "b.obj");
    FAIL("no exception");
  } catch (const wm::InputError& e) {
    CHECK(std::string(e.what()).rfind("b.obj:", 0) == 0);
  }
  try {
    wm::compare_meshes(wm::Mesh{}, a, {}, "a.obj", "b.obj");
    FAIL("no exception");
  } catch (const wm::InputError& e) {
    CHECK(std::string(e.what()).rfind("a.obj:", 0) == 0);
  }
  CHECK_THROWS_AS(wm::compare_meshes(a, a, wm::CompareOptions{0, 0}), wm::UsageError);
}

TEST_CASE("compare: the heat map is a PLY of A with one value per vertex") {
  wm::Mesh a = noisy_torus(10, 1), b = a;
  wm::add_noise(b, wm::NoiseOptions{0.1});
  wm::Comparison r = wm::compare_meshes(a, b, wm::CompareOptions{1000, 0});
  auto bytes = wm::heatmap_ply(a, r.vertex_values);
  std::string head(bytes.begin(), bytes.begin() + 400);
  head = head.substr(0, head.find("end_header"));
  CHECK(head.find("format binary_little_endian 1.0") != std::string::npos);
  CHECK(head.find("property float quality") != std::string::npos);
  wm::Document d = wm::read_document(bytes, "heat.ply");
  CHECK(d.mesh.positions == a.positions);
  CHECK(d.mesh.faces == a.faces);
}

// ---- the tool -------------------------------------------------------------------------------

TEST_CASE("wm-compare: JSON fields, zero for identical files, null displacement across connectivities") {
  auto r = run(tool("wm-compare") + " --json --samples 5000 " + q(sample()) + " " + q(sample()));
  REQUIRE(r.status == 0);
  auto j = nlohmann::json::parse(r.out);
  CHECK(j["tool"] == "wm-compare");
  for (const char* f : {"max", "mean", "rms", "hausdorff", "mean_distance", "rms_distance", "mrms_percent"})
    CHECK(j[f].get<double>() == 0.0);
  CHECK(j["bbox_diagonal"].get<double>() == doctest::Approx(std::sqrt(3.0)));
  CHECK(j["same_connectivity"] == true);
  CHECK(j["samples"] == 5000);
  CHECK(j["a_to_b"]["samples"] == 0);  // identical meshes are not sampled

  std::string dir = wmtest::temp_dir();
  wm::Mesh m = wm::read_document_file(sample()).mesh;
  wm::Output sub = wm::write_mesh(wmtest::subdivide_midpoint_simple(m), wm::Format::ply);
  wmtest::write_bytes(dir + "/sub.ply", sub.bytes);
  auto s =
      run("cat " + q(dir + "/sub.ply") + " | " + tool("wm-compare") + " --json --samples 5000 " + q(sample()) + " -");
  REQUIRE(s.status == 0);
  auto k = nlohmann::json::parse(s.out);
  CHECK(k["b"] == "<stdin>");
  CHECK(k["same_connectivity"] == false);
  CHECK(k["max"].is_null());
  CHECK(k["mean"].is_null());
  CHECK(k["rms"].is_null());
  CHECK(k["hausdorff"].get<double>() < 1e-12);
}

TEST_CASE("wm-compare: a translated copy made by wm-attack, and the heat map") {
  std::string dir = wmtest::temp_dir();
  auto a = run(tool("wm-attack") + " translate --by 0.3,0.4,0 " + q(sample()) + " -o " + q(dir + "/t.obj"));
  REQUIRE(a.status == 0);
  auto r = run(tool("wm-compare") + " --json --samples 2000 " + q(sample()) + " " + q(dir + "/t.obj") + " --heatmap " +
               q(dir + "/heat.ply"));
  REQUIRE(r.status == 0);
  auto j = nlohmann::json::parse(r.out);
  CHECK(j["max"].get<double>() == doctest::Approx(0.5).epsilon(1e-12));
  CHECK(j["mean"].get<double>() == doctest::Approx(0.5).epsilon(1e-12));
  CHECK(j["rms"].get<double>() == doctest::Approx(0.5).epsilon(1e-12));
  CHECK(j["hausdorff"].get<double>() <= 0.5 + 1e-12);
  wm::Document h = wm::read_document_file(dir + "/heat.ply");
  CHECK(h.mesh.num_vertices() == wm::read_document_file(sample()).mesh.num_vertices());
  // Plain text by default.
  auto t = run(tool("wm-compare") + " --samples 2000 " + q(sample()) + " " + q(dir + "/t.obj"));
  CHECK(t.status == 0);
  CHECK(t.out.find("hausdorff") != std::string::npos);
  CHECK(t.out.find("MRMS") != std::string::npos);
}

TEST_CASE("wm-compare: exit codes") {
  CHECK(run(tool("wm-compare") + " --help").status == 0);
  CHECK(run(tool("wm-compare") + " " + q(sample())).status == 2);  // one mesh
  CHECK(run(tool("wm-compare") + " " + q(sample()) + " " + q(sample()) + " " + q(sample())).status == 2);
  CHECK(run(tool("wm-compare") + " --samples 0 " + q(sample()) + " " + q(sample())).status == 2);
  CHECK(run(tool("wm-compare") + " -o x.txt " + q(sample()) + " " + q(sample())).status == 2);
  auto m = run(tool("wm-compare") + " " + q(sample()) + " /nonexistent/b.obj");
  CHECK(m.status == 3);
  CHECK(m.err == "wm-compare: error: /nonexistent/b.obj: cannot open file (No such file or directory)\n");
  auto h = run(tool("wm-compare") + " --samples 100 " + q(sample()) + " " + q(sample()) +
               " --heatmap /nonexistent-dir/h.ply");
  CHECK(h.status == 4);
}
