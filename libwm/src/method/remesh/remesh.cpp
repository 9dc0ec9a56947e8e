// The remesher as a whole (wm/remesh.hpp, docs/remesh.md): targets per component, the steps of
// parts.hpp in order, then the Rewrite over the document's source vertices and the checks.
#include "wm/remesh.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <array>
#include <map>
#include <unordered_set>

#include "wm/error.hpp"
#include "wm/subdivide.hpp"
#include "method/remesh/parts.hpp"

namespace wm {
namespace {

using namespace detail::remesh;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point& t) {
  const Clock::time_point now = Clock::now();
  const double s = std::chrono::duration<double>(now - t).count();
  t = now;
  return s;
}

void validate(const RemeshOptions& o) {
  if (o.levels < 0 || o.levels > 8) throw UsageError("remesh: levels must be in [0, 8]");
  if (!std::isfinite(o.feature_angle_degrees)) throw UsageError("remesh: the feature angle must be a number");
  if (o.smoothing_iterations < 0) throw UsageError("remesh: smoothing iterations must be ≥ 0");
  if (o.flip_repair_rounds < 0) throw UsageError("remesh: flip repair rounds must be ≥ 0");
}

// Base faces wanted per component: the total shared by face count, at least 1.
std::vector<std::size_t> base_targets(const Features& f, const RemeshOptions& o) {
  std::size_t usable = 0;
  for (std::uint32_t c = 0; c < f.num_components; ++c)
    if (f.unusable[c].empty()) usable += f.component_faces[c];
  const double per = std::ldexp(1.0, 2 * o.levels);
  const double total = o.base_faces ? double(o.base_faces) : double(o.faces ? o.faces : usable) / per;
  std::vector<std::size_t> t(f.num_components, 0);
  for (std::uint32_t c = 0; c < f.num_components; ++c) {
    const double share = usable ? total * double(f.component_faces[c]) / double(usable) : 0;
    t[c] = std::max<std::size_t>(1, std::size_t(std::llround(share)));
  }
  return t;
}

// What keeps a component's base large: its charts (each keeps at least one face), the vertices
// no collapse may remove (a feature ends, branches or turns there: not exactly two feature
// edges, or a locked corner or non-manifold vertex) and the others, whose collapses all failed a
// fold, shape or link check.
std::string blocking(const Features& f, const Simplified& s, std::uint32_t c) {
  std::unordered_set<std::uint32_t> charts, locked, other;
  for (std::size_t id = 0; id < s.faces.size(); ++id) {
    if (!s.alive[id] || f.component[s.faces[id][0]] != c) continue;
    charts.insert(s.chart[id]);
    for (std::uint32_t v : s.faces[id]) (f.count[v] == 0 || f.count[v] == 2 ? other : locked).insert(v);
  }
  return std::to_string(charts.size()) + " charts (seams and features bound them; each keeps a face), " +
         std::to_string(locked.size()) + " vertices where features end, branch or turn (never removed), " +
         std::to_string(other.size()) + " other vertices whose every collapse fails a fold, shape or link check";
}

// Components whose base stayed too large (more than 4 times the target, and more than 4 faces).
void judge_bases(const Features& f, const Simplified& s, const std::vector<std::size_t>& target,
                 std::vector<RemeshComponentReport>& reports, int levels) {
  for (std::uint32_t c = 0; c < f.num_components; ++c) {
    RemeshComponentReport& r = reports[c];
    r.component = c;
    r.input_faces = f.component_faces[c];
    r.collapses = s.collapses[c];
    const std::size_t allowed = std::max<std::size_t>(4 * target[c], 4);
    if (!f.unusable[c].empty()) {
      r.reason = f.unusable[c];
    } else if (s.component_faces[c] > allowed) {
      r.reason = "base cannot get small enough: " + std::to_string(s.component_faces[c]) + " faces left, at most " +
                 std::to_string(allowed) + " wanted: " + blocking(f, s, c);
    } else {
      r.remeshed = true;
      r.base_faces = s.component_faces[c];
    }
    r.output_faces = r.remeshed ? r.base_faces << (2 * levels) : r.input_faces;
  }
}

// The base mesh of the remeshed components: alive faces in id order, vertices compacted.
Mesh base_mesh(const Mesh& in, const Features& f, const Simplified& s,
               const std::vector<RemeshComponentReport>& reports, std::vector<std::uint32_t>& base_face_ids,
               std::vector<std::uint32_t>& base_vertex_of) {
  Mesh b;
  std::vector<std::uint32_t> index(in.num_vertices(), kNone);
  for (std::size_t id = 0; id < s.faces.size(); ++id) {
    if (!s.alive[id]) continue;
    const auto& t = s.faces[id];
    if (!reports[f.component[t[0]]].remeshed) continue;
    base_face_ids.push_back(std::uint32_t(id));
    for (std::uint32_t v : t) {
      if (index[v] == kNone) {
        index[v] = std::uint32_t(b.num_vertices());
        base_vertex_of.push_back(v);
        for (int k = 0; k < 3; ++k) b.positions.push_back(in.positions[3 * std::size_t(v) + std::size_t(k)]);
      }
      b.faces.push_back(index[v]);
    }
  }
  return b;
}

// Welded vertex → incident input faces (CSR), to find the face on a given side of a seam.
struct Incidence {
  std::vector<std::uint32_t> first, faces;
  explicit Incidence(const Mesh& m) : first(m.num_vertices() + 1, 0), faces(m.faces.size()) {
    for (std::uint32_t v : m.faces) ++first[v + 1];
    for (std::size_t v = 0; v + 1 < first.size(); ++v) first[v + 1] += first[v];
    std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
    for (std::size_t c = 0; c < m.faces.size(); ++c) faces[fill[m.faces[c]]++] = std::uint32_t(c / 3);
  }
};

// The input face whose source copies a point uses when seen from `chart`: its own face if that
// lies in the chart, else a face of the chart holding all its corners of non-zero weight (the
// point is on the seam between them).
std::uint32_t face_in_chart(const Mesh& m, const Features& f, const Incidence& inc, const SurfacePoint& p,
                            std::uint32_t chart) {
  if (f.chart[p.face] == chart) return p.face;
  std::size_t heavy = 0;
  for (std::size_t k = 1; k < 3; ++k)
    if (p.bary[k] > p.bary[heavy]) heavy = k;
  const std::uint32_t w = m.faces[3 * std::size_t(p.face) + heavy];
  for (std::uint32_t k = inc.first[w]; k < inc.first[w + 1]; ++k) {
    const std::uint32_t g = inc.faces[k];
    if (f.chart[g] != chart) continue;
    bool all = true;
    for (std::size_t q = 0; q < 3; ++q) {
      if (p.bary[q] == 0) continue;
      const std::uint32_t x = m.faces[3 * std::size_t(p.face) + q];
      all = all && (m.faces[3 * std::size_t(g)] == x || m.faces[3 * std::size_t(g) + 1] == x ||
                    m.faces[3 * std::size_t(g) + 2] == x);
    }
    if (all) return g;
  }
  return p.face;
}

// Negligible weights (a point on an edge or at a corner, up to rounding) dropped.
SurfacePoint clean(SurfacePoint p) {
  double s = 0;
  for (double& x : p.bary) s += (x = x < 1e-9 ? 0.0 : x);
  for (double& x : p.bary) x /= s;
  return p;
}

struct Built {
  Rewrite rewrite;
  Mesh mesh;
};

// The Rewrite: every split vertex once per chart that uses it, as the barycentric combination of
// the source copies of the input face found for it; passed-through components as they were.
Built build_rewrite(const Document& doc, const Features& f, const Simplified& s, const Mesh& split,
                    const std::vector<std::uint32_t>& base_face_ids, const std::vector<SurfacePoint>& pts, int levels,
                    const std::vector<RemeshComponentReport>& reports) {
  const Mesh& m = doc.mesh;
  const std::vector<std::uint32_t> sf = source_faces(doc);
  const Incidence inc(m);
  Built out;
  out.mesh.positions.resize(3 * split.num_vertices());
  for (std::size_t v = 0; v < split.num_vertices(); ++v)
    for (std::size_t d = 0; d < 3; ++d) {
      double x = 0;
      for (std::size_t q = 0; q < 3; ++q)
        x += pts[v].bary[q] * m.positions[3 * std::size_t(m.faces[3 * std::size_t(pts[v].face) + q]) + d];
      out.mesh.positions[3 * v + d] = x;
    }
  out.mesh.faces = split.faces;
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> copy;  // (split vertex, chart) → new source vertex
  std::vector<std::pair<std::uint32_t, double>> terms;
  for (std::size_t g = 0; g < split.num_faces(); ++g) {
    const std::uint32_t chart = s.chart[base_face_ids[g >> (2 * levels)]];
    std::uint32_t nv[3], origin = kNone;
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t v = split.faces[3 * g + k];
      const std::uint32_t face = face_in_chart(m, f, inc, pts[v], chart);
      if (origin == kNone) origin = face;
      auto it = copy.find({v, chart});
      if (it == copy.end()) {
        terms.clear();
        for (std::size_t q = 0; q < 3; ++q) {
          if (pts[v].bary[q] == 0) continue;
          // The copy of corner q's welded vertex in `face` (the same vertex, maybe another copy).
          const std::uint32_t w = m.faces[3 * std::size_t(pts[v].face) + q];
          std::uint32_t src = sf[3 * std::size_t(pts[v].face) + q];
          for (std::size_t r = 0; r < 3; ++r)
            if (m.faces[3 * std::size_t(face) + r] == w) src = sf[3 * std::size_t(face) + r];
          terms.push_back({src, pts[v].bary[q]});
        }
        it = copy.emplace(std::make_pair(v, chart), out.rewrite.add_vertex(terms, &out.mesh.positions[3 * v])).first;
      }
      nv[k] = it->second;
    }
    out.rewrite.add_face(nv[0], nv[1], nv[2], origin);
  }
  // Passed-through components: their source vertices and faces unchanged.
  const std::vector<double> sp = source_positions(doc);
  std::vector<std::uint32_t> kept(doc.welded_of_source.size(), kNone), kept_welded(m.num_vertices(), kNone);
  for (std::size_t face = 0; face < m.num_faces(); ++face) {
    if (reports[f.component[m.faces[3 * face]]].remeshed) continue;
    std::uint32_t nv[3];
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t src = sf[3 * face + k], w = m.faces[3 * face + k];
      if (kept[src] == kNone) kept[src] = out.rewrite.add_vertex({{src, 1.0}}, &sp[3 * std::size_t(src)]);
      if (kept_welded[w] == kNone) {
        kept_welded[w] = std::uint32_t(out.mesh.num_vertices());
        for (std::size_t d = 0; d < 3; ++d) out.mesh.positions.push_back(m.positions[3 * std::size_t(w) + d]);
      }
      nv[k] = kept[src];
      out.mesh.faces.push_back(kept_welded[w]);
    }
    out.rewrite.add_face(nv[0], nv[1], nv[2], std::uint32_t(face));
  }
  return out;
}

}  // namespace

std::size_t RemeshResult::remeshed_components() const noexcept {
  std::size_t n = 0;
  for (const auto& c : components) n += c.remeshed;
  return n;
}

RemeshResult remesh_rewrite(const Document& doc, const RemeshOptions& o) {
  validate(o);
  RemeshResult res;
  res.levels = o.levels;
  Clock::time_point t = Clock::now();
  const Features f = find_features(doc.mesh, source_faces(doc), o.feature_angle_degrees);
  res.times.features = since(t);
  const std::vector<std::size_t> target = base_targets(f, o);
  const Simplified s = simplify(doc.mesh, f, target);
  res.times.simplify = since(t);
  res.components.resize(f.num_components);
  judge_bases(f, s, target, res.components, o.levels);
  if (res.remeshed_components() == 0) {
    std::string why = f.num_components ? "" : "no faces";
    for (const auto& c : res.components)
      why += (why.empty() ? "" : "; ") + ("component " + std::to_string(c.component) + ": " + c.reason);
    throw InputError(doc.name, "", "nothing could be remeshed: " + why);
  }
  std::vector<std::uint32_t> base_face_ids, base_vertex_of;
  const Mesh base = base_mesh(doc.mesh, f, s, res.components, base_face_ids, base_vertex_of);
  const Mesh split = subdivide_midpoint(base, o.levels);
  res.times.split = since(t);
  std::vector<char> frozen;
  std::vector<SurfacePoint> pts = place_vertices(s, base_face_ids, split, o.levels, frozen);
  res.times.map = since(t);
  smooth_on_surface(doc.mesh, f, split, frozen, o.smoothing_iterations, pts);
  if (o.flip_repair_rounds > 0) repair_flips(doc.mesh, f, split, frozen, o.flip_repair_rounds, pts);
  for (SurfacePoint& p : pts) p = clean(p);
  res.times.smooth = since(t);
  Built b = build_rewrite(doc, f, s, split, base_face_ids, pts, o.levels, res.components);
  res.rewrite = std::move(b.rewrite);
  res.mesh = std::move(b.mesh);
  res.times.rewrite = since(t);
  return res;
}

namespace {

using V3 = std::array<double, 3>;
V3 sub3(const double* a, const double* b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 cross3(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot3(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Area-weighted vertex normals of the welded input.
std::vector<V3> vertex_normals(const Mesh& m) {
  std::vector<V3> n(m.num_vertices(), V3{0, 0, 0});
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    const std::uint32_t* t = &m.faces[3 * f];
    const V3 c = cross3(sub3(&m.positions[3 * std::size_t(t[1])], &m.positions[3 * std::size_t(t[0])]),
                        sub3(&m.positions[3 * std::size_t(t[2])], &m.positions[3 * std::size_t(t[0])]));
    for (int k = 0; k < 3; ++k)
      for (std::size_t d = 0; d < 3; ++d) n[t[k]][d] += c[d];
  }
  return n;
}

}  // namespace

RemeshQuality remesh_quality(const Document& doc, const RemeshResult& r) {
  RemeshQuality q;
  q.min_angle_histogram.assign(9, 0);
  const double diag = bbox_diagonal(doc.mesh);
  const std::vector<V3> vn = vertex_normals(doc.mesh);
  const Rewrite& w = r.rewrite;
  std::vector<V3> corner_normal(w.num_vertices(), V3{0, 0, 0});
  for (std::size_t i = 0; i < w.num_vertices(); ++i)
    for (std::uint32_t k = w.offsets[i]; k < w.offsets[i + 1]; ++k) {
      const V3& n = vn[doc.welded_of_source[w.sources[k]]];
      const double l = std::sqrt(dot3(n, n));
      if (l > 0)
        for (std::size_t d = 0; d < 3; ++d) corner_normal[i][d] += w.weights[k] * n[d] / l;
    }
  for (std::size_t g = 0; g < w.num_faces(); ++g) {
    const std::uint32_t* t = &w.faces[3 * g];
    const double* p[3] = {&w.positions[3 * std::size_t(t[0])], &w.positions[3 * std::size_t(t[1])],
                          &w.positions[3 * std::size_t(t[2])]};
    const V3 n = cross3(sub3(p[1], p[0]), sub3(p[2], p[0]));
    if (std::sqrt(dot3(n, n)) <= 2e-12 * diag * diag) ++q.degenerate_faces;
    V3 ref{0, 0, 0};
    for (int k = 0; k < 3; ++k)
      for (std::size_t d = 0; d < 3; ++d) ref[d] += corner_normal[t[k]][d];
    if (dot3(n, ref) <= 0) ++q.flipped_faces;
    double min_angle = M_PI;
    for (int k = 0; k < 3; ++k) {
      const V3 a = sub3(p[(k + 1) % 3], p[k]), b = sub3(p[(k + 2) % 3], p[k]);
      min_angle = std::min(min_angle, std::atan2(std::sqrt(dot3(cross3(a, b), cross3(a, b))), dot3(a, b)));
    }
    ++q.min_angle_histogram[std::min<std::size_t>(8, std::size_t(min_angle * 180 / M_PI / 10))];
  }
  return q;
}

}  // namespace wm
