// Recovery of the 1-to-4 subdivision hierarchy (docs/design.md §3; docs/algorithms.md §1.1-1.12).
//
// Method A of docs/algorithms.md §1.2: seed-and-crawl over the central faces of the split, with every
// validation listed there, per edge-connected component; the relaxed crawl of §1.11 for cropped
// meshes. Flat arrays only: a per-vertex corner table (counting sort, then a sort of each
// vertex's few corners by their next vertex) gives the twin of every half-edge in O(F log d).
// docs/hierarchy.md explains the choices (seeds, tie-break rule, relaxed acceptance).
#include "wm/hierarchy.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdio>
#include <limits>
#include <numeric>

#include "core/parallel.hpp"
#include "wm/error.hpp"

namespace wm {
namespace {

constexpr std::uint32_t kNone = 0xffffffffu;
constexpr std::uint8_t kUnlabelled = 0, kEven = 1, kOdd = 2;

inline std::uint32_t nxt(std::uint32_t c) { return c % 3 == 2 ? c - 2 : c + 1; }
inline std::uint32_t prv(std::uint32_t c) { return c % 3 == 0 ? c + 2 : c - 1; }
inline std::uint32_t u32(std::size_t x) { return static_cast<std::uint32_t>(x); }

std::string str(std::uint64_t x) { return std::to_string(x); }
std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", x);
  return buf;
}

// The mesh of one inversion step, in local vertex numbers 0..nv-1.
struct Work {
  std::uint32_t nv = 0;
  std::vector<std::uint32_t> faces;  // 3 per face, local
  std::vector<std::uint32_t> orig;   // local vertex -> input vertex, ascending
  std::vector<std::uint32_t> comp;   // per face: component number (fixed at the input)
};

// Fan flags of a vertex.
constexpr std::uint8_t kClosedSingle = 1;  // exactly one fan, closed: an interior manifold vertex
constexpr std::uint8_t kOpenSingle = 2;    // exactly one fan, open: a boundary manifold vertex
constexpr std::uint8_t kHasClosed = 4;     // at least one closed fan

struct Topology {
  std::vector<std::uint32_t> twin;    // per corner c (half-edge faces[c] -> faces[nxt(c)])
  std::vector<std::uint8_t> fan;      // per vertex: the flags above
  std::vector<std::uint32_t> nfaces;  // per vertex: incident faces (corners)
  std::string error;                  // non-manifold or inconsistent orientation
};

// The corner table of build_topology: the corners of vertex v are entry[start[v] .. start[v+1]),
// each (next vertex << 32) | corner, sorted by next vertex.
struct CornerTable {
  std::vector<std::uint32_t> start;
  std::vector<std::uint64_t> entry;
};

// Counting sort of the corners by vertex, then each vertex's few corners sorted (in parallel
// over the vertices: the keys are unique, so the order does not depend on the thread count).
CornerTable corner_table(const Work& w) {
  const std::uint32_t nv = w.nv;
  const std::uint32_t nc = u32(w.faces.size());
  const std::uint32_t* F = w.faces.data();
  CornerTable ct;
  ct.start.assign(std::size_t(nv) + 1, 0);
  for (std::uint32_t c = 0; c < nc; ++c) ++ct.start[F[c] + 1];
  for (std::uint32_t v = 0; v < nv; ++v) ct.start[v + 1] += ct.start[v];
  ct.entry.resize(nc);
  {
    std::vector<std::uint32_t> fill(ct.start.begin(), ct.start.end() - 1);
    for (std::uint32_t c = 0; c < nc; ++c) ct.entry[fill[F[c]]++] = (std::uint64_t(F[nxt(c)]) << 32) | c;
  }
  detail::parallel_for(
      nv,
      [&](std::size_t v) {
        std::uint64_t* b = ct.entry.data() + ct.start[v];
        const std::uint32_t n = ct.start[v + 1] - ct.start[v];
        if (n > 16) {
          std::sort(b, b + n);
        } else {
          for (std::uint32_t i = 1; i < n; ++i)  // a vertex has few corners: insertion sort
            for (std::uint32_t j = i; j > 0 && b[j] < b[j - 1]; --j) std::swap(b[j], b[j - 1]);
        }
      },
      4096);
  return ct;
}

// The twins of the half-edges leaving v (each corner is written by its own vertex only). False
// on a non-manifold edge or an inconsistent orientation; with `error`, the message is set.
bool match_twins(const Work& w, const CornerTable& ct, std::uint32_t v, bool name_faces,
                 std::vector<std::uint32_t>& twin, std::string* error) {
  const std::vector<std::uint64_t>& entry = ct.entry;
  const std::vector<std::uint32_t>& start = ct.start;
  for (std::uint32_t i = start[v]; i < start[v + 1];) {
    const std::uint32_t wv = std::uint32_t(entry[i] >> 32);
    std::uint32_t j = i;
    while (j < start[v + 1] && std::uint32_t(entry[j] >> 32) == wv) ++j;
    const std::uint32_t n_vw = j - i;
    // half-edges wv -> v
    auto lo = std::lower_bound(entry.begin() + start[wv], entry.begin() + start[wv + 1], std::uint64_t(v) << 32);
    auto hi = lo;
    while (hi != entry.begin() + start[wv + 1] && std::uint32_t(*hi >> 32) == v) ++hi;
    const std::uint32_t n_wv = u32(hi - lo);
    auto edge = [&] { return "edge (" + str(w.orig[v]) + ", " + str(w.orig[wv]) + ")"; };
    if (n_vw + n_wv > 2) {
      if (error) *error = edge() + " is shared by " + str(n_vw + n_wv) + " faces (non-manifold)";
      return false;
    }
    if (n_vw == 2) {
      const std::uint32_t f1 = std::uint32_t(entry[i]) / 3, f2 = std::uint32_t(entry[i + 1]) / 3;
      if (error)
        *error = (name_faces ? "faces " + str(f1) + " and " + str(f2) : std::string("two faces")) + " traverse " +
                 edge() + " in the same direction (inconsistent orientation, or a non-orientable surface)";
      return false;
    }
    if (n_vw == 1 && n_wv == 1) twin[std::uint32_t(entry[i])] = std::uint32_t(*lo);
    i = j;
  }
  return true;
}

// The fan flags of v: rotating around v, rot(c) = twin[prv(c)] is the corner at v in the next
// face counter-clockwise, back(c) = nxt(twin[c]) the previous one. `seen` is touched at the
// corners of v only.
std::uint8_t fan_flags(const CornerTable& ct, std::uint32_t v, const std::vector<std::uint32_t>& twin,
                       std::vector<std::uint8_t>& seen) {
  std::uint32_t fans = 0, closed = 0;
  for (std::uint32_t i = ct.start[v]; i < ct.start[v + 1]; ++i) {
    const std::uint32_t c = std::uint32_t(ct.entry[i]);
    if (seen[c]) continue;
    ++fans;
    std::uint32_t s = c;
    bool is_closed = false;
    for (;;) {
      const std::uint32_t tw = twin[s];
      if (tw == kNone) break;
      const std::uint32_t b = nxt(tw);
      if (b == c) {
        is_closed = true;
        break;
      }
      s = b;
    }
    if (is_closed) {
      ++closed;
      s = c;
    }
    for (std::uint32_t x = s;;) {
      seen[x] = 1;
      const std::uint32_t r = twin[prv(x)];
      if (r == kNone || r == s) break;
      x = r;
    }
  }
  std::uint8_t flags = 0;
  if (fans == 1 && closed == 1) flags |= kClosedSingle;
  if (fans == 1 && closed == 0) flags |= kOpenSingle;
  if (closed > 0) flags |= kHasClosed;
  return flags;
}

// Twins and fans, in parallel over the vertices (each writes only its own corners and flags, so
// the result is the same for any thread count). On a defect, a sequential pass names the first
// one in vertex order, as a single thread would.
Topology build_topology(const Work& w, bool name_faces) {
  Topology t;
  const std::uint32_t nv = w.nv;
  const CornerTable ct = corner_table(w);
  t.twin.assign(w.faces.size(), kNone);
  std::atomic<bool> defect{false};
  detail::parallel_for(
      nv,
      [&](std::size_t v) {
        if (!match_twins(w, ct, u32(v), name_faces, t.twin, nullptr)) defect.store(true, std::memory_order_relaxed);
      },
      4096);
  if (defect.load()) {
    for (std::uint32_t v = 0; v < nv; ++v)
      if (!match_twins(w, ct, v, name_faces, t.twin, &t.error)) return t;
  }
  t.fan.assign(nv, 0);
  t.nfaces.assign(nv, 0);
  std::vector<std::uint8_t> seen(w.faces.size(), 0);
  detail::parallel_for(
      nv,
      [&](std::size_t v) {
        t.nfaces[v] = ct.start[v + 1] - ct.start[v];
        t.fan[v] = fan_flags(ct, u32(v), t.twin, seen);
      },
      4096);
  return t;
}

struct Hypothesis {
  bool valid = false;
  std::string reason;
  std::uint32_t seed = 0;
  std::vector<std::uint32_t> central;  // central faces, in crawl order
  std::vector<std::uint32_t> opp;      // 3 per central face: the vertices across its edges 0, 1, 2
  std::vector<std::uint32_t> odd;      // odd vertices
  std::vector<std::uint32_t> par;      // 2 per odd vertex, local, ascending pair
  std::vector<std::uint32_t> even;     // even vertices
  bool anchored = false;               // some even vertex is one that must be even (fact 2)
  double mean_energy = 0.0;
};

// Crawls from a seed that is supposed to be a central face (docs/algorithms.md §1.2 CRAWL, §1.11).
class Crawler {
public:
  explicit Crawler(bool relaxed) : relaxed_(relaxed) {}

  // Binds the crawler to one level's mesh. The arrays only grow and the stamps keep counting, so
  // the same crawler serves every level without clearing anything.
  void bind(const Work& w, const Topology& t) {
    w_ = &w;
    t_ = &t;
    const std::size_t nv = w.nv, nf = w.faces.size() / 3;
    if (lab_stamp_.size() < nv) {
      lab_stamp_.resize(nv, 0);
      lab_.resize(nv, kUnlabelled);
      par_stamp_.resize(nv, 0);
      par_.resize(2 * nv, 0);
      head_stamp_.resize(nv, 0);
      head_.resize(nv, 0);
    }
    if (cen_stamp_.size() < nf) {
      cen_stamp_.resize(nf, 0);
      cov_stamp_.resize(nf, 0);
    }
  }

  // Strict: a vertex may be odd only if interior with 6 neighbours (one closed fan of 6 faces)
  // or on the boundary with 4 (one open fan of 3 faces). Relaxed: cropping can only remove
  // faces, so an interior vertex keeps its valence, and a vertex without a closed fan and with
  // at most 5 faces may be a cropped odd vertex.
  bool may_be_odd(std::uint32_t v) const {
    const std::uint8_t f = t_->fan[v];
    const std::uint32_t n = t_->nfaces[v];
    if ((f & kClosedSingle) && n == 6) return true;
    if (relaxed_) return !(f & kHasClosed) && n <= 5;
    return (f & kOpenSingle) && n == 3;
  }
  bool interior_regular(std::uint32_t v) const { return (t_->fan[v] & kClosedSingle) && t_->nfaces[v] == 6; }

  std::string describe(std::uint32_t v) const {
    const std::uint8_t f = t_->fan[v];
    std::string s = "vertex " + str(w_->orig[v]) + " (";
    if (f & kClosedSingle) s += "interior, valence " + str(t_->nfaces[v]);
    else if (f & kOpenSingle) s += "boundary, valence " + str(t_->nfaces[v] + 1);
    else s += "non-manifold, " + str(t_->nfaces[v]) + " faces";
    return s + ")";
  }

  Hypothesis crawl(std::uint32_t seed, std::uint32_t comp_faces, std::uint32_t comp_vertices) {
    Hypothesis h;
    h.seed = seed;
    const std::uint32_t st = ++stamp_;
    const std::uint32_t* F = w_->faces.data();
    const std::vector<std::uint32_t>& twin = t_->twin;
    auto face_name = [&](std::uint32_t f) {
      return "face (" + str(w_->orig[F[3 * f]]) + ", " + str(w_->orig[F[3 * f + 1]]) + ", " +
             str(w_->orig[F[3 * f + 2]]) + ")";
    };
    auto fail = [&](const std::string& why) {
      Hypothesis r;
      r.seed = seed;
      r.reason = "seed " + face_name(seed) + ": " + why;
      return r;
    };
    stack_.clear();
    stack_.push_back(seed);
    while (!stack_.empty()) {
      const std::uint32_t f = stack_.back();
      stack_.pop_back();
      if (cen_stamp_[f] == st) continue;
      const std::uint32_t* v = F + 3 * std::size_t(f);
      const std::uint32_t tw[3] = {twin[3 * f], twin[3 * f + 1], twin[3 * f + 2]};
      if (tw[0] == kNone || tw[1] == kNone || tw[2] == kNone) {
        if (relaxed_) continue;  // cannot be checked: not accepted, does not propagate
        return fail(face_name(f) + " would be a central face but lies on the boundary");
      }
      if (cov_stamp_[f] == st) return fail(face_name(f) + " would be both a central and a corner face");
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t x = v[k];
        if (lab_stamp_[x] == st && lab_[x] == kEven)
          return fail("vertex " + str(w_->orig[x]) + " would be both even and odd");
        if (!may_be_odd(x)) return fail(describe(x) + " would be an odd vertex");
      }
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t x = v[k];
        if (lab_stamp_[x] != st) {
          lab_stamp_[x] = st;
          lab_[x] = kOdd;
          h.odd.push_back(x);
        }
      }
      std::uint32_t o[3];
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t g = tw[k] / 3;
        o[k] = F[prv(tw[k])];  // the face across edge k is (v[k+1], v[k], o[k])
        if (lab_stamp_[o[k]] == st && lab_[o[k]] == kOdd)
          return fail("vertex " + str(w_->orig[o[k]]) + " would be both odd and even");
        if (cen_stamp_[g] == st) return fail(face_name(g) + " would be both a central and a corner face");
        if (cov_stamp_[g] == st) return fail(face_name(g) + " would be a corner of two central faces");
        cov_stamp_[g] = st;
        if (lab_stamp_[o[k]] != st) {
          lab_stamp_[o[k]] = st;
          lab_[o[k]] = kEven;
          h.even.push_back(o[k]);
          if (!may_be_odd(o[k])) h.anchored = true;
        }
      }
      // Fact 5: the parents of v[k] are the vertices across its two edges in f.
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t x = v[k];
        std::uint32_t p = o[(k + 2) % 3], q = o[k];
        if (p == q) return fail("the coarse edge of vertex " + str(w_->orig[x]) + " would be degenerate");
        if (p > q) std::swap(p, q);
        if (par_stamp_[x] == st) {
          if (par_[2 * x] != p || par_[2 * x + 1] != q)
            return fail("vertex " + str(w_->orig[x]) + " would have two parent pairs");
        } else {
          par_stamp_[x] = st;
          par_[2 * x] = p;
          par_[2 * x + 1] = q;
        }
      }
      cen_stamp_[f] = st;
      cov_stamp_[f] = st;
      h.central.push_back(f);
      h.opp.insert(h.opp.end(), o, o + 3);
      // Fact 4: the other central face around an interior odd vertex is 3 faces further.
      for (int k = 0; k < 3; ++k) {
        if (!interior_regular(v[k])) continue;
        std::uint32_t c = 3 * f + std::uint32_t(k);
        for (int r = 0; r < 3; ++r) c = twin[prv(c)];
        stack_.push_back(c / 3);
      }
    }
    if (!relaxed_) {
      if (4 * std::size_t(h.central.size()) != comp_faces)
        return fail("the central faces found explain " + str(4 * h.central.size()) + " of the " + str(comp_faces) +
                    " faces");
      if (h.odd.size() + h.even.size() != comp_vertices)
        return fail("labelled " + str(h.odd.size() + h.even.size()) + " of the " + str(comp_vertices) + " vertices");
    }
    h.par.resize(2 * h.odd.size());
    for (std::size_t i = 0; i < h.odd.size(); ++i) {
      h.par[2 * i] = par_[2 * std::size_t(h.odd[i])];
      h.par[2 * i + 1] = par_[2 * std::size_t(h.odd[i]) + 1];
    }
    std::size_t dup = duplicate_pair(h.par);
    if (dup != kNoDup)
      return fail("vertices " + str(w_->orig[h.par[2 * dup]]) + " and " + str(w_->orig[h.par[2 * dup + 1]]) +
                  " would be the parents of two odd vertices");
    h.valid = true;
    return h;
  }

  // Index of a pair (2 per entry, ascending pairs) that repeats an earlier one, or kNoDup. A
  // list per smaller vertex, so O(n × valence).
  static constexpr std::size_t kNoDup = ~std::size_t(0);
  std::size_t duplicate_pair(const std::vector<std::uint32_t>& pairs) {
    const std::uint32_t st = ++stamp_;
    link_.resize(pairs.size() / 2);
    for (std::size_t i = 0; i < pairs.size() / 2; ++i) {
      const std::uint32_t p = pairs[2 * i], q = pairs[2 * i + 1];
      std::uint32_t j = head_stamp_[p] == st ? head_[p] : kNone;
      for (std::uint32_t x = j; x != kNone; x = link_[x])
        if (pairs[2 * std::size_t(x) + 1] == q) return i;
      head_stamp_[p] = st;
      head_[p] = std::uint32_t(i);
      link_[i] = j;
    }
    return kNoDup;
  }

private:
  const Work* w_ = nullptr;
  const Topology* t_ = nullptr;
  bool relaxed_;
  std::uint32_t stamp_ = 0;
  std::vector<std::uint32_t> lab_stamp_;
  std::vector<std::uint8_t> lab_;
  std::vector<std::uint32_t> par_stamp_, par_;
  std::vector<std::uint32_t> cen_stamp_, cov_stamp_;
  std::vector<std::uint32_t> stack_;
  std::vector<std::uint32_t> head_stamp_, head_, link_;
};

using Point = std::array<double, 3>;

Point point(const std::vector<double>& P, std::uint32_t input_vertex) {
  return {P[3 * std::size_t(input_vertex)], P[3 * std::size_t(input_vertex) + 1], P[3 * std::size_t(input_vertex) + 2]};
}

// Mean squared lazy wavelet of a labeling, summed in sorted order so that the value does not
// depend on the order of the vertices.
double mean_energy(const Hypothesis& h, const Work& w, const std::vector<double>& P) {
  if (h.odd.empty()) return 0.0;
  std::vector<double> e(h.odd.size());
  for (std::size_t i = 0; i < h.odd.size(); ++i) {
    const Point m = point(P, w.orig[h.odd[i]]), p = point(P, w.orig[h.par[2 * i]]),
                q = point(P, w.orig[h.par[2 * i + 1]]);
    double s = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double d = m[k] - 0.5 * (p[k] + q[k]);
      s += d * d;
    }
    e[i] = s;
  }
  std::sort(e.begin(), e.end());
  double sum = 0.0;
  for (double x : e) sum += x;
  return sum / double(e.size());
}

std::vector<Point> sorted_even_points(const Hypothesis& h, const Work& w, const std::vector<double>& P) {
  std::vector<Point> pts(h.even.size());
  for (std::size_t i = 0; i < h.even.size(); ++i) pts[i] = point(P, w.orig[h.even[i]]);
  std::sort(pts.begin(), pts.end());
  return pts;
}

// Geometric order of candidates (docs/hierarchy.md): repeatedly take, among the remaining
// candidates whose mean energy equals the smallest one up to 1e-9 relative, the one whose sorted
// list of even-vertex positions is lexicographically smallest.
std::vector<std::size_t> rank_candidates(std::vector<Hypothesis>& c, const Work& w, const std::vector<double>& P) {
  std::vector<std::size_t> order;
  if (c.size() == 1) return {0};
  std::vector<std::vector<Point>> evens(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    c[i].mean_energy = mean_energy(c[i], w, P);
    evens[i] = sorted_even_points(c[i], w, P);
  }
  std::vector<char> used(c.size(), 0);
  for (std::size_t round = 0; round < c.size(); ++round) {
    double emin = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < c.size(); ++i)
      if (!used[i]) emin = std::min(emin, c[i].mean_energy);
    std::size_t best = c.size();
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (used[i] || c[i].mean_energy - emin > 1e-9 * c[i].mean_energy) continue;  // (NaN counts as a tie)
      if (best == c.size() || evens[i] < evens[best]) best = i;
    }
    if (best == c.size())  // only with non-finite energies: keep the order total anyway
      best = std::size_t(std::find(used.begin(), used.end(), char(0)) - used.begin());
    used[best] = 1;
    order.push_back(best);
  }
  return order;
}

// Index-free key of a face: its three positions, sorted.
std::array<double, 9> face_key(const Work& w, std::uint32_t f, const std::vector<double>& P) {
  std::array<Point, 3> p = {point(P, w.orig[w.faces[3 * f]]), point(P, w.orig[w.faces[3 * f + 1]]),
                            point(P, w.orig[w.faces[3 * f + 2]])};
  std::sort(p.begin(), p.end());
  return {p[0][0], p[0][1], p[0][2], p[1][0], p[1][1], p[1][2], p[2][0], p[2][1], p[2][2]};
}

struct ComponentResult {
  bool ok = false;
  std::string reason;  // strict failure, or relaxed note
  Hypothesis chosen;
  ComponentReport report;
};

struct StepResult {
  bool ok = false;
  std::string reason;
  HierarchyLevel level;
  LevelReport report;
  Work coarse;
};

const HierarchyChoice* find_choice(const HierarchyOptions& o, int step, std::uint32_t comp) {
  for (const HierarchyChoice& c : o.choices)
    if (c.step == step && c.component == comp) return &c;
  return nullptr;
}

// Faces grouped by component (component numbers are carried from the input): the faces of
// component c are faces[start[c] .. start[c + 1]).
struct ComponentFaces {
  std::vector<std::uint32_t> start, faces;
  std::uint32_t count() const { return u32(start.size() - 1); }
};

ComponentFaces faces_by_component(const Work& w) {
  const std::uint32_t nf = u32(w.faces.size() / 3);
  std::uint32_t ncomp = 0;
  for (std::uint32_t c : w.comp) ncomp = std::max(ncomp, c + 1);
  ComponentFaces g;
  g.start.assign(std::size_t(ncomp) + 1, 0);
  g.faces.resize(nf);
  for (std::uint32_t f = 0; f < nf; ++f) ++g.start[w.comp[f] + 1];
  for (std::uint32_t c = 0; c < ncomp; ++c) g.start[c + 1] += g.start[c];
  std::vector<std::uint32_t> fill(g.start.begin(), g.start.end() - 1);
  for (std::uint32_t f = 0; f < nf; ++f) g.faces[fill[w.comp[f]]++] = f;
  return g;
}

// One component of one level, as the policies see it, with the scratch arrays of the level.
struct ComponentTask {
  const Work& w;
  const Topology& topo;
  const std::vector<double>& P;
  const HierarchyOptions& opt;
  int step;
  std::uint32_t c;                        // component number
  const std::uint32_t* cf;                // its faces
  std::uint32_t cn;                       // how many
  std::uint32_t cnv;                      // its vertices
  std::vector<std::uint32_t>& dist;       // relaxed: BFS distance of faces from the boundary
  std::vector<std::uint32_t>& explained;  // relaxed: component whose kept labeling explains the face
};

std::uint32_t count_component_vertices(const Work& w, const std::uint32_t* cf, std::uint32_t cn, std::uint32_t c,
                                       std::vector<std::uint32_t>& vstamp) {
  std::uint32_t cnv = 0;
  for (std::uint32_t i = 0; i < cn; ++i)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t x = w.faces[3 * std::size_t(cf[i]) + k];
      if (vstamp[x] != c) {
        vstamp[x] = c;
        ++cnv;
      }
    }
  return cnv;
}

ComponentResult failed(ComponentResult cr, std::string why) {
  cr.ok = false;
  cr.reason = std::move(why);
  cr.report.kept = false;
  cr.report.note = cr.reason;
  return cr;
}

// Fact 2: two vertices that must be even cannot be adjacent. Returns the reason if two are, and
// the first corner (face, corner) of a must-be-even vertex, if any.
std::string adjacent_extraordinary(const ComponentTask& t, const Crawler& crawler, std::uint32_t& face,
                                   std::uint32_t& corner) {
  const std::uint32_t* F = t.w.faces.data();
  face = kNone;
  corner = 0;
  for (std::uint32_t i = 0; i < t.cn; ++i)
    for (std::uint32_t k = 0; k < 3; ++k) {
      const std::uint32_t a = F[3 * t.cf[i] + k], b = F[3 * t.cf[i] + (k + 1) % 3];
      const bool ea = !crawler.may_be_odd(a), eb = !crawler.may_be_odd(b);
      if (ea && face == kNone) {
        face = t.cf[i];
        corner = k;
      }
      if (ea && eb)
        return "vertices " + str(std::min(t.w.orig[a], t.w.orig[b])) + " and " +
               str(std::max(t.w.orig[a], t.w.orig[b])) + " are both extraordinary and adjacent";
    }
  return {};
}

// A seed face and its three neighbours.
std::vector<std::uint32_t> seed_and_neighbours(const Topology& topo, std::uint32_t f0) {
  std::vector<std::uint32_t> seeds{f0};
  for (int k = 0; k < 3; ++k)
    if (topo.twin[3 * f0 + k] != kNone) seeds.push_back(topo.twin[3 * f0 + k] / 3);
  return seeds;
}

// Relaxed seed: the face farthest from the boundary (BFS over faces), ties broken geometrically.
std::uint32_t farthest_from_boundary(const ComponentTask& t) {
  const std::vector<std::uint32_t>& twin = t.topo.twin;
  if (t.dist.empty()) t.dist.assign(t.w.faces.size() / 3, kNone);
  std::vector<std::uint32_t> queue;
  for (std::uint32_t i = 0; i < t.cn; ++i) {
    const std::uint32_t f = t.cf[i];
    if (twin[3 * f] == kNone || twin[3 * f + 1] == kNone || twin[3 * f + 2] == kNone) {
      t.dist[f] = 0;
      queue.push_back(f);
    }
  }
  for (std::size_t qi = 0; qi < queue.size(); ++qi) {
    const std::uint32_t f = queue[qi];
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t g = twin[3 * f + k];
      if (g != kNone && t.dist[g / 3] == kNone) {
        t.dist[g / 3] = t.dist[f] + 1;
        queue.push_back(g / 3);
      }
    }
  }
  std::uint32_t f0 = t.cf[0];
  std::array<double, 9> best_key{};
  for (std::uint32_t i = 0; i < t.cn; ++i) {
    const std::uint32_t f = t.cf[i];
    if (i == 0 || t.dist[f] > t.dist[f0] || (t.dist[f] == t.dist[f0] && face_key(t.w, f, t.P) < best_key)) {
      f0 = f;
      best_key = face_key(t.w, f, t.P);
    }
  }
  return f0;
}

// Crawls from each seed that no earlier valid labeling already has as a central face; the
// reason of the first failed crawl goes to first_reason.
std::vector<Hypothesis> crawl_candidates(const ComponentTask& t, Crawler& crawler,
                                         const std::vector<std::uint32_t>& seeds, std::string& first_reason) {
  std::vector<Hypothesis> cands;
  for (std::uint32_t s : seeds) {
    bool known = false;  // a seed that is central in a valid labeling would give it again
    for (const Hypothesis& h : cands)
      known = known || std::find(h.central.begin(), h.central.end(), s) != h.central.end();
    if (known) continue;
    Hypothesis h = crawler.crawl(s, t.cn, t.cnv);
    if (!h.valid) {
      if (first_reason.empty()) first_reason = h.reason;
      continue;
    }
    cands.push_back(std::move(h));
  }
  return cands;
}

std::string no_candidate_reason(const std::vector<std::uint32_t>& seeds, const std::string& first_reason) {
  return seeds.size() == 1 ? first_reason : "no seed face yields a valid 1-to-4 split (" + first_reason + ")";
}

// Ranks the candidates (or takes the caller's choice) and fills the report; returns the index
// in cands of the labeling taken.
std::size_t choose_candidate(const ComponentTask& t, std::vector<Hypothesis>& cands, ComponentReport& report) {
  report.candidates = u32(cands.size());
  const std::vector<std::size_t> order = rank_candidates(cands, t.w, t.P);
  if (cands.size() > 1)
    for (std::size_t i : order) report.energies.push_back(cands[i].mean_energy);
  std::size_t pick = 0;
  if (const HierarchyChoice* choice = find_choice(t.opt, t.step, t.c)) {
    if (choice->candidate >= cands.size())
      throw UsageError("hierarchy choice: component " + str(t.c) + " at step " + str(t.step) + " has " +
                       str(cands.size()) + " candidate(s), not " + str(choice->candidate + 1));
    pick = choice->candidate;
  }
  report.chosen = u32(pick);
  if (cands.size() > 1)
    report.note = "ambiguous: " + str(cands.size()) + " valid labelings, candidate " + str(pick) +
                  " taken (mean wavelet energies of the best two: " + fmt(report.energies[0]) + ", " +
                  fmt(report.energies[1]) + ")";
  return order[pick];
}

ComponentResult accepted(ComponentResult cr, Hypothesis h) {
  cr.ok = true;
  cr.chosen = std::move(h);
  cr.report.covered_faces = u32(4 * cr.chosen.central.size());
  return cr;
}

// Strict policy (docs/algorithms.md §1.2): the component must be exactly a 1-to-4 split.
ComponentResult invert_component_strict(const ComponentTask& t, Crawler& crawler, ComponentResult cr) {
  if (t.cn % 4 != 0) return failed(std::move(cr), "face count " + str(t.cn) + " is not divisible by 4");
  std::uint32_t ex_face = kNone, ex_corner = 0;
  std::string adjacent = adjacent_extraordinary(t, crawler, ex_face, ex_corner);
  if (!adjacent.empty()) return failed(std::move(cr), adjacent);
  std::vector<std::uint32_t> seeds;
  if (ex_face != kNone) {
    // An extraordinary vertex x is even, so a face (x, a, b) is a corner face and the face
    // across (a, b) is central: one crawl decides, and the labeling is unique.
    const std::uint32_t tw = t.topo.twin[3 * ex_face + (ex_corner + 1) % 3];
    if (tw == kNone)
      return failed(std::move(cr), "vertex " + str(t.w.orig[t.w.faces[3 * ex_face + ex_corner]]) +
                                       " is extraordinary but the edge opposite it in a face is on the boundary");
    seeds.push_back(tw / 3);
  } else {
    seeds = seed_and_neighbours(t.topo, t.cf[0]);
  }
  std::string first_reason;
  std::vector<Hypothesis> cands = crawl_candidates(t, crawler, seeds, first_reason);
  if (cands.empty()) return failed(std::move(cr), no_candidate_reason(seeds, first_reason));
  const std::size_t pick = choose_candidate(t, cands, cr.report);
  return accepted(std::move(cr), std::move(cands[pick]));
}

// Relaxed: a labeling that makes a must-be-even vertex even is the only one of its region with
// that vertex even (the strict single-seed argument); one that does not is confirmed by nothing:
// a cropped regular region (or a base mesh that is no split at all) admits one locally. Prefer
// anchored labelings; keep an unanchored one only if the energy decides between several.
void prefer_anchored(std::vector<Hypothesis>& cands) {
  const std::size_t anchored =
      std::size_t(std::count_if(cands.begin(), cands.end(), [](const Hypothesis& x) { return x.anchored; }));
  if (anchored > 0 && anchored < cands.size())
    cands.erase(std::remove_if(cands.begin(), cands.end(), [](const Hypothesis& x) { return !x.anchored; }),
                cands.end());
}

// Relaxed: in a cropped split, a face left unexplained belongs to a coarse triangle that lost one
// of its four faces, so it has a vertex on the boundary. An unexplained face away from the
// boundary means the labeling is not the restriction of a split (or the crawl could not reach
// part of the component): leave the component out rather than guess. Returns the reason, if any.
std::string unexplained_interior_face(const ComponentTask& t, const Hypothesis& h) {
  const std::uint32_t* F = t.w.faces.data();
  if (t.explained.empty()) t.explained.assign(t.w.faces.size() / 3, kNone);
  for (std::uint32_t f : h.central) {
    t.explained[f] = t.c;
    for (int k = 0; k < 3; ++k) t.explained[t.topo.twin[3 * f + k] / 3] = t.c;
  }
  for (std::uint32_t i = 0; i < t.cn; ++i) {
    const std::uint32_t f = t.cf[i];
    if (t.explained[f] == t.c) continue;
    bool touches = false;
    for (int k = 0; k < 3; ++k) touches = touches || !(t.topo.fan[F[3 * f + k]] & kClosedSingle);
    if (!touches)
      return "face (" + str(t.w.orig[F[3 * f]]) + ", " + str(t.w.orig[F[3 * f + 1]]) + ", " +
             str(t.w.orig[F[3 * f + 2]]) + ") is unexplained although it does not touch the boundary";
  }
  return {};
}

// Relaxed policy (docs/algorithms.md §1.11): the component may be a cropped split; a labeling is kept
// only when the evidence decides it (anchoring, energy, coverage, size, no interior gap).
ComponentResult invert_component_relaxed(const ComponentTask& t, Crawler& crawler, ComponentResult cr) {
  std::uint32_t ex_face = kNone, ex_corner = 0;
  std::string adjacent = adjacent_extraordinary(t, crawler, ex_face, ex_corner);
  if (!adjacent.empty()) return failed(std::move(cr), adjacent);
  const std::vector<std::uint32_t> seeds = seed_and_neighbours(t.topo, farthest_from_boundary(t));
  std::string first_reason;
  std::vector<Hypothesis> cands = crawl_candidates(t, crawler, seeds, first_reason);
  if (cands.empty()) return failed(std::move(cr), no_candidate_reason(seeds, first_reason));
  prefer_anchored(cands);
  const HierarchyChoice* choice = find_choice(t.opt, t.step, t.c);
  if (cands.size() == 1 && !cands[0].anchored && !choice) {
    cr.report.candidates = 1;
    return failed(std::move(cr),
                  "the only consistent labeling has no vertex that must be even, so nothing confirms it");
  }
  const std::size_t pick = choose_candidate(t, cands, cr.report);
  const std::vector<double>& e = cr.report.energies;
  if (!choice && cands.size() > 1 && !(e[0] <= t.opt.ambiguity_ratio * e[1])) {
    // The reason first: `failed` takes cr by value, and its argument may be moved before the
    // reason reads e (clang moves first: a null reference, fuzz_chain_ply).
    std::string reason = str(cands.size()) + " valid labelings whose mean wavelet energies (" + fmt(e[0]) + ", " +
                         fmt(e[1]) + ") are too close to choose";
    return failed(std::move(cr), reason);
  }
  const Hypothesis& h = cands[pick];
  const double cov = 4.0 * double(h.central.size()) / double(t.cn);
  if (cov < t.opt.min_coverage)
    return failed(std::move(cr), "the labeling explains only " + fmt(100.0 * cov) + " % of the faces");
  if (h.odd.size() < t.opt.min_odd)
    return failed(std::move(cr), "the labeling gives only " + str(h.odd.size()) +
                                     " coefficients (min_odd = " + str(t.opt.min_odd) + ")");
  std::string gap = unexplained_interior_face(t, h);
  if (!gap.empty()) return failed(std::move(cr), gap);
  return accepted(std::move(cr), std::move(cands[pick]));
}

// Strict: every component must invert (the first failure ends the step). Relaxed: at least one.
bool level_inverts(const std::vector<ComponentResult>& comps, const HierarchyOptions& opt, StepResult& res) {
  bool any = false;
  for (const ComponentResult& cr : comps) {
    if (!cr.ok && !opt.relaxed) {
      res.reason = "component " + str(cr.report.component) + " (" + str(cr.report.faces) + " faces): " + cr.reason;
      for (const ComponentResult& x : comps) res.report.components.push_back(x.report);
      return false;
    }
    any = any || cr.ok;
  }
  for (const ComponentResult& cr : comps) res.report.components.push_back(cr.report);
  if (!any) {
    res.reason = "no component could be inverted";
    if (!comps.empty())
      res.reason += " (component " + str(comps[0].report.component) + " (" + str(comps[0].report.faces) +
                    " faces): " + comps[0].reason + ")";
    return false;
  }
  return true;
}

// Assembles the level from the kept labelings: odd vertices with parents, coarse faces in the
// order of their central faces, and the coarse working mesh. False (with the reason) if two
// components would give one coarse edge two odd vertices.
bool assemble_level(const Work& w, const std::vector<ComponentResult>& comps, Crawler& crawler, StepResult& res) {
  const std::uint32_t nf = u32(w.faces.size() / 3);
  std::vector<std::uint32_t> coarse_of(nf, kNone);  // central face -> index of its opp triple
  std::vector<std::uint32_t> opp_all;
  std::vector<std::uint32_t> parent_of(2 * std::size_t(w.nv), kNone);  // odd vertex -> its parents (local)
  std::size_t num_odd = 0;
  for (const ComponentResult& cr : comps) {
    if (!cr.ok) continue;
    const Hypothesis& h = cr.chosen;
    for (std::size_t i = 0; i < h.central.size(); ++i) {
      coarse_of[h.central[i]] = u32(opp_all.size() / 3);
      opp_all.insert(opp_all.end(), h.opp.begin() + 3 * std::ptrdiff_t(i), h.opp.begin() + 3 * std::ptrdiff_t(i) + 3);
    }
    for (std::size_t i = 0; i < h.odd.size(); ++i) {
      parent_of[2 * std::size_t(h.odd[i])] = h.par[2 * i];
      parent_of[2 * std::size_t(h.odd[i]) + 1] = h.par[2 * i + 1];
    }
    num_odd += h.odd.size();
    res.report.covered_faces += cr.report.covered_faces;
  }
  // Ascending local index is ascending input index (orig is increasing).
  std::vector<std::uint32_t> local_pairs;
  local_pairs.reserve(2 * num_odd);
  res.level.odd.reserve(num_odd);
  res.level.parents.reserve(2 * num_odd);
  for (std::uint32_t v = 0; v < w.nv; ++v) {
    if (parent_of[2 * std::size_t(v)] == kNone) continue;
    const std::uint32_t p = parent_of[2 * std::size_t(v)], q = parent_of[2 * std::size_t(v) + 1];
    res.level.odd.push_back(w.orig[v]);
    res.level.parents.push_back(w.orig[p]);
    res.level.parents.push_back(w.orig[q]);
    local_pairs.push_back(p);
    local_pairs.push_back(q);
  }
  // A coarse edge has one odd vertex, across components too (two components touching at two
  // vertices would otherwise merge into a non-manifold coarse mesh).
  const std::size_t dup = crawler.duplicate_pair(local_pairs);
  if (dup != Crawler::kNoDup) {
    res.reason = "vertices " + str(res.level.parents[2 * dup]) + " and " + str(res.level.parents[2 * dup + 1]) +
                 " would be the parents of two odd vertices in different components";
    return false;
  }
  std::vector<std::uint32_t> newid(w.nv, kNone);
  for (std::uint32_t x : opp_all) newid[x] = 0;
  Work& cw = res.coarse;
  for (std::uint32_t v = 0; v < w.nv; ++v)
    if (newid[v] == 0) {
      newid[v] = cw.nv++;
      cw.orig.push_back(w.orig[v]);
    }
  const std::size_t ncf = opp_all.size() / 3;
  res.level.faces.reserve(3 * ncf);
  cw.faces.reserve(3 * ncf);
  cw.comp.reserve(ncf);
  for (std::uint32_t f = 0; f < nf; ++f) {
    if (coarse_of[f] == kNone) continue;
    const std::uint32_t* o = &opp_all[3 * std::size_t(coarse_of[f])];
    for (int k = 0; k < 3; ++k) {
      res.level.faces.push_back(w.orig[o[k]]);
      cw.faces.push_back(newid[o[k]]);
    }
    cw.comp.push_back(w.comp[f]);
  }
  return true;
}

// One step of recovery: every component inverted under the strict or the relaxed policy, then
// the coarser level assembled.
StepResult invert_one_level(const Work& w, Topology topo, Crawler& crawler, const std::vector<double>& P,
                            const HierarchyOptions& opt, int step) {
  StepResult res;
  res.report.faces = u32(w.faces.size() / 3);
  if (!topo.error.empty()) {
    res.reason = topo.error;
    return res;
  }
  const ComponentFaces groups = faces_by_component(w);
  std::vector<std::uint32_t> vstamp(w.nv, kNone), dist, explained;
  crawler.bind(w, topo);

  std::vector<ComponentResult> comps;
  for (std::uint32_t c = 0; c < groups.count(); ++c) {
    const std::uint32_t* cf = groups.faces.data() + groups.start[c];
    const std::uint32_t cn = groups.start[c + 1] - groups.start[c];
    if (cn == 0) continue;  // dropped at a finer level
    const ComponentTask task{w,    topo,     P, opt, step, c, cf, cn, count_component_vertices(w, cf, cn, c, vstamp),
                             dist, explained};
    ComponentResult cr;
    cr.report.component = c;
    cr.report.faces = cn;
    cr = opt.relaxed ? invert_component_relaxed(task, crawler, std::move(cr))
                     : invert_component_strict(task, crawler, std::move(cr));
    const bool stop = !cr.ok && !opt.relaxed;
    comps.push_back(std::move(cr));
    if (stop) break;
  }
  if (!level_inverts(comps, opt, res) || !assemble_level(w, comps, crawler, res)) return res;
  res.ok = true;
  return res;
}

// Components of the input by edge adjacency, numbered in order of their first face.
std::vector<std::uint32_t> edge_components(const Work& w, const Topology& t) {
  const std::uint32_t nf = u32(w.faces.size() / 3);
  std::vector<std::uint32_t> comp(nf, kNone), queue;
  std::uint32_t n = 0;
  for (std::uint32_t f = 0; f < nf; ++f) {
    if (comp[f] != kNone) continue;
    comp[f] = n;
    queue.assign(1, f);
    for (std::size_t qi = 0; qi < queue.size(); ++qi) {
      const std::uint32_t g = queue[qi];
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t tw = t.twin[3 * g + k];
        if (tw != kNone && comp[tw / 3] == kNone) {
          comp[tw / 3] = n;
          queue.push_back(tw / 3);
        }
      }
    }
    ++n;
  }
  return comp;
}

}  // namespace

Hierarchy recover_hierarchy(const Mesh& mesh, const HierarchyOptions& options) {
  if (options.max_levels < 0) throw UsageError("max_levels must be ≥ 0");
  if (!(options.min_coverage >= 0.0 && options.min_coverage <= 1.0)) throw UsageError("min_coverage must be in [0, 1]");
  if (!(options.ambiguity_ratio >= 0.0 && options.ambiguity_ratio <= 1.0))
    throw UsageError("ambiguity_ratio must be in [0, 1]");
  if (mesh.faces.size() % 3 != 0 || mesh.positions.size() % 3 != 0)
    throw InputError(options.name, "", "face or position array length is not a multiple of 3");
  if (mesh.num_vertices() >= kNotInHierarchy || mesh.faces.size() >= kNotInHierarchy)
    throw InputError(options.name, "", "mesh too large for 32-bit indices");
  validate_mesh(mesh, options.name);

  Hierarchy h;
  h.num_vertices = u32(mesh.num_vertices());
  if (mesh.num_faces() == 0) {
    h.failed = true;
    h.stop_reason = "level 1 below the input: the mesh has no faces";
    return h;
  }
  Work w;
  w.nv = h.num_vertices;
  w.faces = mesh.faces;
  w.orig.resize(w.nv);
  std::iota(w.orig.begin(), w.orig.end(), 0u);
  Topology topo = build_topology(w, true);
  if (!topo.error.empty()) {
    h.failed = true;
    h.stop_reason = "level 1 below the input: " + topo.error;
    return h;
  }
  w.comp = edge_components(w, topo);
  Crawler crawler(options.relaxed);
  std::vector<HierarchyLevel> fine_to_coarse;
  std::vector<LevelReport> reports;
  for (int step = 0;; ++step) {
    if (step == options.max_levels) {
      h.stop_reason = "stopped at max_levels = " + std::to_string(options.max_levels);
      break;
    }
    if (step > 0) topo = build_topology(w, false);
    StepResult r = invert_one_level(w, std::move(topo), crawler, mesh.positions, options, step);
    if (!r.ok) {
      h.failed = true;
      h.stop_reason = "level " + std::to_string(step + 1) + " below the input: " + r.reason;
      break;
    }
    fine_to_coarse.push_back(std::move(r.level));
    reports.push_back(std::move(r.report));
    w = std::move(r.coarse);
  }
  h.levels.assign(std::make_move_iterator(fine_to_coarse.rbegin()), std::make_move_iterator(fine_to_coarse.rend()));
  h.reports.assign(std::make_move_iterator(reports.rbegin()), std::make_move_iterator(reports.rend()));
  return h;
}

namespace {
void enumerate(const Mesh& mesh, HierarchyOptions& opt, int steps, std::size_t max_count, std::vector<Hierarchy>& out,
               bool& truncated) {
  if (out.size() >= max_count) {
    truncated = true;
    return;
  }
  Hierarchy h = recover_hierarchy(mesh, opt);
  // The first ambiguous (step, component) not fixed yet, finest step first.
  for (int s = 0; s < h.depth() && (steps < 0 || s < steps); ++s) {
    const LevelReport& r = h.reports[std::size_t(h.depth() - 1 - s)];
    for (const ComponentReport& c : r.components) {
      if (c.candidates < 2 || find_choice(opt, s, c.component)) continue;
      for (std::uint32_t k = 0; k < c.candidates; ++k) {
        opt.choices.push_back({s, c.component, k});
        enumerate(mesh, opt, steps, max_count, out, truncated);
        opt.choices.pop_back();
      }
      return;
    }
  }
  out.push_back(std::move(h));
}
}  // namespace

std::vector<Hierarchy> enumerate_hierarchies(const Mesh& mesh, const HierarchyOptions& options, int steps,
                                             std::size_t max_count, bool* truncated) {
  HierarchyOptions opt = options;
  std::vector<Hierarchy> out;
  bool t = false;
  enumerate(mesh, opt, steps, max_count, out, t);
  if (truncated) *truncated = t;
  return out;
}

void require_levels(const Hierarchy& h, int min_levels, const std::string& file) {
  if (h.depth() < min_levels) {
    if (h.depth() == 0) throw InputError(file, "", "not a semi-regular mesh: " + h.stop_reason);
    throw InputError(file, "",
                     "only " + std::to_string(h.depth()) + " subdivision level(s), " + std::to_string(min_levels) +
                         " needed: " + h.stop_reason);
  }
}

namespace {
// lev[v] = the coarsest level whose mesh contains v (docs/hierarchy.md), checking on the way
// everything synthesis relies on.
std::vector<std::uint32_t> levels_of(const Hierarchy& h, const std::string& file) {
  const std::uint32_t nv = h.num_vertices;
  std::vector<std::uint32_t> lev(nv, kNotInHierarchy);
  auto bad = [&](std::size_t l, const std::string& what) {
    throw InputError(file, "level " + std::to_string(l), what);
  };
  for (std::size_t l = 0; l < h.levels.size(); ++l) {
    const HierarchyLevel& L = h.levels[l];
    if (L.faces.size() % 3 != 0) bad(l, "face array length is not a multiple of 3");
    if (L.parents.size() != 2 * L.odd.size()) bad(l, "parent array length is not twice the odd vertex count");
    for (std::size_t i = 0; i < L.faces.size(); ++i) {
      const std::uint32_t x = L.faces[i];
      if (x >= nv) bad(l, "face vertex " + std::to_string(x) + " is out of range");
      if (lev[x] == kNotInHierarchy) lev[x] = std::uint32_t(l);
      if (i % 3 == 2 &&
          (L.faces[i] == L.faces[i - 1] || L.faces[i] == L.faces[i - 2] || L.faces[i - 1] == L.faces[i - 2]))
        bad(l, "face " + std::to_string(i / 3) + " is degenerate");
    }
    for (std::size_t i = 0; i < L.odd.size(); ++i) {
      const std::uint32_t m = L.odd[i], p = L.parents[2 * i], q = L.parents[2 * i + 1];
      if (m >= nv || p >= nv || q >= nv) bad(l, "odd vertex " + std::to_string(i) + ": index out of range");
      if (p == q) bad(l, "odd vertex " + std::to_string(m) + " has twice the same parent");
      if (lev[p] > l || lev[q] > l)
        bad(l, "a parent of odd vertex " + std::to_string(m) + " is not a vertex of this level");
      if (lev[m] != kNotInHierarchy)
        bad(l, "odd vertex " + std::to_string(m) + " is already a vertex of a coarser level");
      lev[m] = std::uint32_t(l + 1);
    }
  }
  return lev;
}
}  // namespace

std::vector<std::uint32_t> vertex_levels(const Hierarchy& h) { return levels_of(h, ""); }

void validate_hierarchy(const Hierarchy& h, const std::string& file) { (void)levels_of(h, file); }

Mesh level_mesh(const Hierarchy& h, const Mesh& input, int level, std::vector<std::uint32_t>* input_vertex) {
  if (level < 0 || level > h.depth()) throw UsageError("level " + std::to_string(level) + " does not exist");
  if (input.num_vertices() != h.num_vertices) throw UsageError("level_mesh: the mesh is not the hierarchy's input");
  const std::vector<std::uint32_t>& faces = level == h.depth() ? input.faces : h.levels[std::size_t(level)].faces;
  std::vector<std::uint32_t> id(h.num_vertices, kNone);
  for (std::uint32_t x : faces) id[x] = 0;
  Mesh m;
  std::vector<std::uint32_t> back;
  for (std::uint32_t v = 0; v < h.num_vertices; ++v)
    if (id[v] == 0) {
      id[v] = u32(back.size());
      back.push_back(v);
      for (int k = 0; k < 3; ++k) m.positions.push_back(input.positions[3 * std::size_t(v) + k]);
    }
  m.faces.resize(faces.size());
  for (std::size_t i = 0; i < faces.size(); ++i) m.faces[i] = id[faces[i]];
  if (input_vertex) *input_vertex = std::move(back);
  return m;
}

}  // namespace wm
