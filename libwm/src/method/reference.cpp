// Reference detection: alignment of a suspect to REF and resampling of REF's vertices on it.
// See wm/reference.hpp for the method and docs/reference.md for the measurements.
#include "wm/reference.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/parallel.hpp"
#include "compare/bvh.hpp"
#include "wm/compare.hpp"
#include "wm/error.hpp"
#include "wm/normalize.hpp"
#include "wm/wavelet.hpp"

namespace wm {

using V3 = Eigen::Vector3d;
using M3 = Eigen::Matrix3d;

namespace detail {

// Area-weighted centroid, second moments about it, and RMS radius of a surface.
struct Moments {
  V3 centroid = V3::Zero();
  M3 axes = M3::Identity();  // columns: principal axes, decreasing variance
  double radius = 0.0;       // √(trace of the covariance)
};

struct ReferenceData {
  std::string name;
  Document source;  // REF's, without its bytes and resources (Reference::resampled_stream)
  Mesh mesh;        // REF in its file's coordinates
  Hierarchy hierarchy;
  Wavelets wavelets;  // REF's own coefficients: the detail directions
  // Per level, per odd vertex: the sum of the unit area-weighted vertex normals of M^l at its
  // two parents (REF's positions), the line direction of ResampleMode::normal_line.
  std::vector<std::vector<double>> normals;
  std::vector<std::uint32_t> level;  // vertex_levels of the hierarchy
  SurfaceBvh bvh;                    // REF's surface, for ICP
  // REF's coarse level M^c for the ICP starts (stages A and B of align), when REF has more than
  // kStartFaces faces; null otherwise (the starts then run on `bvh`).
  std::unique_ptr<SurfaceBvh> start_bvh;
  Moments moments;
  Pose pose;  // REF's normalization: the frame of the marker
  double diagonal = 0.0;
  ReferenceOptions options;
  explicit ReferenceData(Mesh m) : mesh(std::move(m)), bvh(mesh) {}
};

}  // namespace detail

namespace {

using detail::Moments;
using detail::SurfaceBvh;

V3 vec(const std::vector<double>& p, std::size_t v) { return V3(p[3 * v], p[3 * v + 1], p[3 * v + 2]); }

double face_area(const Mesh& m, std::size_t f) {
  const V3 a = vec(m.positions, m.faces[3 * f]), b = vec(m.positions, m.faces[3 * f + 1]),
           c = vec(m.positions, m.faces[3 * f + 2]);
  return 0.5 * (b - a).cross(c - a).norm();
}

bool has_area(const Mesh& m) {
  for (std::size_t f = 0; f < m.num_faces(); ++f)
    if (face_area(m, f) > 0) return true;
  return false;
}

// Moments of the surface (each face as its centroid, weighted by area, plus the face's own
// spread: the exact second moment of a uniform triangle, (Σ a·aᵀ + (Σa)(Σa)ᵀ)/12 about zero).
Moments surface_moments(const Mesh& m) {
  Moments r;
  double area = 0;
  V3 first = V3::Zero();
  M3 second = M3::Zero();
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    const double A = face_area(m, f);
    if (!(A > 0)) continue;
    const V3 a = vec(m.positions, m.faces[3 * f]), b = vec(m.positions, m.faces[3 * f + 1]),
             c = vec(m.positions, m.faces[3 * f + 2]);
    const V3 s = a + b + c;
    area += A;
    first += A * s / 3.0;
    second += A * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose()) / 12.0;
  }
  r.centroid = first / area;
  const M3 cov = second / area - r.centroid * r.centroid.transpose();
  Eigen::SelfAdjointEigenSolver<M3> es(cov);
  for (int k = 0; k < 3; ++k) r.axes.col(k) = es.eigenvectors().col(2 - k);
  r.radius = std::sqrt(std::max(0.0, cov.trace()));
  return r;
}

struct Similarity {
  M3 R = M3::Identity();
  double s = 1.0;
  V3 t = V3::Zero();
  V3 operator()(const V3& x) const { return s * (R * x) + t; }
};

// The 24 rotations that map the suspect's principal axes onto REF's, up to the signs and order
// of the axes.
std::vector<Similarity> starts(const Moments& suspect, const Moments& ref) {
  std::vector<Similarity> out;
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& p : perms)
    for (int signs = 0; signs < 8; ++signs) {
      M3 P = M3::Zero();
      for (int k = 0; k < 3; ++k) P(k, p[k]) = (signs >> k) & 1 ? -1.0 : 1.0;
      Similarity S;
      S.R = ref.axes * P * suspect.axes.transpose();
      if (S.R.determinant() < 0) continue;
      S.s = suspect.radius > 0 ? ref.radius / suspect.radius : 1.0;
      S.t = ref.centroid - S.s * (S.R * suspect.centroid);
      out.push_back(S);
    }
  return out;
}

// Stratified area samples of the suspect.
std::vector<V3> area_samples(const Mesh& m, std::size_t count, std::uint64_t seed) {
  const std::vector<double> cum = cumulative_face_area(m);
  std::vector<V3> out(count);
  detail::parallel_for(count, [&](std::size_t i) {
    const auto p = surface_sample(m, cum, i, count, seed);
    out[i] = V3(p[0], p[1], p[2]);
  });
  return out;
}

struct IcpState {
  Similarity T;
  double rms = 0;  // of the kept pairs, REF units
  int iterations = 0;
};

// One trimmed point-to-plane ICP step (Chen & Medioni 1992, with scale): pair, keep the
// shortest `trim` share, and solve the linearized problem for a small rotation ω, a scale change
// σ and a translation τ about the kept points' centroid c,
//     min Σ (n_i · (x_i + σ(x_i − c) + ω × (x_i − c) + τ − y_i))²,
// x_i the moved sample, y_i its closest point on REF, n_i the normal there; then T ← U∘T. Returns
// the RMS point distance of the kept pairs BEFORE the update (the cost of T as it was).
double icp_step(const SurfaceBvh& ref, const std::vector<V3>& samples, double trim, double radius, Similarity& T) {
  const std::size_t n = samples.size();
  std::vector<V3> moved(n), partner(n), normal(n);
  std::vector<double> d2(n);
  detail::parallel_for(
      n,
      [&](std::size_t i) {
        moved[i] = T(samples[i]);
        const auto c = ref.closest(moved[i].data(), radius * radius);
        partner[i] = V3(c.point[0], c.point[1], c.point[2]);
        normal[i] = V3(c.normal[0], c.normal[1], c.normal[2]);
        d2[i] = c.squared;
      },
      64);
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::size_t keep = std::min(n, std::max<std::size_t>(8, std::size_t(std::ceil(trim * double(n)))));
  std::sort(order.begin(), order.end(),
            [&](std::uint32_t a, std::uint32_t b) { return d2[a] != d2[b] ? d2[a] < d2[b] : a < b; });
  // Samples with no REF surface within the search radius are never paired.
  while (keep > 0 && !std::isfinite(d2[order[keep - 1]])) --keep;
  if (keep < 8) return std::numeric_limits<double>::infinity();
  double sum = 0;
  V3 c = V3::Zero();
  for (std::size_t k = 0; k < keep; ++k) {
    sum += d2[order[k]];
    c += moved[order[k]];
  }
  c /= double(keep);
  const double rms = std::sqrt(sum / double(keep));
  Eigen::Matrix<double, 7, 7> A = Eigen::Matrix<double, 7, 7>::Zero();
  Eigen::Matrix<double, 7, 1> b = Eigen::Matrix<double, 7, 1>::Zero();
  double spread = 0;
  for (std::size_t k = 0; k < keep; ++k) {
    const std::uint32_t i = order[k];
    const V3 x = moved[i] - c, &nn = normal[i];
    Eigen::Matrix<double, 7, 1> J;
    J << x.cross(nn), nn.dot(x), nn;
    A += J * J.transpose();
    b -= J * nn.dot(moved[i] - partner[i]);
    spread += x.squaredNorm();
  }
  // A little damping, in the units of each unknown, for shapes that leave a motion free (a
  // sphere's rotations, a plane's sliding): the free part then stays where it is.
  const double r2 = spread / double(keep);
  for (int k = 0; k < 3; ++k) A(k, k) += 1e-9 * r2 * double(keep);
  A(3, 3) += 1e-9 * r2 * double(keep);
  for (int k = 4; k < 7; ++k) A(k, k) += 1e-9 * double(keep);
  const Eigen::Matrix<double, 7, 1> x = A.ldlt().solve(b);
  if (!x.allFinite()) return rms;
  const V3 omega = x.head<3>();
  const double angle = omega.norm();
  const M3 Rw = angle > 0 ? M3(Eigen::AngleAxisd(angle, omega / angle)) : M3::Identity();
  const double grow = 1.0 + x(3);
  if (!(grow > 0)) return rms;
  Similarity U;
  U.R = Rw * T.R;
  U.s = grow * T.s;
  U.t = c + grow * (Rw * (T.t - c)) + V3(x(4), x(5), x(6));
  T = U;
  return rms;
}

IcpState run_icp(const SurfaceBvh& ref, const std::vector<V3>& samples, double trim, double radius, Similarity T,
                 int max_iterations, bool until_converged) {
  // The state returned is the last one whose cost was measured and was the lowest so far.
  IcpState st;
  st.T = T;
  st.rms = std::numeric_limits<double>::infinity();
  for (int it = 0; it < max_iterations; ++it) {
    const Similarity current = T;
    const double rms = icp_step(ref, samples, trim, radius, T);  // the cost of `current`; T is refitted
    st.iterations = it + 1;
    if (!(rms < st.rms)) break;  // trimming changed the pairs and the refit made it worse
    const double gain = st.rms - rms;
    st.T = current;
    st.rms = rms;
    if (until_converged && gain <= 1e-4 * rms) break;
  }
  return st;
}

// Alignment of the suspect (already area-sampled) to REF: every start briefly, the best refined.
IcpState align(const detail::ReferenceData& R, const Mesh& suspect, ReferenceAlignment& report) {
  const ReferenceOptions& o = R.options;
  const std::vector<V3> samples = area_samples(suspect, o.icp_samples, o.seed);
  // Stage A: every start, a few iterations on a sixteenth of the samples; stage B: the best
  // kKeptStarts, more iterations on a quarter; then the best is refined on all of them.
  auto every = [&](std::size_t step) {
    std::vector<V3> out;
    for (std::size_t i = 0; i < samples.size(); i += step) out.push_back(samples[i]);
    return out;
  };
  const std::vector<V3> few = every(16), quarter = every(4);
  const double radius = kPairRadius * R.diagonal;
  const std::vector<Similarity> S = starts(surface_moments(suspect), R.moments);
  const SurfaceBvh& coarse = R.start_bvh ? *R.start_bvh : R.bvh;
  std::vector<std::pair<double, std::size_t>> rank;
  std::vector<IcpState> trial(S.size());
  for (std::size_t k = 0; k < S.size(); ++k) {
    trial[k] = run_icp(coarse, few, o.trim, radius, S[k], kStartIterations, false);
    rank.push_back({trial[k].rms, k});
  }
  std::sort(rank.begin(), rank.end());
  IcpState best;
  best.rms = std::numeric_limits<double>::infinity();
  for (std::size_t j = 0; j < std::min(kKeptStarts, rank.size()); ++j) {
    IcpState st = run_icp(coarse, quarter, o.trim, radius, trial[rank[j].second].T, 2 * kStartIterations, false);
    if (st.rms < best.rms) best = st;
  }
  IcpState fine = run_icp(R.bvh, samples, o.trim, radius, best.T, o.icp_iterations, true);
  report.starts = S.size();
  report.iterations = fine.iterations;
  report.residual = R.diagonal > 0 ? fine.rms / R.diagonal : 0.0;
  report.scale = fine.T.s;
  for (int r = 0; r < 3; ++r) {
    report.translation[std::size_t(r)] = fine.T.t(r);
    for (int c = 0; c < 3; ++c) report.rotation[std::size_t(3 * r + c)] = fine.T.R(r, c);
  }
  return fine;
}

// The suspect's positions moved by T (its faces are used as they are).
std::vector<double> transformed(const Mesh& m, const Similarity& T) {
  std::vector<double> out(m.positions.size());
  detail::parallel_for(m.num_vertices(), [&](std::size_t v) {
    const V3 y = T(vec(m.positions, v));
    for (int k = 0; k < 3; ++k) out[3 * v + std::size_t(k)] = y(k);
  });
  return out;
}

void put(std::vector<double>& p, std::size_t v, const V3& x) {
  for (int k = 0; k < 3; ++k) p[3 * v + std::size_t(k)] = x(k);
}

// For each level l and odd vertex of W^l: n(a) + n(b), n the unit area-weighted vertex normal
// of M^l (REF's positions). Serial sums: the same bits for any thread count.
std::vector<std::vector<double>> level_normals(const Hierarchy& h, const std::vector<double>& P) {
  std::vector<std::vector<double>> out(h.levels.size());
  std::vector<double> n(P.size());
  for (std::size_t l = 0; l < h.levels.size(); ++l) {
    const HierarchyLevel& L = h.levels[l];
    std::fill(n.begin(), n.end(), 0.0);
    for (std::size_t f = 0; f < L.num_faces(); ++f) {
      const std::uint32_t* c = &L.faces[3 * f];
      const V3 a = vec(P, c[0]), b = vec(P, c[1]), e = vec(P, c[2]);
      const V3 fn = (b - a).cross(e - a);
      for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 3; ++j) n[3 * std::size_t(c[k]) + std::size_t(j)] += fn(j);
    }
    out[l].resize(3 * L.num_odd());
    for (std::size_t i = 0; i < L.num_odd(); ++i) {
      V3 sum = V3::Zero();
      for (int k = 0; k < 2; ++k) {
        const V3 x = vec(n, L.parents[2 * i + std::size_t(k)]);
        const double len = x.norm();
        if (len > 0) sum += x / len;
      }
      put(out[l], i, sum);
    }
  }
  return out;
}

// A closest point q of p is taken only within the bound and where p − q is along the surface's
// normal at q (|cos| ≥ kNormalCosine) or p is on the surface: a p beyond the suspect's border
// (a cropped region) has its closest point on the border, off to the side, and is refused.
constexpr double kNormalCosine = 0.9;
bool accept(const double* p, const SurfaceBvh::Closest& c, double bound) {
  if (!(c.squared <= bound * bound)) return false;
  const double d = std::sqrt(c.squared);
  if (d <= 1e-9 * bound) return true;
  const double along =
      (p[0] - c.point[0]) * c.normal[0] + (p[1] - c.point[1]) * c.normal[1] + (p[2] - c.point[2]) * c.normal[2];
  return std::fabs(along) >= kNormalCosine * d;
}

// Base vertices (and any vertex outside the hierarchy that a face uses): the accepted closest
// point, else REF's position.
void resample_base(const detail::ReferenceData& R, const SurfaceBvh& suspect, const std::vector<char>& used,
                   std::vector<double>& out, std::vector<char>& resolved) {
  const double bound = R.options.base_bound * R.diagonal;
  detail::parallel_for(R.mesh.num_vertices(), [&](std::size_t v) {
    if (!used[v] || (R.level[v] != 0 && R.level[v] != kNotInHierarchy)) return;
    const double* p = &R.mesh.positions[3 * v];
    const auto c = suspect.closest(p);
    if (accept(p, c, bound)) {
      put(out, v, V3(c.point[0], c.point[1], c.point[2]));
      resolved[v] = 1;
    }
  });
}

// The odd vertices of level l, from their resampled parents (see wm/reference.hpp, step 2).
void resample_level(const detail::ReferenceData& R, const SurfaceBvh& suspect, int l, std::vector<double>& out,
                    std::vector<char>& resolved) {
  const HierarchyLevel& L = R.hierarchy.levels[std::size_t(l)];
  const std::vector<double>& W = R.wavelets.levels[std::size_t(l)];
  const std::vector<double>& P = R.mesh.positions;
  detail::parallel_for(L.num_odd(), [&](std::size_t i) {
    const std::uint32_t v = L.odd[i], a = L.parents[2 * i], b = L.parents[2 * i + 1];
    const V3 m = 0.5 * (vec(out, a) + vec(out, b));
    const double edge = (vec(P, a) - vec(P, b)).norm();
    const double bound = R.options.detail_bound * edge;
    put(out, v, m);  // unresolved: the prediction, a zero coefficient
    // A parent that found no surface sits on the prediction of coarser ones, off the surface: a
    // line from there would meet the surface at a distance that measures that error, not w.
    if (!resolved[a] || !resolved[b]) return;
    if (R.options.mode == ResampleMode::closest) {
      const auto c = suspect.closest(&P[3 * std::size_t(v)]);
      if (accept(&P[3 * std::size_t(v)], c, bound)) {
        put(out, v, V3(c.point[0], c.point[1], c.point[2]));
        resolved[v] = 1;
      }
      return;
    }
    V3 d = R.options.mode == ResampleMode::normal_line ? vec(R.normals[std::size_t(l)], i)
                                                       : V3(W[3 * i], W[3 * i + 1], W[3 * i + 2]);
    const double len = d.norm();
    if (len > 1e-12 * edge) {
      d /= len;
      double t = 0;
      if (suspect.nearest_crossing(m.data(), d.data(), bound, &t)) {
        put(out, v, m + t * d);
        resolved[v] = 1;
      }
      return;
    }
    const auto c = suspect.closest(m.data());
    if (accept(m.data(), c, bound)) {
      put(out, v, V3(c.point[0], c.point[1], c.point[2]));
      resolved[v] = 1;
    }
  });
}

// The ICP starts' surface (see wm/reference.hpp, step 1): REF's finest level M^c with at most
// kStartFaces faces, or null when REF itself has no more.
std::unique_ptr<SurfaceBvh> start_surface(const Hierarchy& h, const Mesh& ref) {
  if (ref.num_faces() <= kStartFaces) return nullptr;
  for (std::size_t l = h.levels.size(); l-- > 0;)
    if (h.levels[l].num_faces() <= kStartFaces)
      return std::make_unique<SurfaceBvh>(Mesh{ref.positions, h.levels[l].faces});
  return nullptr;  // even the base is larger: the starts use REF
}

}  // namespace

void validate(const ReferenceOptions& o) {
  if (o.icp_samples < 256) throw UsageError("reference: icp_samples must be at least 256");
  if (o.icp_iterations < 1) throw UsageError("reference: icp_iterations must be at least 1");
  if (!(o.trim > 0 && o.trim <= 1)) throw UsageError("reference: trim must be in (0, 1]");
  if (!(o.base_bound > 0) || !std::isfinite(o.base_bound)) throw UsageError("reference: base_bound must be > 0");
  if (!(o.detail_bound > 0) || !std::isfinite(o.detail_bound)) throw UsageError("reference: detail_bound must be > 0");
}

Reference::Reference(const Stream& ref, const ReferenceOptions& options) {
  validate(options);
  Mesh m;
  m.positions = positions_in_source_pose(ref);
  m.faces = ref.source.mesh.faces;
  validate_mesh(m, ref.source.name);
  if (!has_area(m)) throw InputError(ref.source.name, "", "the reference has no face of non-zero area");
  auto d = std::make_unique<detail::ReferenceData>(std::move(m));
  d->name = ref.source.name;
  d->source = ref.source;
  std::vector<std::uint8_t>().swap(d->source.bytes);  // not copied per suspect (resampled_stream)
  std::vector<Resource>().swap(d->source.resources);
  d->options = options;
  HierarchyOptions ho;
  ho.name = d->name;
  d->hierarchy = recover_hierarchy(d->mesh, ho);
  if (d->hierarchy.depth() == 0)
    throw InputError(d->name, "", "the reference is not semi-regular: " + d->hierarchy.stop_reason);
  d->wavelets = analyze_lazy(d->hierarchy, d->mesh.positions);
  d->level = vertex_levels(d->hierarchy);
  d->normals = level_normals(d->hierarchy, d->mesh.positions);
  d->start_bvh = start_surface(d->hierarchy, d->mesh);
  d->moments = surface_moments(d->mesh);
  d->pose = compute_pose(d->mesh, {}, d->name);
  d->diagonal = bbox_diagonal(d->mesh);
  data_ = std::move(d);
}

Reference::~Reference() = default;
Reference::Reference(Reference&&) noexcept = default;
Reference& Reference::operator=(Reference&&) noexcept = default;

const Hierarchy& Reference::hierarchy() const { return data_->hierarchy; }
const std::string& Reference::name() const { return data_->name; }

ReferenceResult Reference::resample(const Mesh& suspect, const std::string& name) const {
  const detail::ReferenceData& R = *data_;
  validate_mesh(suspect, name);
  if (!has_area(suspect)) throw InputError(name, "", "the suspect has no face of non-zero area");
  ReferenceResult res;
  // Step 1: the similarity that brings the suspect onto REF.
  const IcpState icp = align(R, suspect, res.alignment);
  const SurfaceBvh surface(transformed(suspect, icp.T), suspect.faces);
  // Step 2: REF's vertices on that surface, coarse to fine.
  const std::size_t nv = R.mesh.num_vertices();
  std::vector<char> used(nv, 0), resolved(nv, 0);
  for (std::uint32_t v : R.mesh.faces) used[v] = 1;
  res.positions = R.mesh.positions;
  resample_base(R, surface, used, res.positions, resolved);
  for (int l = 0; l < R.hierarchy.depth(); ++l) resample_level(R, surface, l, res.positions, resolved);
  for (std::size_t v = 0; v < nv; ++v) {
    res.resampling.vertices += std::size_t(used[v]);
    res.resampling.resolved += std::size_t(used[v] && resolved[v]);
  }
  res.resampling.unresolved = res.resampling.vertices - res.resampling.resolved;
  return res;
}

Stream Reference::resampled_stream(const ReferenceResult& result, const std::string& name) const {
  Stream s;
  s.source = data_->source;
  s.source.name = name;
  s.positions = apply_pose(data_->pose, result.positions);
  s.pose = data_->pose;
  return s;
}

}  // namespace wm
