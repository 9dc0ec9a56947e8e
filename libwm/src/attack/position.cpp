// Position-only attacks; see wm/attack.hpp for the definitions and docs/attacks.md for sources.
#include "wm/attack.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/parallel.hpp"
#include "wm/error.hpp"
#include "wm/random.hpp"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF  // bit-identical results on machines with fused multiply-add
#endif

namespace wm {

namespace {

struct Vec3 {
  double x = 0, y = 0, z = 0;
  Vec3& operator+=(const Vec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
};

constexpr int kMaxIterations = 1000000;

bool finite(double v) { return std::isfinite(v); }

void require(bool ok, const std::string& message) {
  if (!ok) throw UsageError(message);
}

std::vector<std::uint8_t> boundary_flags(const VertexAdjacency& adj) {
  std::vector<std::uint8_t> flag(adj.num_vertices(), 0);
  detail::parallel_for(flag.size(), [&](std::size_t v) { flag[v] = adj.boundary_vertex(v) ? 1 : 0; });
  return flag;
}

// One synchronous umbrella step: out_v = in_v + factor·(mean − in_v). Interior vertices average
// all neighbours; boundary vertices average themselves and their boundary neighbours (vcglib's
// AccumulateLaplacianInfo policy, docs/algorithms.md §4.1). Isolated vertices do not move.
void umbrella_step(const VertexAdjacency& adj, const std::vector<std::uint8_t>& boundary, const std::vector<double>& in,
                   std::vector<double>& out, double factor) {
  detail::parallel_for(adj.num_vertices(), [&](std::size_t v) {
    const std::uint32_t begin = adj.offsets[v], end = adj.offsets[v + 1];
    double sx = 0, sy = 0, sz = 0;
    std::uint32_t count = 0;
    if (boundary[v]) {
      sx = in[3 * v];
      sy = in[3 * v + 1];
      sz = in[3 * v + 2];
      count = 1;
    }
    for (std::uint32_t k = begin; k < end; ++k) {
      if (boundary[v] && adj.edge_faces[k] != 1) continue;
      const std::size_t u = adj.neighbours[k];
      sx += in[3 * u];
      sy += in[3 * u + 1];
      sz += in[3 * u + 2];
      ++count;
    }
    if (count == 0) {
      out[3 * v] = in[3 * v];
      out[3 * v + 1] = in[3 * v + 1];
      out[3 * v + 2] = in[3 * v + 2];
      return;
    }
    const double n = double(count);
    out[3 * v] = in[3 * v] + factor * (sx / n - in[3 * v]);
    out[3 * v + 1] = in[3 * v + 1] + factor * (sy / n - in[3 * v + 1]);
    out[3 * v + 2] = in[3 * v + 2] + factor * (sz / n - in[3 * v + 2]);
  });
}

void validate_iterations(int iterations, const char* attack) {
  require(iterations >= 0 && iterations <= kMaxIterations,
          std::string(attack) + ": iterations must be in [0, " + std::to_string(kMaxIterations) + "]");
}

struct Validate {
  void operator()(const NoiseOptions& o) const {
    require(finite(o.amplitude) && o.amplitude >= 0, "noise: amplitude must be a finite number ≥ 0");
  }
  void operator()(const TaubinOptions& o) const {
    require(finite(o.lambda) && finite(o.mu), "taubin: lambda and mu must be finite");
    validate_iterations(o.iterations, "taubin");
  }
  void operator()(const LaplacianOptions& o) const {
    require(finite(o.lambda), "laplacian: lambda must be finite");
    validate_iterations(o.iterations, "laplacian");
  }
  void operator()(const QuantizeOptions& o) const {
    require(o.bits >= 1 && o.bits <= 32, "quantize: bits must be in [1, 32]");
  }
  void operator()(const RotateOptions& o) const {
    require(finite(o.x_degrees) && finite(o.y_degrees) && finite(o.z_degrees), "rotate: angles must be finite");
  }
  void operator()(const ScaleOptions& o) const {
    require(finite(o.factor) && o.factor != 0, "scale: factor must be finite and non-zero");
  }
  void operator()(const TranslateOptions& o) const {
    require(finite(o.by[0]) && finite(o.by[1]) && finite(o.by[2]), "translate: by must be three finite numbers");
  }
  void operator()(const SimilarityOptions& o) const {
    require(finite(o.min_scale) && finite(o.max_scale) && o.min_scale > 0 && o.min_scale <= o.max_scale,
            "similarity: need 0 < min_scale ≤ max_scale");
    require(finite(o.translation) && o.translation >= 0, "similarity: translation must be finite and ≥ 0");
  }
};

const char* pivot_name(Pivot p) { return p == Pivot::origin ? "origin" : "centroid"; }

Affine about_pivot(const Mesh& mesh, Affine a, Pivot pivot) {
  if (pivot == Pivot::origin) return a;
  // x' = c + M(x − c) = M·x + (c − M·c).
  const std::array<double, 3> c = vertex_centroid(mesh);
  const auto& m = a.matrix;
  for (int r = 0; r < 3; ++r) a.offset[r] = c[r] - ((m[3 * r] * c[0] + m[3 * r + 1] * c[1]) + m[3 * r + 2] * c[2]);
  return a;
}

std::array<double, 9> multiply(const std::array<double, 9>& a, const std::array<double, 9>& b) {
  std::array<double, 9> r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r[3 * i + j] = (a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j]) + a[3 * i + 2] * b[6 + j];
  return r;
}

}  // namespace

// ---- neighbourhoods -------------------------------------------------------------------------

bool VertexAdjacency::boundary_vertex(std::size_t v) const noexcept {
  for (std::uint32_t k = offsets[v]; k < offsets[v + 1]; ++k)
    if (edge_faces[k] == 1) return true;
  return false;
}

VertexAdjacency vertex_adjacency(const Mesh& mesh) {
  const std::size_t n = mesh.num_vertices(), nf = mesh.num_faces();
  if (nf > (std::numeric_limits<std::uint32_t>::max() - 1) / 6)
    throw InputError("", "", "too many faces for the 32-bit adjacency (" + std::to_string(nf) + ")");
  // Every face gives each of its corners its two other vertices; the multiplicity of u in v's raw
  // list is then the number of faces on the edge {v, u}.
  std::vector<std::uint32_t> raw_offsets(n + 1, 0);
  for (std::size_t i = 0; i < 3 * nf; ++i) {
    if (mesh.faces[i] >= n)
      throw InputError("", "face " + std::to_string(i / 3),
                       "vertex index " + std::to_string(mesh.faces[i]) + " out of range");
    raw_offsets[mesh.faces[i] + 1] += 2;
  }
  for (std::size_t v = 0; v < n; ++v) raw_offsets[v + 1] += raw_offsets[v];
  std::vector<std::uint32_t> raw(raw_offsets[n]);
  {
    std::vector<std::uint32_t> fill(raw_offsets.begin(), raw_offsets.end() - 1);
    for (std::size_t f = 0; f < nf; ++f) {
      const std::uint32_t* t = &mesh.faces[3 * f];
      for (int c = 0; c < 3; ++c) {
        raw[fill[t[c]]++] = t[(c + 1) % 3];
        raw[fill[t[c]]++] = t[(c + 2) % 3];
      }
    }
  }
  // Sort each list and count its distinct neighbours; then write the neighbours and their
  // multiplicities straight into the compact arrays.
  std::vector<std::uint32_t> unique_count(n, 0);
  detail::parallel_for(n, [&](std::size_t v) {
    const std::uint32_t b = raw_offsets[v], e = raw_offsets[v + 1];
    std::sort(raw.begin() + b, raw.begin() + e);
    std::uint32_t u = 0;
    for (std::uint32_t k = b; k < e; ++k) u += (k == b || raw[k] != raw[k - 1]) ? 1 : 0;
    unique_count[v] = u;
  });
  VertexAdjacency adj;
  adj.offsets.assign(n + 1, 0);
  for (std::size_t v = 0; v < n; ++v) adj.offsets[v + 1] = adj.offsets[v] + unique_count[v];
  adj.neighbours.resize(adj.offsets[n]);
  adj.edge_faces.resize(adj.offsets[n]);
  detail::parallel_for(n, [&](std::size_t v) {
    const std::uint32_t b = raw_offsets[v], e = raw_offsets[v + 1];
    std::uint32_t w = adj.offsets[v];
    for (std::uint32_t k = b; k < e;) {
      std::uint32_t j = k;
      while (j < e && raw[j] == raw[k]) ++j;
      adj.neighbours[w] = raw[k];
      adj.edge_faces[w] = j - k;
      ++w;
      k = j;
    }
  });
  return adj;
}

double mean_edge_length(const Mesh& mesh) { return mean_edge_length(mesh, vertex_adjacency(mesh)); }

double mean_edge_length(const Mesh& mesh, const VertexAdjacency& adj) {
  const auto& P = mesh.positions;
  // Each undirected edge is counted once, from its smaller endpoint, in index order.
  double total = detail::parallel_sum<double>(adj.num_vertices(), [&](std::size_t v) {
    double s = 0;
    for (std::uint32_t k = adj.offsets[v]; k < adj.offsets[v + 1]; ++k) {
      const std::size_t u = adj.neighbours[k];
      if (u <= v) continue;
      const double dx = P[3 * u] - P[3 * v], dy = P[3 * u + 1] - P[3 * v + 1], dz = P[3 * u + 2] - P[3 * v + 2];
      s += std::sqrt(dx * dx + dy * dy + dz * dz);
    }
    return s;
  });
  std::size_t edges = adj.neighbours.size() / 2;
  return edges == 0 ? 0.0 : total / double(edges);
}

std::array<double, 3> vertex_centroid(const Mesh& mesh) {
  const std::size_t n = mesh.num_vertices();
  if (n == 0) return {0, 0, 0};
  const auto& P = mesh.positions;
  Vec3 s = detail::parallel_sum<Vec3>(n, [&](std::size_t v) { return Vec3{P[3 * v], P[3 * v + 1], P[3 * v + 2]}; });
  const double dn = double(n);
  return {s.x / dn, s.y / dn, s.z / dn};
}

double mean_centroid_distance(const Mesh& mesh) {
  const std::size_t n = mesh.num_vertices();
  if (n == 0) return 0.0;
  const std::array<double, 3> c = vertex_centroid(mesh);
  const auto& P = mesh.positions;
  double total = detail::parallel_sum<double>(n, [&](std::size_t v) {
    const double dx = P[3 * v] - c[0], dy = P[3 * v + 1] - c[1], dz = P[3 * v + 2] - c[2];
    return std::sqrt(dx * dx + dy * dy + dz * dz);
  });
  return total / double(n);
}

// ---- noise ----------------------------------------------------------------------------------

double add_noise(Mesh& mesh, const NoiseOptions& o, const std::string& file) {
  Validate{}(o);
  double l = 0;
  if (o.relative_to == NoiseScale::edge) {
    l = mean_edge_length(mesh);
    if (!(l > 0))
      throw InputError(file, "", "noise relative to the edge length: the mesh has no edge of non-zero length");
  } else {
    l = mean_centroid_distance(mesh);
    if (!(l > 0)) throw InputError(file, "", "noise relative to the centroid: all vertices coincide");
  }
  const double a = o.amplitude * l;
  auto& P = mesh.positions;
  const std::uint64_t seed = o.seed;
  if (o.distribution == NoiseDistribution::uniform) {
    detail::parallel_for(P.size(), [&](std::size_t i) { P[i] += a * symmetric_from_bits(random_bits(seed, i)); });
  } else {
    detail::parallel_for(P.size(), [&](std::size_t i) {
      P[i] += a * gaussian_from_bits(random_bits(seed, 2 * i), random_bits(seed, 2 * i + 1));
    });
  }
  return l;
}

// ---- smoothing ------------------------------------------------------------------------------

void laplacian_smooth(Mesh& mesh, const LaplacianOptions& o) {
  Validate{}(o);
  if (o.iterations == 0) return;
  laplacian_smooth(mesh, vertex_adjacency(mesh), o);
}

void taubin_smooth(Mesh& mesh, const TaubinOptions& o) {
  Validate{}(o);
  if (o.iterations == 0) return;
  taubin_smooth(mesh, vertex_adjacency(mesh), o);
}

void laplacian_smooth(Mesh& mesh, const VertexAdjacency& adj, const LaplacianOptions& o) {
  Validate{}(o);
  if (adj.num_vertices() != mesh.num_vertices()) throw Error("", "", "internal: adjacency does not match the mesh");
  const auto boundary = boundary_flags(adj);
  std::vector<double> tmp(mesh.positions.size());
  for (int it = 0; it < o.iterations; ++it) {
    umbrella_step(adj, boundary, mesh.positions, tmp, o.lambda);
    mesh.positions.swap(tmp);
  }
}

void taubin_smooth(Mesh& mesh, const VertexAdjacency& adj, const TaubinOptions& o) {
  Validate{}(o);
  if (adj.num_vertices() != mesh.num_vertices()) throw Error("", "", "internal: adjacency does not match the mesh");
  const auto boundary = boundary_flags(adj);
  std::vector<double> tmp(mesh.positions.size());
  for (int it = 0; it < o.iterations; ++it) {
    umbrella_step(adj, boundary, mesh.positions, tmp, o.lambda);  // shrink
    umbrella_step(adj, boundary, tmp, mesh.positions, o.mu);      // inflate, from the λ result
  }
}

// ---- quantization ---------------------------------------------------------------------------

void quantize(Mesh& mesh, const QuantizeOptions& o) {
  Validate{}(o);
  const std::size_t n = mesh.num_vertices();
  if (n == 0) return;
  auto& P = mesh.positions;
  const double levels = std::ldexp(1.0, o.bits) - 1.0;  // exact for bits ≤ 32
  for (int k = 0; k < 3; ++k) {
    double lo = P[k], hi = P[k];
    for (std::size_t v = 1; v < n; ++v) {
      lo = std::min(lo, P[3 * v + k]);
      hi = std::max(hi, P[3 * v + k]);
    }
    if (!(hi > lo)) continue;
    const double step = (hi - lo) / levels;
    detail::parallel_for(n, [&](std::size_t v) {
      double q = std::floor((P[3 * v + k] - lo) / step + 0.5);
      q = std::min(std::max(q, 0.0), levels);
      P[3 * v + k] = lo + q * step;
    });
  }
}

// ---- global transforms ----------------------------------------------------------------------

Affine rotation_matrix(double xd, double yd, double zd) {
  double sx, cx, sy, cy, sz, cz;
  portable_sincos_degrees(xd, sx, cx);
  portable_sincos_degrees(yd, sy, cy);
  portable_sincos_degrees(zd, sz, cz);
  const std::array<double, 9> rx{1, 0, 0, 0, cx, -sx, 0, sx, cx};
  const std::array<double, 9> ry{cy, 0, sy, 0, 1, 0, -sy, 0, cy};
  const std::array<double, 9> rz{cz, -sz, 0, sz, cz, 0, 0, 0, 1};
  Affine a;
  a.matrix = multiply(rz, multiply(ry, rx));
  return a;
}

void apply_affine(Mesh& mesh, const Affine& a) {
  auto& P = mesh.positions;
  const auto& m = a.matrix;
  const auto& t = a.offset;
  detail::parallel_for(mesh.num_vertices(), [&](std::size_t v) {
    const double x = P[3 * v], y = P[3 * v + 1], z = P[3 * v + 2];
    for (int r = 0; r < 3; ++r) P[3 * v + r] = ((m[3 * r] * x + m[3 * r + 1] * y) + m[3 * r + 2] * z) + t[r];
  });
}

void rotate(Mesh& mesh, const RotateOptions& o) {
  Validate{}(o);
  apply_affine(mesh, about_pivot(mesh, rotation_matrix(o.x_degrees, o.y_degrees, o.z_degrees), o.about));
}

void scale(Mesh& mesh, const ScaleOptions& o) {
  Validate{}(o);
  Affine a;
  a.matrix = {o.factor, 0, 0, 0, o.factor, 0, 0, 0, o.factor};
  apply_affine(mesh, about_pivot(mesh, a, o.about));
}

void translate(Mesh& mesh, const TranslateOptions& o) {
  Validate{}(o);
  auto& P = mesh.positions;
  detail::parallel_for(P.size(), [&](std::size_t i) { P[i] += o.by[i % 3]; });
}

SimilarityTransform similarity(Mesh& mesh, const SimilarityOptions& o) {
  Validate{}(o);
  // Uniform rotation from a uniform unit quaternion (Shoemake, "Uniform random rotations",
  // Graphics Gems III, 1992), stream indices 0-2; scale index 3; translation indices 4-6.
  SplitMix64 rng(o.seed);
  const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
  double s2, c2, s3, c3;
  portable_sincos_turns(u2, s2, c2);
  portable_sincos_turns(u3, s3, c3);
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  const double qx = a * s2, qy = a * c2, qz = b * s3, qw = b * c3;
  const double s = o.min_scale + (o.max_scale - o.min_scale) * rng.uniform();
  const double reach = o.translation * bbox_diagonal(mesh);
  SimilarityTransform result;
  result.scale = s;
  result.rotation = {qx, qy, qz, qw};
  Affine& t = result.transform;
  const std::array<double, 9> q{1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw),     2 * (qx * qz + qy * qw),
                                2 * (qx * qy + qz * qw),     1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw),
                                2 * (qx * qz - qy * qw),     2 * (qy * qz + qx * qw),     1 - 2 * (qx * qx + qy * qy)};
  for (int i = 0; i < 9; ++i) t.matrix[i] = s * q[i];
  for (int k = 0; k < 3; ++k) t.offset[k] = reach * rng.symmetric();
  apply_affine(mesh, t);
  return result;
}

// ---- one attack as data ---------------------------------------------------------------------

const char* attack_name(const Attack& attack) {
  static const char* const names[] = {"noise",  "taubin", "laplacian", "quantize",
                                      "rotate", "scale",  "translate", "similarity"};
  return names[attack.index()];
}

void validate_attack(const Attack& attack) { std::visit(Validate{}, attack); }

AttackReport apply_attack(Mesh& mesh, const Attack& attack, const std::string& file) {
  validate_attack(attack);
  AttackReport r;
  r.name = attack_name(attack);
  if (auto* o = std::get_if<NoiseOptions>(&attack)) {
    const double l = add_noise(mesh, *o, file);
    r.numbers = {{"amplitude", o->amplitude}, {"scale_length", l}, {"absolute_amplitude", o->amplitude * l}};
    r.integers = {{"seed", o->seed}};
    r.words = {{"relative_to", o->relative_to == NoiseScale::edge ? "edge" : "centroid"},
               {"distribution", o->distribution == NoiseDistribution::uniform ? "uniform" : "gaussian"}};
  } else if (auto* t = std::get_if<TaubinOptions>(&attack)) {
    taubin_smooth(mesh, *t);
    r.numbers = {{"lambda", t->lambda}, {"mu", t->mu}};
    r.integers = {{"iterations", std::uint64_t(t->iterations)}};
    r.words = {{"weights", "uniform"}, {"boundary", "vcglib"}};
  } else if (auto* l = std::get_if<LaplacianOptions>(&attack)) {
    laplacian_smooth(mesh, *l);
    r.numbers = {{"lambda", l->lambda}};
    r.integers = {{"iterations", std::uint64_t(l->iterations)}};
    r.words = {{"weights", "uniform"}, {"boundary", "vcglib"}};
  } else if (auto* q = std::get_if<QuantizeOptions>(&attack)) {
    quantize(mesh, *q);
    r.integers = {{"bits", std::uint64_t(q->bits)}};
  } else if (auto* ro = std::get_if<RotateOptions>(&attack)) {
    rotate(mesh, *ro);
    r.numbers = {{"x", ro->x_degrees}, {"y", ro->y_degrees}, {"z", ro->z_degrees}};
    r.words = {{"about", pivot_name(ro->about)}, {"order", "Rz*Ry*Rx"}};
  } else if (auto* sc = std::get_if<ScaleOptions>(&attack)) {
    scale(mesh, *sc);
    r.numbers = {{"factor", sc->factor}};
    r.words = {{"about", pivot_name(sc->about)}};
  } else if (auto* tr = std::get_if<TranslateOptions>(&attack)) {
    translate(mesh, *tr);
    r.numbers = {{"x", tr->by[0]}, {"y", tr->by[1]}, {"z", tr->by[2]}};
  } else if (auto* si = std::get_if<SimilarityOptions>(&attack)) {
    const SimilarityTransform st = similarity(mesh, *si);
    const Affine& a = st.transform;
    r.numbers = {{"min_scale", si->min_scale},     {"max_scale", si->max_scale},
                 {"translation", si->translation}, {"scale", st.scale},
                 {"offset_x", a.offset[0]},        {"offset_y", a.offset[1]},
                 {"offset_z", a.offset[2]},        {"quaternion_x", st.rotation[0]},
                 {"quaternion_y", st.rotation[1]}, {"quaternion_z", st.rotation[2]},
                 {"quaternion_w", st.rotation[3]}};
    r.integers = {{"seed", si->seed}};
  }
  return r;
}

}  // namespace wm
