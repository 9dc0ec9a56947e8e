// Remesher step 2 (wm/remesh.hpp, docs/remesh.md "Simplification"): half-edge collapses v → u,
// cheapest first, each accepted only when the 1-ring of v flattened by the conformal map z^a
// (MAPS §3.2; a half disk on each side of a feature path) takes the new fan from u to positively
// oriented, non-sliver triangles, the fan does not turn over in 3D and the link condition holds.
// Every collapse is recorded for the backward mapping (map.cpp).
#include <algorithm>
#include <cmath>
#include <queue>
#include <tuple>

#include "method/remesh/parts.hpp"

namespace wm::detail::remesh {
namespace {

using Vec3 = std::array<double, 3>;

constexpr double kLengthWeight = 0.02;  // weight of the size term of the collapse cost
// Weight of the distance term: the ring's area times the largest squared distance by which the
// new fan moves a vertex it covers (the removed one and those tracked in its faces), the same
// units as the quadric (docs/remesh.md has the figures with and without it).
constexpr double kDistanceWeight = 1.0;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }

// 4×4 symmetric quadric (Garland & Heckbert 1997) of area-weighted planes, 10 numbers.
struct Quadric {
  double q[10] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  void add_plane(const Vec3& n, double d, double w) {
    const double p[4] = {n[0], n[1], n[2], d};
    int k = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) q[k++] += w * p[i] * p[j];
  }
  void add(const Quadric& o) {
    for (int k = 0; k < 10; ++k) q[k] += o.q[k];
  }
  double eval(const Vec3& x) const {
    const double p[4] = {x[0], x[1], x[2], 1.0};
    double s = 0;
    int k = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) s += (i == j ? 1.0 : 2.0) * q[k++] * p[i] * p[j];
    return std::max(0.0, s);
  }
};

// The 1-ring of a vertex: ring[i], ring[i+1] are the other corners of face faces[i] in
// counter-clockwise order; closed rings wrap around, open ones (boundary) do not.
struct Ring {
  std::vector<std::uint32_t> ring, faces;
  bool closed = false;
  std::size_t num_edges() const { return closed ? ring.size() : ring.size() - 1; }
};

// A collapse that passed every check: target u (index into the ring), cost, flattened ring.
struct Candidate {
  std::size_t u = 0;
  double cost = HUGE_VAL;
  std::vector<double> uv;  // 2 per ring vertex
};

// A removed input vertex tracked in the face of the simplification that now holds it (MAPS §3:
// every removed vertex keeps a barycentric place in the current mesh), so that a collapse is
// priced by how far the new fan moves what it covers.
struct Tracked {
  std::uint32_t vertex = 0;
  std::array<double, 3> bary{0, 0, 0};
};

// A tracked vertex (or the removed one) carried into a flattened ring: its plane point, its input position.
struct PlanePoint {
  double q[2] = {0, 0};
  Vec3 x{0, 0, 0};
  std::uint32_t vertex = 0;
};

// Barycentric coordinates of q in the 2D triangle abc (not clamped).
std::array<double, 3> barycentric_2d(const double* a, const double* b, const double* c, const double* q) {
  const double d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
  if (!(std::fabs(d) > 0)) return {1.0 / 3, 1.0 / 3, 1.0 / 3};
  const double l1 = ((q[0] - a[0]) * (c[1] - a[1]) - (q[1] - a[1]) * (c[0] - a[0])) / d;
  const double l2 = ((b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])) / d;
  return {1 - l1 - l2, l1, l2};
}

class Collapser {
public:
  Collapser(const Mesh& mesh, const Features& f, const std::vector<std::size_t>& target)
      : m_(mesh), f_(f), target_(target) {}

  Simplified run();

private:
  Vec3 p(std::uint32_t v) const { return m_.vertex(v); }
  bool ring_of(std::uint32_t v, Ring& r) const;
  bool flatten(std::uint32_t v, const Ring& r, std::size_t feature_a, std::size_t feature_b,
               std::vector<double>& uv) const;
  bool fan_valid(std::uint32_t v, const Ring& r, std::size_t iu, const std::vector<double>& uv) const;
  bool link_ok(const Ring& r, std::size_t iu) const;
  bool sides_kept(const Ring& r, std::size_t iu, std::size_t iw) const;
  void plane_points(std::uint32_t v, const Ring& r, const std::vector<double>& uv, std::vector<PlanePoint>& out) const;
  double fan_error(const Ring& r, std::size_t iu, const std::vector<double>& uv, const std::vector<PlanePoint>& pts,
                   std::vector<std::pair<std::size_t, std::array<double, 3>>>* place) const;
  bool evaluate(std::uint32_t v, Ring& r, Candidate& best) const;
  void apply(std::uint32_t v, const Ring& r, const Candidate& c);
  void initialize();
  void push(std::uint32_t v);

  const Mesh& m_;
  const Features& f_;
  const std::vector<std::size_t>& target_;
  Simplified s_;
  std::vector<std::vector<std::uint32_t>> vfaces_;  // alive faces per vertex
  std::vector<Quadric> quadric_;
  std::vector<std::vector<Tracked>> inside_;  // per face id: the removed input vertices it holds
  std::vector<std::uint32_t> stamp_;
  std::vector<char> removed_;
  std::unordered_set<std::uint64_t> feature_;
  double length_weight_ = 0;                                       // size term of the cost (per unit length⁴)
  using Entry = std::tuple<double, std::uint32_t, std::uint32_t>;  // cost, vertex, stamp
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue_;
};

bool Collapser::ring_of(std::uint32_t v, Ring& r) const {
  r.ring.clear();
  r.faces.clear();
  const std::vector<std::uint32_t>& fs = vfaces_[v];
  if (fs.empty()) return false;
  // (a, b, face) with the face (v, a, b) counter-clockwise.
  std::vector<std::array<std::uint32_t, 3>> link;
  for (std::uint32_t f : fs) {
    const auto& t = s_.faces[f];
    const int q = t[0] == v ? 0 : t[1] == v ? 1 : 2;
    link.push_back({t[(q + 1) % 3], t[(q + 2) % 3], f});
  }
  std::size_t start = 0;
  for (std::size_t i = 0; i < link.size(); ++i)
    if (std::none_of(link.begin(), link.end(), [&](const auto& g) { return g[1] == link[i][0]; })) start = i;
  std::uint32_t x = link[start][0];
  const std::uint32_t first = x;
  r.ring.push_back(x);
  for (std::size_t step = 0; step < link.size(); ++step) {
    auto it = std::find_if(link.begin(), link.end(), [&](const auto& g) { return g[0] == x; });
    if (it == link.end()) return false;
    r.faces.push_back((*it)[2]);
    x = (*it)[1];
    if (x == first) break;
    r.ring.push_back(x);
  }
  if (r.faces.size() != link.size()) return false;
  r.closed = x == first;
  return r.closed ? r.ring.size() == r.faces.size() : r.ring.size() == r.faces.size() + 1;
}

// z^a: ring vertex k at ρ_k^a·e^{iφ_k}, φ the cumulative angle at v scaled so that a full ring
// spans 2π; with a feature path through v (ring positions feature_a and feature_b, or the two
// ends of an open ring) each side is scaled to π separately, so the path becomes a straight line.
bool Collapser::flatten(std::uint32_t v, const Ring& r, std::size_t fa, std::size_t fb, std::vector<double>& uv) const {
  const std::size_t n = r.ring.size(), ne = r.num_edges();
  const Vec3 pv = p(v);
  std::vector<double> angle(ne), len(n);
  double mean_len = 0;
  for (std::size_t k = 0; k < n; ++k) mean_len += (len[k] = norm(sub(p(r.ring[k]), pv)));
  mean_len /= double(n);
  if (!(mean_len > 0)) return false;
  double total = 0;
  for (std::size_t i = 0; i < ne; ++i) {
    const Vec3 a = sub(p(r.ring[i]), pv), b = sub(p(r.ring[(i + 1) % n]), pv);
    angle[i] = std::atan2(norm(cross(a, b)), dot(a, b));
    total += angle[i];
  }
  if (!(total > 1e-9)) return false;
  const double expo = (r.closed ? 2 * M_PI : M_PI) / total;
  // Angular scale per edge: one arc, or two arcs split at the feature positions.
  std::vector<double> scale(ne, expo);
  if (r.closed && fa != kNone) {
    double arc1 = 0;
    for (std::size_t i = fa; i != fb; i = (i + 1) % n) arc1 += angle[i];
    const double arc2 = total - arc1;
    if (!(arc1 > 1e-9 && arc2 > 1e-9)) return false;
    for (std::size_t i = 0; i < ne; ++i) {
      const bool first_arc = fa < fb ? (i >= fa && i < fb) : (i >= fa || i < fb);
      scale[i] = M_PI / (first_arc ? arc1 : arc2);
    }
  }
  const std::size_t origin = r.closed && fa != kNone ? fa : 0;
  uv.assign(2 * n, 0.0);
  double phi = 0;
  for (std::size_t step = 0; step < n; ++step) {
    const std::size_t k = (origin + step) % n;
    const double rho = std::pow(len[k] / mean_len, expo);
    uv[2 * k] = rho * std::cos(phi);
    uv[2 * k + 1] = rho * std::sin(phi);
    if (step < ne) {
      const double turn = scale[k] * angle[k];
      if (!(turn < M_PI - 1e-6)) return false;  // an old face would fold in the plane
      phi += turn;
    }
  }
  for (double x : uv)
    if (!std::isfinite(x)) return false;
  return true;
}

double triangle_quality_2d(const double* a, const double* b, const double* c) {
  const double area2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
  auto sq = [](const double* x, const double* y) {
    return (x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]);
  };
  const double s = sq(a, b) + sq(b, c) + sq(c, a);
  return s > 0 ? 2 * std::sqrt(3.0) * area2 / s : -1;  // 1 for equilateral, ≤ 0 folded
}

// The new fan (u, ring[i], ring[i+1]) over the ring edges not at u: valid in the plane and in 3D.
bool Collapser::fan_valid(std::uint32_t v, const Ring& r, std::size_t iu, const std::vector<double>& uv) const {
  const std::size_t n = r.ring.size(), ne = r.num_edges();
  const Vec3 pu = p(r.ring[iu]), pv = p(v);
  std::size_t made = 0;
  for (std::size_t i = 0; i < ne; ++i) {
    const std::size_t j = (i + 1) % n;
    if (i == iu || j == iu) continue;
    ++made;
    if (triangle_quality_2d(&uv[2 * iu], &uv[2 * i], &uv[2 * j]) < 0.05) return false;
    const Vec3 a = p(r.ring[i]), b = p(r.ring[j]);
    const Vec3 n_new = cross(sub(a, pu), sub(b, pu)), n_old = cross(sub(a, pv), sub(b, pv));
    const double ln = norm(n_new), lo = norm(n_old);
    if (!(ln > 0) || dot(n_new, n_old) < 0.2 * ln * lo) return false;
    const double s = dot(sub(a, pu), sub(a, pu)) + dot(sub(b, a), sub(b, a)) + dot(sub(pu, b), sub(pu, b));
    if (2 * std::sqrt(3.0) * ln / s < 0.05) return false;
  }
  return made > 0;
}

// Link condition: no ring vertex except u's ring neighbours may already be joined to u, and no
// new face may repeat an alive one.
bool Collapser::link_ok(const Ring& r, std::size_t iu) const {
  const std::size_t n = r.ring.size();
  const std::uint32_t u = r.ring[iu];
  std::vector<std::uint32_t> nbr;
  for (std::uint32_t f : vfaces_[u])
    for (std::uint32_t x : s_.faces[f]) nbr.push_back(x);
  const std::size_t prev = (iu + n - 1) % n, next = (iu + 1) % n;
  for (std::size_t k = 0; k < n; ++k) {
    if (k == iu) continue;
    const bool adjacent = (k == next && (r.closed || iu + 1 < n)) || (k == prev && (r.closed || iu > 0));
    if (adjacent) continue;
    if (std::find(nbr.begin(), nbr.end(), r.ring[k]) != nbr.end()) return false;
  }
  if (r.closed && n == 3) return false;  // would leave two faces back to back
  // u's ring neighbours lose a face: an interior one needs 3 left, a boundary one 1.
  for (std::size_t k : {prev, next}) {
    if (k == iu || (!r.closed && ((k == prev && iu == 0) || (k == next && iu + 1 == n)))) continue;
    const std::uint32_t w = r.ring[k];
    if (vfaces_[w].size() < (f_.boundary[w] ? 2u : 4u)) return false;
  }
  return true;
}

// v (at the origin of the flattened ring) and every vertex tracked in v's faces, as plane points.
void Collapser::plane_points(std::uint32_t v, const Ring& r, const std::vector<double>& uv,
                             std::vector<PlanePoint>& out) const {
  out.clear();
  PlanePoint self;
  self.x = p(v);
  self.vertex = v;
  out.push_back(self);
  const std::size_t n = r.ring.size();
  auto at = [&](std::uint32_t x) -> const double* {
    static const double origin[2] = {0, 0};
    if (x == v) return origin;
    for (std::size_t k = 0; k < n; ++k)
      if (r.ring[k] == x) return &uv[2 * k];
    return origin;
  };
  for (std::uint32_t f : r.faces) {
    const auto& t = s_.faces[f];
    const double* c[3] = {at(t[0]), at(t[1]), at(t[2])};
    for (const Tracked& tr : inside_[f]) {
      PlanePoint pp;
      for (int d = 0; d < 2; ++d) pp.q[d] = tr.bary[0] * c[0][d] + tr.bary[1] * c[1][d] + tr.bary[2] * c[2][d];
      pp.x = p(tr.vertex);
      pp.vertex = tr.vertex;
      out.push_back(pp);
    }
  }
}

// The largest squared distance between a plane point's input position and where the new fan from
// ring[iu] puts it (the fan triangle it lies most inside, clamped). With `place`, also each
// point's fan edge i (the face (u, ring[i], ring[i+1])) and barycentric coordinates.
double Collapser::fan_error(const Ring& r, std::size_t iu, const std::vector<double>& uv,
                            const std::vector<PlanePoint>& pts,
                            std::vector<std::pair<std::size_t, std::array<double, 3>>>* place) const {
  const std::size_t n = r.ring.size(), ne = r.num_edges();
  const Vec3 pu = p(r.ring[iu]);
  double worst = 0;
  for (const PlanePoint& pp : pts) {
    double best_score = -HUGE_VAL;
    std::size_t best_i = 0;
    std::array<double, 3> best_b{1, 0, 0};
    for (std::size_t i = 0; i < ne; ++i) {
      const std::size_t j = (i + 1) % n;
      if (i == iu || j == iu) continue;
      const std::array<double, 3> b = barycentric_2d(&uv[2 * iu], &uv[2 * i], &uv[2 * j], pp.q);
      const double score = std::min({b[0], b[1], b[2]});
      if (score > best_score) best_score = score, best_i = i, best_b = b;
    }
    double sum = 0;
    for (double& x : best_b) sum += (x = std::max(0.0, x));
    if (!(sum > 0)) best_b = {1, 0, 0}, sum = 1;
    for (double& x : best_b) x /= sum;
    const Vec3 a = p(r.ring[best_i]), b = p(r.ring[(best_i + 1) % n]);
    Vec3 y;
    for (std::size_t d = 0; d < 3; ++d) y[d] = best_b[0] * pu[d] + best_b[1] * a[d] + best_b[2] * b[d];
    const Vec3 e = sub(y, pp.x);
    worst = std::max(worst, dot(e, e));
    if (place) place->push_back({best_i, best_b});
  }
  return worst;
}

// A vertex on a feature path (exactly two feature edges) must keep at least two faces on each
// side of it: a single face there would span the whole half disk of that side, its two edges
// along the path, and its corner triangles in the split would be degenerate (three points on the
// feature line). Checked for the corners of the new fan, the feature edges as after the collapse
// (ring[iw] is the other path neighbour of the removed vertex, joined to u; kNone if none).
bool Collapser::sides_kept(const Ring& r, std::size_t iu, std::size_t iw) const {
  const std::size_t n = r.ring.size(), ne = r.num_edges();
  const std::uint32_t u = r.ring[iu];
  auto feature = [&](std::uint32_t a, std::uint32_t b) {
    if ((a == u || b == u) && iw != kNone && (a == r.ring[iw] || b == r.ring[iw])) return true;
    return feature_.count(edge_key(a, b)) != 0;
  };
  for (std::size_t i = 0; i < ne; ++i) {
    const std::size_t j = (i + 1) % n;
    if (i == iu || j == iu) continue;
    const std::uint32_t t[3] = {u, r.ring[i], r.ring[j]};
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t c = t[k], a = t[(k + 1) % 3], b = t[(k + 2) % 3];
      if (f_.count[c] == 2 && feature(c, a) && feature(c, b)) return false;
    }
  }
  return true;
}

// The cheapest valid collapse of v, if any.
bool Collapser::evaluate(std::uint32_t v, Ring& r, Candidate& best) const {
  best.cost = HUGE_VAL;
  if (removed_[v] || f_.count[v] == 255 || !ring_of(v, r)) return false;
  const std::size_t n = r.ring.size();
  if (n < 3) return false;
  // Allowed targets: any ring vertex of a feature-free vertex; along the path of one with two.
  std::vector<std::size_t> targets;
  std::size_t fa = kNone, fb = kNone;
  if (!r.closed) {
    if (f_.count[v] != 2) return false;  // its two boundary edges and nothing else
    targets = {0, n - 1};
  } else if (f_.count[v] == 0) {
    for (std::size_t k = 0; k < n; ++k) targets.push_back(k);
  } else {
    for (std::size_t k = 0; k < n; ++k)
      if (feature_.count(edge_key(v, r.ring[k]))) targets.push_back(k);
    if (targets.size() != 2) return false;
    fa = targets[0], fb = targets[1];
  }
  std::vector<double> uv;
  if (!flatten(v, r, fa, fb, uv)) return false;
  const Vec3 pv = p(v);
  std::vector<PlanePoint> pts;
  plane_points(v, r, uv, pts);
  double area = 0;  // of the ring, the distance term's weight
  for (std::uint32_t f : r.faces) {
    const auto& t = s_.faces[f];
    area += 0.5 * norm(cross(sub(p(t[1]), p(t[0])), sub(p(t[2]), p(t[0]))));
  }
  for (std::size_t iu : targets) {
    const Vec3 d = sub(p(r.ring[iu]), pv);
    const double l2 = dot(d, d);
    double cost = quadric_[v].eval(p(r.ring[iu])) + length_weight_ * l2 * l2;
    if (cost >= best.cost) continue;
    if (!fan_valid(v, r, iu, uv) || !link_ok(r, iu)) continue;
    const std::size_t iw = fa == kNone ? (r.closed ? kNone : n - 1 - iu) : (iu == fa ? fb : fa);
    if (!sides_kept(r, iu, iw)) continue;
    cost += kDistanceWeight * area * fan_error(r, iu, uv, pts, nullptr);
    if (cost >= best.cost) continue;
    best.u = iu;
    best.cost = cost;
    best.uv = uv;
  }
  return best.cost < HUGE_VAL;
}

void Collapser::apply(std::uint32_t v, const Ring& r, const Candidate& c) {
  const std::size_t n = r.ring.size(), ne = r.num_edges();
  const std::uint32_t u = r.ring[c.u];
  Collapse rec;
  rec.first_point = std::uint32_t(s_.records.vertex.size());
  rec.num_points = std::uint32_t(n + 1);
  s_.records.vertex.push_back(v);
  s_.records.uv.push_back(0);
  s_.records.uv.push_back(0);
  for (std::size_t k = 0; k < n; ++k) {
    s_.records.vertex.push_back(r.ring[k]);
    s_.records.uv.push_back(c.uv[2 * k]);
    s_.records.uv.push_back(c.uv[2 * k + 1]);
  }
  rec.first_old = std::uint32_t(s_.records.old_faces.size());
  rec.num_old = std::uint32_t(r.faces.size());
  rec.first_new = std::uint32_t(s_.faces.size());
  const std::int32_t id = std::int32_t(s_.records.collapses.size());
  for (std::uint32_t f : r.faces) {
    s_.records.old_faces.push_back(f);
    s_.alive[f] = 0;
    for (std::uint32_t x : s_.faces[f]) {
      auto& l = vfaces_[x];
      l.erase(std::find(l.begin(), l.end(), f));
    }
  }
  // The tracked vertices of the old faces, and v, move into the new fan (before the old faces go).
  std::vector<PlanePoint> pts;
  plane_points(v, r, c.uv, pts);
  std::vector<std::pair<std::size_t, std::array<double, 3>>> place;
  fan_error(r, c.u, c.uv, pts, &place);
  std::vector<std::uint32_t> face_of_edge(ne, kNone);
  for (std::uint32_t f : r.faces) std::vector<Tracked>().swap(inside_[f]);
  for (std::size_t i = 0; i < ne; ++i) {
    const std::size_t j = (i + 1) % n;
    if (i == c.u || j == c.u) continue;
    const std::uint32_t nf = std::uint32_t(s_.faces.size());
    face_of_edge[i] = nf;
    inside_.emplace_back();
    s_.faces.push_back({u, r.ring[i], r.ring[j]});
    s_.created_by.push_back(id);
    s_.chart.push_back(s_.chart[r.faces[i]]);  // the old face over the same ring edge: same side
    s_.alive.push_back(1);
    for (std::uint32_t x : s_.faces.back()) vfaces_[x].push_back(nf);
  }
  rec.num_new = std::uint32_t(s_.faces.size()) - rec.first_new;
  for (std::size_t k = 0; k < pts.size(); ++k)
    inside_[face_of_edge[place[k].first]].push_back({pts[k].vertex, place[k].second});
  s_.records.collapses.push_back(rec);
  // A feature path through v now runs straight from u to its other neighbour on the path.
  if (f_.count[v] == 2 || !r.closed) {
    std::uint32_t w = kNone;
    for (std::uint32_t x : r.ring)
      if (x != u && feature_.count(edge_key(v, x))) w = x;
    feature_.erase(edge_key(v, u));
    if (w != kNone) {
      feature_.erase(edge_key(v, w));
      feature_.insert(edge_key(u, w));
    }
  }
  quadric_[u].add(quadric_[v]);
  removed_[v] = 1;
  const std::uint32_t comp = f_.component[v];
  s_.component_faces[comp] -= r.faces.size() - rec.num_new;
  ++s_.collapses[comp];
  push(u);
  for (std::uint32_t x : r.ring) push(x);
}

void Collapser::push(std::uint32_t v) {
  ++stamp_[v];
  const std::uint32_t comp = f_.component[v];
  if (removed_[v] || comp == kNone || !f_.unusable[comp].empty() || s_.component_faces[comp] <= target_[comp]) return;
  Ring r;
  Candidate c;
  if (evaluate(v, r, c)) queue_.emplace(c.cost, v, stamp_[v]);
}

void Collapser::initialize() {
  const std::size_t nv = m_.num_vertices(), nf = m_.num_faces();
  s_.faces.resize(nf);
  for (std::size_t f = 0; f < nf; ++f) s_.faces[f] = {m_.faces[3 * f], m_.faces[3 * f + 1], m_.faces[3 * f + 2]};
  s_.created_by.assign(nf, -1);
  s_.chart = f_.chart;
  s_.alive.assign(nf, 1);
  s_.component_faces = f_.component_faces;
  s_.collapses.assign(f_.num_components, 0);
  vfaces_.assign(nv, {});
  quadric_.assign(nv, Quadric{});
  inside_.assign(nf, {});
  stamp_.assign(nv, 0);
  removed_.assign(nv, 0);
  feature_ = f_.edges;
  for (std::size_t f = 0; f < nf; ++f) {
    const auto& t = s_.faces[f];
    for (std::uint32_t x : t) vfaces_[x].push_back(std::uint32_t(f));
    const Vec3 a = p(t[0]), n = cross(sub(p(t[1]), a), sub(p(t[2]), a));
    const double l = norm(n);
    if (!(l > 0)) continue;
    const Vec3 u = {n[0] / l, n[1] / l, n[2] / l};
    for (std::uint32_t x : t) quadric_[x].add_plane(u, -dot(u, a), 0.5 * l);
  }
  // The size term (length⁴, like the area-weighted quadric) keeps the base isotropic where the
  // surface is flat.
  length_weight_ = kLengthWeight;
}

Simplified Collapser::run() {
  initialize();
  for (std::uint32_t v = 0; v < m_.num_vertices(); ++v) push(v);
  Ring r;
  Candidate c;
  while (!queue_.empty()) {
    const auto [cost, v, stamp] = queue_.top();
    queue_.pop();
    if (stamp != stamp_[v] || removed_[v]) continue;
    const std::uint32_t comp = f_.component[v];
    if (s_.component_faces[comp] <= target_[comp]) continue;
    if (!evaluate(v, r, c)) continue;
    if (c.cost > cost * (1 + 1e-9) + 1e-300) {  // dearer than when queued: wait its turn
      queue_.emplace(c.cost, v, ++stamp_[v]);
      continue;
    }
    apply(v, r, c);
  }
  s_.features = feature_;
  return std::move(s_);
}

}  // namespace

Simplified simplify(const Mesh& mesh, const Features& features, const std::vector<std::size_t>& target) {
  Collapser c(mesh, features, target);
  return c.run();
}

}  // namespace wm::detail::remesh
