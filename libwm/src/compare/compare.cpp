// Distortion metrics; see wm/compare.hpp for the definitions and docs/compare.md for sources.
#include "wm/compare.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

#include "compare/bvh.hpp"
#include "core/parallel.hpp"
#include "wm/error.hpp"
#include "wm/random.hpp"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF  // bit-identical results on machines with fused multiply-add
#endif

namespace wm {

namespace {

constexpr std::size_t kMaxSamples = 1000000000;

inline double dot(const double* u, const double* v) { return (u[0] * v[0] + u[1] * v[1]) + u[2] * v[2]; }
inline void sub(const double* u, const double* v, double* r) {
  r[0] = u[0] - v[0];
  r[1] = u[1] - v[1];
  r[2] = u[2] - v[2];
}
inline double squared_to(const double* p, const double* q) {
  double d[3];
  sub(p, q, d);
  return dot(d, d);
}

// Sums of one direction: mean and RMS over area samples, max over everything.
struct Acc {
  double sum = 0, sum2 = 0, max = 0;
  Acc& operator+=(const Acc& o) {
    sum += o.sum;
    sum2 += o.sum2;
    max = std::max(max, o.max);
    return *this;
  }
};

bool has_surface(const std::vector<double>& cumulative_area) {
  return !cumulative_area.empty() && cumulative_area.back() > 0;
}

void check_samples(std::size_t samples) {
  if (samples == 0 || samples > kMaxSamples)
    throw UsageError("the number of samples must be in [1, " + std::to_string(kMaxSamples) + "]");
}

}  // namespace

double point_triangle_squared_distance(const double* p, const double* a, const double* b, const double* c) {
  const std::array<double, 3> q = detail::closest_point_on_triangle(p, a, b, c);
  return squared_to(p, q.data());
}

// ---- BVH: the one closest-point structure (compare/bvh.hpp) --------------------------------

TriangleBvh::TriangleBvh(const Mesh& mesh) : bvh_(std::make_unique<detail::SurfaceBvh>(mesh)) {}
TriangleBvh::~TriangleBvh() = default;
TriangleBvh::TriangleBvh(TriangleBvh&&) noexcept = default;
TriangleBvh& TriangleBvh::operator=(TriangleBvh&&) noexcept = default;

double TriangleBvh::squared_distance(const double* p) const { return bvh_->squared_distance(p); }
std::size_t TriangleBvh::num_triangles() const noexcept { return bvh_->num_triangles(); }

// ---- sampling -------------------------------------------------------------------------------

std::vector<double> cumulative_face_area(const Mesh& mesh) {
  const std::size_t nf = mesh.num_faces();
  const auto& P = mesh.positions;
  const auto& F = mesh.faces;
  std::vector<double> area(nf);
  detail::parallel_for(nf, [&](std::size_t f) {
    const double* a = &P[3 * F[3 * f]];
    const double* b = &P[3 * F[3 * f + 1]];
    const double* c = &P[3 * F[3 * f + 2]];
    double ab[3], ac[3];
    sub(b, a, ab);
    sub(c, a, ac);
    const double n[3] = {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
    area[f] = 0.5 * std::sqrt(dot(n, n));
  });
  for (std::size_t f = 1; f < nf; ++f) area[f] += area[f - 1];  // sequential: a fixed order
  return area;
}

std::array<double, 3> surface_sample(const Mesh& mesh, const std::vector<double>& cum, std::size_t i, std::size_t count,
                                     std::uint64_t seed) {
  const double total = cum.back();
  const double u0 = unit_from_bits(random_bits(seed, 3 * std::uint64_t(i)));
  const double r1 = unit_from_bits(random_bits(seed, 3 * std::uint64_t(i) + 1));
  const double r2 = unit_from_bits(random_bits(seed, 3 * std::uint64_t(i) + 2));
  const double target = (double(i) + u0) / double(count) * total;
  std::size_t f = std::size_t(std::upper_bound(cum.begin(), cum.end(), target) - cum.begin());
  if (f >= cum.size()) {  // target rounded up to the total: the last face of non-zero area
    f = cum.size() - 1;
    while (f > 0 && cum[f] == cum[f - 1]) --f;
  }
  const auto& P = mesh.positions;
  const double* a = &P[3 * mesh.faces[3 * f]];
  const double* b = &P[3 * mesh.faces[3 * f + 1]];
  const double* c = &P[3 * mesh.faces[3 * f + 2]];
  const double s = std::sqrt(r1);
  const double wa = 1.0 - s, wb = s * (1.0 - r2), wc = s * r2;
  return {(wa * a[0] + wb * b[0]) + wc * c[0], (wa * a[1] + wb * b[1]) + wc * c[1],
          (wa * a[2] + wb * b[2]) + wc * c[2]};
}

namespace {

// The area samples of one direction (mean, RMS, max over them); `cum` is cumulative_face_area(from).
OneSidedDistance sampled_distance(const Mesh& from, const std::vector<double>& cum, const TriangleBvh& to,
                                  std::size_t samples, std::uint64_t seed) {
  OneSidedDistance r;
  Acc area = detail::parallel_sum<Acc>(samples, [&](std::size_t i) {
    const std::array<double, 3> p = surface_sample(from, cum, i, samples, seed);
    const double d = std::sqrt(to.squared_distance(p.data()));
    return Acc{d, d * d, d};
  });
  r.samples = samples;
  r.mean = area.sum / double(samples);
  r.rms = std::sqrt(area.sum2 / double(samples));
  r.max = area.max;
  return r;
}

// The vertices of `from`: every vertex is measured (for heat maps); those of a face also enter
// r's max.
void vertex_distance(const Mesh& from, const TriangleBvh& to, OneSidedDistance& r,
                     std::vector<double>* vertex_distances) {
  const std::size_t nv = from.num_vertices();
  std::vector<std::uint8_t> used(nv, 0);
  for (std::uint32_t v : from.faces) used[v] = 1;
  std::vector<double> local;
  std::vector<double>& vd = vertex_distances ? *vertex_distances : local;
  vd.assign(nv, 0.0);
  detail::parallel_for(nv, [&](std::size_t v) {
    if (!used[v] && !vertex_distances) return;
    vd[v] = std::sqrt(to.squared_distance(&from.positions[3 * v]));
  });
  for (std::size_t v = 0; v < nv; ++v)
    if (used[v]) {
      r.max = std::max(r.max, vd[v]);
      ++r.vertex_samples;
    }
}

}  // namespace

OneSidedDistance one_sided_distance(const Mesh& from, const TriangleBvh& to, std::size_t samples, std::uint64_t seed,
                                    std::vector<double>* vertex_distances) {
  if (samples == 0 || samples > kMaxSamples)
    throw UsageError("the sample count must be in [1, " + std::to_string(kMaxSamples) + "]");
  const std::vector<double> cum = cumulative_face_area(from);
  if (!has_surface(cum)) throw InputError("", "", "no face of non-zero area: no surface to sample");
  OneSidedDistance r = sampled_distance(from, cum, to, samples, seed);
  vertex_distance(from, to, r, vertex_distances);
  return r;
}

// ---- comparison -----------------------------------------------------------------------------

bool same_connectivity(const Mesh& a, const Mesh& b) {
  return a.num_vertices() == b.num_vertices() && a.faces == b.faces;
}

namespace {

// A's side of a comparison: built once by DistanceReference, or for one call of compare_meshes
// (bvh null: built after the direction A→B, so that both trees are never held at once).
struct Reference {
  const Mesh& mesh;
  const std::vector<double>& cumulative_area;
  const TriangleBvh* bvh;
  double diagonal;
};

// The per-vertex displacement figures (same connectivity).
void displacement(const Mesh& a, const Mesh& b, Comparison& r) {
  const std::size_t n = a.num_vertices();
  r.vertex_values.assign(n, 0.0);
  detail::parallel_for(
      n, [&](std::size_t v) { r.vertex_values[v] = std::sqrt(squared_to(&a.positions[3 * v], &b.positions[3 * v])); });
  Acc d = detail::parallel_sum<Acc>(n, [&](std::size_t v) {
    const double x = r.vertex_values[v];
    return Acc{x, x * x, x};
  });
  r.max = n ? d.max : 0.0;
  r.mean = n ? d.sum / double(n) : 0.0;
  r.rms = n ? std::sqrt(d.sum2 / double(n)) : 0.0;
}

// The comparison of A with b (checked: both have a surface); per_vertex false leaves out what
// only the vertices give (the max of each direction, the vertex values, the displacement).
Comparison compare_with(const Reference& a, const Mesh& b, const std::vector<double>& cum_b, const CompareOptions& o,
                        bool per_vertex) {
  Comparison r;
  r.same_connectivity = same_connectivity(a.mesh, b);
  r.bbox_diagonal = a.diagonal;
  if (r.same_connectivity && a.mesh.positions == b.positions) {
    // The same mesh: every distance is 0. Sampling would report rounding noise (~1e-16 of the
    // size: a sample is never exactly on its own triangle's plane), so it is skipped.
    r.max = r.mean = r.rms = 0;
    if (per_vertex) r.vertex_values.assign(a.mesh.num_vertices(), 0.0);
    return r;
  }
  std::vector<double> a_vertex_distance;
  {
    TriangleBvh bvh_b(b);
    r.a_to_b = sampled_distance(a.mesh, a.cumulative_area, bvh_b, o.samples, o.seed);
    if (per_vertex) vertex_distance(a.mesh, bvh_b, r.a_to_b, &a_vertex_distance);
  }
  {
    std::unique_ptr<TriangleBvh> own = a.bvh ? nullptr : std::make_unique<TriangleBvh>(a.mesh);
    const TriangleBvh& bvh_a = a.bvh ? *a.bvh : *own;
    r.b_to_a = sampled_distance(b, cum_b, bvh_a, o.samples, o.seed + 1);
    if (per_vertex) vertex_distance(b, bvh_a, r.b_to_a, nullptr);
  }
  r.hausdorff = std::max(r.a_to_b.max, r.b_to_a.max);
  r.mean_distance = std::max(r.a_to_b.mean, r.b_to_a.mean);
  r.rms_distance = std::max(r.a_to_b.rms, r.b_to_a.rms);
  r.mrms_percent = r.bbox_diagonal > 0 ? 100.0 * r.rms_distance / r.bbox_diagonal : 0.0;
  if (!per_vertex) return r;
  if (r.same_connectivity) {
    displacement(a.mesh, b, r);
  } else {
    r.vertex_values = std::move(a_vertex_distance);
  }
  return r;
}

}  // namespace

Comparison compare_meshes(const Mesh& a, const Mesh& b, const CompareOptions& o, const std::string& name_a,
                          const std::string& name_b) {
  check_samples(o.samples);
  const std::vector<double> cum_a = cumulative_face_area(a);
  if (!has_surface(cum_a)) throw InputError(name_a, "", "no face of non-zero area: no surface to compare");
  const std::vector<double> cum_b = cumulative_face_area(b);
  if (!has_surface(cum_b)) throw InputError(name_b, "", "no face of non-zero area: no surface to compare");
  return compare_with(Reference{a, cum_a, nullptr, bbox_diagonal(a)}, b, cum_b, o, true);
}

// ---- a prepared reference -------------------------------------------------------------------

namespace {

std::vector<double> checked_area(const Mesh& a, const CompareOptions& o, const std::string& name) {
  check_samples(o.samples);
  std::vector<double> cum = cumulative_face_area(a);
  if (!has_surface(cum)) throw InputError(name, "", "no face of non-zero area: no surface to compare");
  return cum;
}

}  // namespace

DistanceReference::DistanceReference(Mesh a, const CompareOptions& options, std::string name)
    : a_(std::move(a)),
      options_(options),
      name_(std::move(name)),
      cumulative_area_(checked_area(a_, options_, name_)),
      diagonal_(bbox_diagonal(a_)),
      bvh_(a_) {}
DistanceReference::~DistanceReference() = default;
DistanceReference::DistanceReference(DistanceReference&&) noexcept = default;
DistanceReference& DistanceReference::operator=(DistanceReference&&) noexcept = default;

Comparison DistanceReference::compare_sampled(const Mesh& b, const std::string& name_b, bool per_vertex) const {
  const std::vector<double> cum_b = cumulative_face_area(b);
  if (!has_surface(cum_b)) throw InputError(name_b, "", "no face of non-zero area: no surface to compare");
  return compare_with(Reference{a_, cumulative_area_, &bvh_, diagonal_}, b, cum_b, options_, per_vertex);
}

Comparison DistanceReference::compare(const Mesh& b, const std::string& name_b) const {
  return compare_sampled(b, name_b, true);
}

double DistanceReference::mrms_percent(const Mesh& b, const std::string& name_b) const {
  return compare_sampled(b, name_b, false).mrms_percent;
}

// ---- heat map -------------------------------------------------------------------------------

namespace {

void put_le(std::vector<std::uint8_t>& out, std::uint64_t bits, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(std::uint8_t(bits >> (8 * i)));
}
void put_double(std::vector<std::uint8_t>& out, double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, 8);
  put_le(out, bits, 8);
}
void put_float(std::vector<std::uint8_t>& out, float v) {
  std::uint32_t bits;
  std::memcpy(&bits, &v, 4);
  put_le(out, bits, 4);
}

}  // namespace

std::vector<std::uint8_t> heatmap_ply(const Mesh& mesh, const std::vector<double>& values) {
  const std::size_t nv = mesh.num_vertices(), nf = mesh.num_faces();
  double top = 0;
  for (std::size_t v = 0; v < nv && v < values.size(); ++v)
    if (std::isfinite(values[v])) top = std::max(top, values[v]);
  std::string header =
      "ply\nformat binary_little_endian 1.0\ncomment wm-compare heat map: quality = distance, "
      "colour ramp blue (0) - green - red (" +
      std::to_string(top) + ")\nelement vertex " + std::to_string(nv) +
      "\nproperty double x\nproperty double y\nproperty double z\nproperty float quality\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face " +
      std::to_string(nf) + "\nproperty list uchar int vertex_indices\nend_header\n";
  std::vector<std::uint8_t> out(header.begin(), header.end());
  out.reserve(out.size() + nv * 31 + nf * 13);
  for (std::size_t v = 0; v < nv; ++v) {
    for (int k = 0; k < 3; ++k) put_double(out, mesh.positions[3 * v + k]);
    const double x = v < values.size() ? values[v] : std::numeric_limits<double>::quiet_NaN();
    put_float(out, float(x));
    std::uint8_t rgb[3] = {128, 128, 128};  // grey: no value
    if (std::isfinite(x)) {
      const double t = top > 0 ? std::min(1.0, std::max(0.0, x / top)) : 0.0;
      const double r = std::max(0.0, 2 * t - 1), g = 1 - std::fabs(2 * t - 1), b = std::max(0.0, 1 - 2 * t);
      rgb[0] = std::uint8_t(std::lround(255 * r));
      rgb[1] = std::uint8_t(std::lround(255 * g));
      rgb[2] = std::uint8_t(std::lround(255 * b));
    }
    out.insert(out.end(), rgb, rgb + 3);
  }
  for (std::size_t f = 0; f < nf; ++f) {
    out.push_back(3);
    for (int c = 0; c < 3; ++c) put_le(out, mesh.faces[3 * f + c], 4);
  }
  return out;
}

}  // namespace wm
