// The attacks of wm/attack.hpp that change the topology: crop, reorder, subdivide (midpoint).
// Each builds a wm::Rewrite over the document's source vertices (wm/rewrite.hpp).
#include <algorithm>
#include <cmath>
#include <map>

#include "wm/attack.hpp"
#include "wm/topology.hpp"
#include "wm/error.hpp"
#include "wm/hierarchy.hpp"
#include "wm/random.hpp"
#include "wm/subdivide.hpp"
#include "attack/topology_parts.hpp"

namespace wm {

namespace {

// Source positions from the current welded positions.
std::vector<double> current_source_positions(const Document& doc, const std::vector<double>& positions) {
  if (positions.size() != doc.mesh.positions.size())
    throw Error(doc.name, "", "internal: position count does not match the document");
  std::vector<double> p(3 * doc.welded_of_source.size());
  for (std::size_t s = 0; s < doc.welded_of_source.size(); ++s)
    for (std::size_t k = 0; k < 3; ++k) p[3 * s + k] = positions[3 * std::size_t(doc.welded_of_source[s]) + k];
  return p;
}

// A uniform index in [0, n) from 64 random bits.
std::size_t below(std::uint64_t bits, std::size_t n) {
  const std::size_t j = static_cast<std::size_t>(unit_from_bits(bits) * double(n));
  return std::min(j, n - 1);
}

Rewrite crop(const Document& doc, const std::vector<double>& positions, const CropOptions& o, AttackReport& rep) {
  const Mesh& m = doc.mesh;
  const std::size_t n = m.num_vertices();
  const std::size_t k = static_cast<std::size_t>(std::llround(o.fraction * double(n)));
  std::vector<double> c(n);
  for (std::size_t v = 0; v < n; ++v) c[v] = positions[3 * v + std::size_t(o.axis)];
  std::vector<char> removed(n, 0);
  double d = HUGE_VAL;
  if (k >= n) {
    d = -HUGE_VAL;
  } else if (k > 0) {
    std::vector<double> sorted = c;
    std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(n - k - 1), sorted.end());
    d = sorted[n - k - 1];  // the (n-k)-th smallest: the k largest lie above it
  }
  for (std::size_t v = 0; v < n; ++v) removed[v] = c[v] > d;
  const std::vector<std::uint32_t> sf = source_faces(doc);
  const std::vector<double> sp = current_source_positions(doc, positions);
  std::vector<std::uint32_t> new_of(doc.welded_of_source.size(), 0xFFFFFFFFu);
  std::vector<std::uint32_t> kept_faces;
  for (std::size_t f = 0; f < m.num_faces(); ++f)
    if (!removed[m.faces[3 * f]] && !removed[m.faces[3 * f + 1]] && !removed[m.faces[3 * f + 2]]) {
      kept_faces.push_back(std::uint32_t(f));
      for (int q = 0; q < 3; ++q) new_of[sf[3 * f + std::size_t(q)]] = 0;
    }
  Rewrite r;
  for (std::size_t s = 0; s < new_of.size(); ++s)
    if (new_of[s] == 0) new_of[s] = r.add_vertex({{std::uint32_t(s), 1.0}}, &sp[3 * s]);
  for (std::uint32_t f : kept_faces) r.add_face(new_of[sf[3 * f]], new_of[sf[3 * f + 1]], new_of[sf[3 * f + 2]], f);
  std::size_t gone = 0;
  for (char x : removed) gone += std::size_t(x);
  rep.numbers = {{"fraction", o.fraction}, {"plane", d}};
  rep.integers = {{"vertices_removed", gone}, {"faces_removed", m.num_faces() - kept_faces.size()}};
  rep.words = {{"axis", std::string(1, "xyz"[o.axis])}};
  return r;
}

Rewrite reorder(const Document& doc, const std::vector<double>& positions, const ReorderOptions& o, AttackReport& rep) {
  const std::vector<std::uint32_t> sf = source_faces(doc);
  const std::vector<double> sp = current_source_positions(doc, positions);
  const std::size_t nv = doc.welded_of_source.size(), nf = sf.size() / 3;
  // order[i] = the old vertex that becomes vertex i.
  std::vector<std::uint32_t> order(nv), forder(nf);
  for (std::size_t i = 0; i < nv; ++i) order[i] = std::uint32_t(i);
  for (std::size_t i = 0; i < nf; ++i) forder[i] = std::uint32_t(i);
  for (std::size_t i = nv; i > 1; --i) std::swap(order[i - 1], order[below(random_bits(o.seed, nv - i), i)]);
  for (std::size_t i = nf; i > 1; --i) std::swap(forder[i - 1], forder[below(random_bits(o.seed, nv + nf - i), i)]);
  std::vector<std::uint32_t> new_of(nv);
  Rewrite r;
  for (std::size_t i = 0; i < nv; ++i)
    new_of[order[i]] = r.add_vertex({{order[i], 1.0}}, &sp[3 * std::size_t(order[i])]);
  for (std::size_t i = 0; i < nf; ++i) {
    const std::size_t f = forder[i];
    const std::size_t rot = std::size_t(random_bits(o.seed, nv + nf + i) % 3);
    const std::uint32_t a = new_of[sf[3 * f + rot]], b = new_of[sf[3 * f + (rot + 1) % 3]],
                        c = new_of[sf[3 * f + (rot + 2) % 3]];
    r.add_face(a, b, c, std::uint32_t(f));
  }
  rep.integers = {{"seed", o.seed}};
  return r;
}

Rewrite subdivide(const Document& doc, const std::vector<double>& positions, const SubdivideOptions& o,
                  AttackReport& rep) {
  if (o.scheme == SubdivisionScheme::loop) return detail::loop_rewrite(doc, positions, o.levels, rep);
  if (o.scheme == SubdivisionScheme::sqrt3) return detail::sqrt3_rewrite(doc, positions, o.levels, rep);
  Mesh src;
  src.positions = current_source_positions(doc, positions);
  src.faces = source_faces(doc);
  const std::size_t ns = src.num_vertices();
  Hierarchy h;
  const Mesh out = subdivide_midpoint(src, o.levels, nullptr, &h);
  // Terms of every vertex of the result, composed level by level: an odd vertex of M^(l+1) is
  // ½·(its parents), which are vertices of M^l (indices of the result: vertices keep theirs).
  std::vector<std::vector<std::pair<std::uint32_t, double>>> terms(out.num_vertices());
  for (std::size_t s = 0; s < ns; ++s) terms[s] = {{std::uint32_t(s), 1.0}};
  for (const HierarchyLevel& level : h.levels)
    for (std::size_t i = 0; i < level.odd.size(); ++i) {
      std::map<std::uint32_t, double> sum;
      for (int q = 0; q < 2; ++q)
        for (const auto& [s, w] : terms[level.parents[2 * i + std::size_t(q)]]) sum[s] += 0.5 * w;
      terms[level.odd[i]].assign(sum.begin(), sum.end());
    }
  Rewrite r;
  for (std::size_t v = 0; v < out.num_vertices(); ++v) {
    if (terms[v].empty()) throw Error(doc.name, "", "internal: a subdivided vertex has no parents");
    r.add_vertex(terms[v], &out.positions[3 * v]);
  }
  // The four faces of input face f come in place 4f … 4f+3, per split.
  std::size_t per = 1;
  for (int l = 0; l < o.levels; ++l) per *= 4;
  for (std::size_t f = 0; f < out.num_faces(); ++f)
    r.add_face(out.faces[3 * f], out.faces[3 * f + 1], out.faces[3 * f + 2], std::uint32_t(f / per));
  rep.integers = {{"levels", std::uint64_t(o.levels)}};
  rep.words = {{"scheme", "midpoint"}};
  return r;
}

}  // namespace

const char* attack_name(const TopologyAttack& attack) {
  static const char* const names[] = {"crop", "reorder", "subdivide", "simplify", "draco"};
  return names[attack.index()];
}

void validate_attack(const TopologyAttack& attack) {
  if (const auto* c = std::get_if<CropOptions>(&attack)) {
    if (!(c->fraction >= 0 && c->fraction < 1)) throw UsageError("crop: fraction must be in [0, 1)");
    if (c->axis < 0 || c->axis > 2) throw UsageError("crop: axis must be x, y or z");
  } else if (const auto* s = std::get_if<SubdivideOptions>(&attack)) {
    if (s->levels < 0 || s->levels > 8) throw UsageError("subdivide: levels must be in [0, 8]");
  } else if (const auto* q = std::get_if<SimplifyOptions>(&attack)) {
    if (!(q->ratio > 0 && q->ratio <= 1)) throw UsageError("simplify: ratio must be in (0, 1]");
  } else if (const auto* d = std::get_if<DracoOptions>(&attack)) {
    if (d->position_bits < 1 || d->position_bits > 30) throw UsageError("draco: position_bits must be in [1, 30]");
  }
}

Rewrite topology_rewrite(const Document& doc, const std::vector<double>& positions, const TopologyAttack& attack,
                         AttackReport* report) {
  validate_attack(attack);
  AttackReport rep;
  rep.name = attack_name(attack);
  Rewrite r;
  if (const auto* c = std::get_if<CropOptions>(&attack)) r = crop(doc, positions, *c, rep);
  else if (const auto* o = std::get_if<ReorderOptions>(&attack)) r = reorder(doc, positions, *o, rep);
  else if (const auto* q = std::get_if<SimplifyOptions>(&attack)) r = detail::simplify_rewrite(doc, positions, *q, rep);
  else if (const auto* d = std::get_if<DracoOptions>(&attack)) r = detail::draco_rewrite(doc, positions, *d, rep);
  else r = subdivide(doc, positions, std::get<SubdivideOptions>(attack), rep);
  if (report) *report = rep;
  return r;
}

}  // namespace wm
