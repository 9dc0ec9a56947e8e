// The method on a whole stream; see wm/watermark.hpp for the decisions it implements.
#include "wm/watermark.hpp"

#include <algorithm>
#include <cmath>

#include "core/parallel.hpp"
#include "wm/error.hpp"

namespace wm {

namespace {

Mesh current_mesh(const Stream& s) {
  Mesh m;
  m.positions = s.positions;
  m.faces = s.source.mesh.faces;
  return m;
}

// Component of each vertex: the pose's (one frame per component) or, without a pose, the
// vertex-connected components of the mesh.
std::vector<std::uint32_t> components_of(const Stream& s, std::uint32_t& count) {
  if (s.pose) {
    count = std::uint32_t(s.pose->components.size());
    return s.pose->component;
  }
  return vertex_components(s.source.mesh, &count);
}

// Sorted undirected edges of M^level with the faces on them, for the normal look-up.
struct EdgeFace {
  std::uint32_t a, b, face;
  bool operator<(const EdgeFace& o) const { return a != o.a ? a < o.a : (b != o.b ? b < o.b : face < o.face); }
};

}  // namespace

void analyze_stream(Stream& s, const AnalyzeOptions& options) {
  HierarchyOptions ho;
  ho.max_levels = options.max_levels;
  ho.relaxed = options.relaxed;
  ho.name = s.source.name;
  Hierarchy h = recover_hierarchy(current_mesh(s), ho);
  if (h.depth() == 0 && !options.relaxed && options.relaxed_fallback) {
    ho.relaxed = true;
    Hierarchy r = recover_hierarchy(current_mesh(s), ho);
    if (r.depth() > 0) h = std::move(r);
  }
  require_levels(h, 1, s.source.name);
  s.wavelets = analyze_lazy(h, s.positions);
  s.hierarchy = std::move(h);
  s.mark.reset();
}

std::vector<double> synthesize_positions(const Stream& s) {
  if (!s.hierarchy) throw InputError(s.source.name, "", "stream has no coefficients: run wm-analyze first");
  return synthesized_lazy(*s.hierarchy, s.wavelets, s.positions);
}

int resolve_level(int level, int depth, const std::string& file) {
  int l = level < 0 ? depth + level : level;
  if (depth <= 0 || l < 0 || l >= depth)
    throw UsageError((file.empty() ? "" : file + ": ") + "--level " + std::to_string(level) +
                     " is out of range: the mesh has levels 0 to " +
                     std::to_string(depth - 1) + " (or -1 to -" + std::to_string(depth) + ")");
  return l;
}

LevelBand make_band(const Stream& s, int level, const MapOptions& map, bool with_normals) {
  if (!s.hierarchy) throw InputError(s.source.name, "", "stream has no coefficients: run wm-analyze first");
  const HierarchyLevel& L = s.hierarchy->levels.at(std::size_t(level));
  const std::vector<double>& W = s.wavelets.levels.at(std::size_t(level));
  const std::vector<double>& P = s.positions;
  const std::size_t n = L.num_odd();

  // Application points and their cells (design.md §5).
  std::vector<double> points(3 * n);
  std::vector<std::uint32_t> cell(n);
  detail::parallel_for(n, [&](std::size_t i) {
    std::uint32_t p = L.parents[2 * i], q = L.parents[2 * i + 1];
    for (int k = 0; k < 3; ++k) points[3 * i + k] = 0.5 * (P[3 * p + k] + P[3 * q + k]);
    cell[i] = cell_of_point(&points[3 * i], map);
  });
  // Components with too few coefficients in the band are left out (design.md §4).
  std::uint32_t ncomp = 0;
  std::vector<std::uint32_t> comp = components_of(s, ncomp);
  std::vector<std::size_t> in_band(ncomp, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (cell[i] != kNoCell && comp[L.odd[i]] != kNoComponent) in_band[comp[L.odd[i]]]++;
  LevelBand out;
  out.level = level;
  std::vector<char> used(ncomp, 0);
  for (std::uint32_t c = 0; c < ncomp; ++c) {
    if (in_band[c] >= kMinComponentCoefficients) {
      used[c] = 1;
      out.components_used++;
    } else if (in_band[c] > 0) {
      out.components_skipped++;
    } else {
      out.components_outside++;
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t c = comp[L.odd[i]];
    if (c != kNoComponent && used[c]) out.coefficient.push_back(std::uint32_t(i));
  }
  const std::size_t m = out.coefficient.size();
  out.band.w.resize(3 * m);
  out.band.points.resize(3 * m);
  for (std::size_t j = 0; j < m; ++j)
    for (int k = 0; k < 3; ++k) {
      out.band.w[3 * j + k] = W[3 * out.coefficient[j] + k];
      out.band.points[3 * j + k] = points[3 * out.coefficient[j] + k];
    }
  if (with_normals) {
    // Normal of M^level at the midpoint of edge (p, q): the sum of the (area-weighted) normals
    // of the faces of M^level on that edge, normalized.
    std::vector<EdgeFace> edges;
    edges.reserve(L.faces.size());
    for (std::size_t f = 0; f < L.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        std::uint32_t a = L.faces[3 * f + k], b = L.faces[3 * f + (k + 1) % 3];
        edges.push_back({std::min(a, b), std::max(a, b), std::uint32_t(f)});
      }
    std::sort(edges.begin(), edges.end());
    out.band.normals.assign(3 * m, 0.0);
    detail::parallel_for(m, [&](std::size_t j) {
      std::size_t i = out.coefficient[j];
      EdgeFace key{std::min(L.parents[2 * i], L.parents[2 * i + 1]), std::max(L.parents[2 * i], L.parents[2 * i + 1]), 0};
      double nrm[3] = {0, 0, 0};
      for (auto it = std::lower_bound(edges.begin(), edges.end(), key); it != edges.end() && it->a == key.a && it->b == key.b; ++it) {
        const std::uint32_t* t = &L.faces[3 * it->face];
        const double* a = &P[3 * t[0]];
        const double* b = &P[3 * t[1]];
        const double* c = &P[3 * t[2]];
        double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        nrm[0] += u[1] * v[2] - u[2] * v[1];
        nrm[1] += u[2] * v[0] - u[0] * v[2];
        nrm[2] += u[0] * v[1] - u[1] * v[0];
      }
      double len = std::sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
      if (len > 0)
        for (int k = 0; k < 3; ++k) out.band.normals[3 * j + k] = nrm[k] / len;
    });
  }
  return out;
}

int default_level(const Stream& s, const MapOptions& map) {
  if (!s.hierarchy) throw InputError(s.source.name, "", "stream has no coefficients: run wm-analyze first");
  const int J = s.hierarchy->depth();
  for (int l = 0; l < J; ++l) {
    LevelBand b = make_band(s, l, map, false);
    std::size_t in = 0;
    for (std::size_t j = 0; j < b.band.size(); ++j) in += cell_of_point(&b.band.points[3 * j], map) != kNoCell;
    if (in >= kDefaultLevelCoefficients) return l;
  }
  return J - 1;
}

MarkReport mark_stream(Stream& s, std::string_view key, const MarkOptions& options) {
  validate(options.embed);
  if (!s.hierarchy) throw InputError(s.source.name, "", "stream has no coefficients: run wm-analyze first");
  // γ and the map cells are defined in the normalized frame (design.md §4, §8): a mark made in
  // the file's own coordinates would not be found by a normalizing detector.
  if (!s.pose)
    throw InputError(s.source.name, "", "stream is not normalized: run wm-normalize before wm-analyze, or give wm-embed the mesh file");
  MarkReport rep;
  rep.level = options.level ? resolve_level(*options.level, s.hierarchy->depth(), s.source.name)
                            : default_level(s, options.embed.map);
  rep.gamma = options.embed.gamma;
  LevelBand b = make_band(s, rep.level, options.embed.map, true);
  rep.counts = embed(b.band, key, options.embed);
  DetectOptions self;
  self.map = options.embed.map;
  rep.z = detect(b.band, key, self).z;
  // Counted as StreamDetector counts its tests: the levels with a usable band × the frame
  // variants of the pose.
  std::size_t variants = 1, levels = 0;
  for (const ComponentPose& cp : s.pose->components) variants = std::max(variants, frame_variants(cp).size());
  for (int l = 0; l < s.hierarchy->depth(); ++l)
    levels += l == rep.level || make_band(s, l, options.embed.map, false).band.size() > 0;
  rep.z_needed = z_threshold(bonferroni(self.p_false, levels * variants));
  rep.components_marked = b.components_used;
  rep.components_skipped = b.components_skipped;
  rep.components_outside = b.components_outside;
  std::vector<double>& W = s.wavelets.levels[std::size_t(rep.level)];
  for (std::size_t j = 0; j < b.coefficient.size(); ++j)
    for (int k = 0; k < 3; ++k) W[3 * b.coefficient[j] + k] = b.band.w[3 * j + k];
  MarkRecord m;
  m.level = rep.level;
  m.gamma = rep.gamma;
  m.n_theta = options.embed.map.n_theta;
  m.n_phi = options.embed.map.n_phi;
  m.pole_band_deg = options.embed.map.pole_band_deg;
  m.coefficients_marked = rep.counts.marked;
  s.mark = m;
  // The stream's positions always hold its current geometry: a marked stream read by any tool
  // (wm-detect, wm-analyze, wm-normalize) is the marked mesh. Coarser levels do not move.
  synthesize_lazy(*s.hierarchy, s.wavelets, s.positions, rep.level);
  return rep;
}

StreamDetector::StreamDetector(const Stream& input, const DetectStreamOptions& options) {
  validate(options.detect);
  Stream s;
  s.source = input.source;
  s.positions = input.positions;
  if (options.normalize) {
    s.pose = compute_pose(current_mesh(s), {}, s.source.name);
    s.positions = apply_pose(*s.pose, s.positions);
  }
  // Strict recovery first: on a complete mesh it finds every level, so level numbers (counted
  // from the base) agree with the embedder's. Relaxed recovery, for cropped or damaged meshes,
  // drops levels whose part is too small to trust (a base with fewer than 64 edges), which
  // would shift the numbering of a complete mesh.
  AnalyzeOptions ao;
  HierarchyOptions ho;
  ho.name = s.source.name;
  Hierarchy strict = recover_hierarchy(current_mesh(s), ho);
  if (strict.depth() > 0 || !options.relaxed) {
    require_levels(strict, 1, s.source.name);
    s.wavelets = analyze_lazy(strict, s.positions);
    s.hierarchy = std::move(strict);
  } else {
    ao.relaxed = true;
    analyze_stream(s, ao);
  }
  depth_ = s.hierarchy->depth();
  std::vector<int> candidates;
  if (options.level) {
    candidates.push_back(resolve_level(*options.level, depth_, s.source.name));
  } else {
    for (int l = 0; l < depth_; ++l) candidates.push_back(l);
  }
  // Frames the normalization cannot tell apart (a symmetric shape: design.md §4,
  // docs/normalize.md) are all tried: variant v applies the v-th signed permutation of each
  // unstable component (the identity where a component has fewer). Each (level, variant) is
  // one test of the Bonferroni correction.
  std::size_t variants = 1;
  std::vector<std::vector<std::array<double, 9>>> frames;
  if (s.pose) {
    for (const ComponentPose& cp : s.pose->components) {
      frames.push_back(frame_variants(cp));
      variants = std::max(variants, frames.back().size());
    }
  }
  struct Entry {
    int level;
    LevelBand band;
  };
  std::vector<Entry> entries;
  const std::vector<double> base_positions = s.positions;
  for (std::size_t v = 0; v < variants; ++v) {
    if (v > 0) {
      s.positions = base_positions;
      for (std::size_t i = 0; i < s.pose->component.size(); ++i) {
        std::uint32_t c = s.pose->component[i];
        if (c == kNoComponent || v >= frames[c].size()) continue;
        const auto& P = frames[c][v];
        double y[3];
        for (int r = 0; r < 3; ++r) y[r] = P[3 * r] * base_positions[3 * i] + P[3 * r + 1] * base_positions[3 * i + 1] + P[3 * r + 2] * base_positions[3 * i + 2];
        for (int r = 0; r < 3; ++r) s.positions[3 * i + r] = y[r];
      }
      s.wavelets = analyze_lazy(*s.hierarchy, s.positions);
    }
    for (int l : candidates) {
      LevelBand b = make_band(s, l, options.detect.map, false);
      if (b.band.size() > 0) entries.push_back({l, std::move(b)});
    }
  }
  DetectOptions o = options.detect;
  if (!entries.empty()) o.p_false = bonferroni(options.detect.p_false, entries.size());
  for (const Entry& e : entries) {
    levels_.push_back(e.level);
    detectors_.emplace_back(e.band.band, o);
  }
  tests_ = entries.size();
}

Verdict StreamDetector::detect(std::string_view key) const {
  Verdict v;
  v.levels_tried = tests_;
  if (levels_.empty()) return v;
  KeyMap map(key);
  bool first = true;
  for (std::size_t i = 0; i < detectors_.size(); ++i) {
    DetectResult r = detectors_[i].detect(map);
    // Report the detected level with the largest z, or the largest z when none is detected.
    bool better = first || (r.detected && !v.result.detected) || (r.detected == v.result.detected && r.z > v.result.z);
    if (better) {
      v.result = r;
      v.level = levels_[i];
      first = false;
    }
  }
  v.detected = v.result.detected;
  return v;
}

}  // namespace wm
