// The method on a whole stream; see wm/watermark.hpp for the decisions it implements.
#include "wm/watermark.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/parallel.hpp"
#include "wm/compare.hpp"
#include "wm/error.hpp"

namespace wm {

namespace {

constexpr std::size_t kMrmsSamples = 20000;  // area samples a direction for the MRMS budget
constexpr int kMrmsAttempts = 4;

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
  // The frames of symmetric components from the base mesh, which the mark never moves.
  if (s.pose) refine_by_base(*s.pose, s.positions, h.levels.front().faces);
  s.wavelets = analyze_lazy(h, s.positions);
  s.hierarchy = std::move(h);
  s.mark.reset();
}

std::vector<double> synthesize_positions(const Stream& s) {
  if (!s.hierarchy) throw InputError(s.source.name, "", "stream has no coefficients (analyze its hierarchy first)");
  std::vector<double> p = s.positions;
  synthesize_lazy(*s.hierarchy, s.wavelets, p, synthesis_level(s));
  return p;
}

int resolve_level(int level, int depth, const std::string& file) {
  int l = level < 0 ? depth + level : level;
  if (depth <= 0 || l < 0 || l >= depth)
    throw UsageError((file.empty() ? "" : file + ": ") + "level " + std::to_string(level) +
                     " is out of range: the mesh has levels 0 to " + std::to_string(depth - 1) + " (or -1 to -" +
                     std::to_string(depth) + ")");
  return l;
}

LevelBand make_band(const Stream& s, int level, const MapOptions& map, bool with_normals) {
  if (!s.hierarchy) throw InputError(s.source.name, "", "stream has no coefficients (analyze its hierarchy first)");
  const HierarchyLevel& L = s.hierarchy->levels.at(std::size_t(level));
  const std::vector<double>& W = s.wavelets.levels.at(std::size_t(level));
  const std::vector<double>& P = s.positions;
  const std::size_t n = L.num_odd();

  // Application points and their cells (docs/design.md §5).
  std::vector<double> points(3 * n);
  std::vector<std::uint32_t> cell(n);
  detail::parallel_for(n, [&](std::size_t i) {
    std::uint32_t p = L.parents[2 * i], q = L.parents[2 * i + 1];
    for (int k = 0; k < 3; ++k) points[3 * i + k] = 0.5 * (P[3 * p + k] + P[3 * q + k]);
    cell[i] = cell_of_point(&points[3 * i], map);
  });
  // Components with too few coefficients in the band are left out (docs/design.md §4).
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
      EdgeFace key{std::min(L.parents[2 * i], L.parents[2 * i + 1]), std::max(L.parents[2 * i], L.parents[2 * i + 1]),
                   0};
      double nrm[3] = {0, 0, 0};
      for (auto it = std::lower_bound(edges.begin(), edges.end(), key);
           it != edges.end() && it->a == key.a && it->b == key.b; ++it) {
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
  if (!s.hierarchy) throw InputError(s.source.name, "", "stream has no coefficients (analyze its hierarchy first)");
  const int J = s.hierarchy->depth();
  for (int l = 0; l < J; ++l) {
    LevelBand b = make_band(s, l, map, false);
    std::size_t in = 0;
    for (std::size_t j = 0; j < b.band.size(); ++j) in += cell_of_point(&b.band.points[3 * j], map) != kNoCell;
    if (in >= kDefaultLevelCoefficients) return l;
  }
  return J - 1;
}

namespace {

// The tests of the default detector on the bands of one frame (`vb`, the usable levels):
// per-level detectors (levels, each) and the combined one (combined), as `mode` says; returns
// the number of tests made.
std::size_t add_tests(const std::vector<LevelBand>& vb, LevelTest mode, const DetectOptions& o,
                      std::vector<int>& levels, std::vector<Detector>& each, std::vector<Detector>& combined) {
  const bool comb = vb.size() >= 2 && mode != LevelTest::each;
  const bool per_level = vb.size() == 1 || mode != LevelTest::combined;
  // The combined detector's features are f_i / (n_l·σ_l): its correlation is Σ_l z_l, and its
  // exact variance is over the cells that the levels share.
  std::vector<double> all_f;
  std::vector<std::uint32_t> all_c;
  for (const LevelBand& b : vb) {
    const std::vector<std::uint32_t> c = band_cells(b.band, o.map);
    const std::vector<double> f = features(b.band, o.feature, c);
    Detector d(f, c, o);
    if (comb && d.n() > 0 && d.sigma() > 0.0) {
      const double scale = 1.0 / (double(d.n()) * d.sigma());
      for (double fi : f) all_f.push_back(fi * scale);
      all_c.insert(all_c.end(), c.begin(), c.end());
    }
    if (per_level) {
      levels.push_back(b.level);
      each.push_back(std::move(d));
    }
  }
  if (comb) combined.emplace_back(all_f, all_c, o);
  return (per_level ? vb.size() : 0) + (comb ? 1 : 0);
}

// Tests the default detector makes on a stream, counted without building them.
std::size_t count_tests(std::size_t usable_levels, LevelTest mode) {
  if (usable_levels <= 1) return usable_levels;
  return mode == LevelTest::each ? usable_levels : mode == LevelTest::combined ? 1 : usable_levels + 1;
}

// The levels to mark, increasing and distinct.
std::vector<int> levels_to_mark(const Stream& s, const MarkOptions& options) {
  std::vector<int> out;
  if (options.levels.empty()) {
    out.push_back(options.level ? resolve_level(*options.level, s.hierarchy->depth(), s.source.name)
                                : default_level(s, options.embed.map));
    return out;
  }
  for (int l : options.levels) out.push_back(resolve_level(l, s.hierarchy->depth(), s.source.name));
  std::sort(out.begin(), out.end());
  if (std::adjacent_find(out.begin(), out.end()) != out.end())
    throw UsageError((s.source.name.empty() ? "" : s.source.name + ": ") + "the list of levels names a level twice");
  return out;
}

// γ_l of each level for the budget γ (LevelSplit).
std::vector<double> split_gamma(const std::vector<int>& levels, double gamma, LevelSplit split) {
  std::vector<double> w(levels.size(), 1.0);
  if (split == LevelSplit::coarse)
    for (std::size_t i = 0; i < levels.size(); ++i) w[i] = std::ldexp(1.0, levels.front() - levels[i]);
  double sum2 = 0.0;
  for (double x : w) sum2 += x * x;
  for (double& x : w) x = gamma * x / std::sqrt(sum2);
  return w;
}

// Marks `levels` at `gamma` (split): the bands, the modulation, the coefficients written back,
// the marked geometry synthesized and the record; the report without the read-back (z).
MarkReport modulate_levels(Stream& s, std::string_view key, const MarkOptions& options, const std::vector<int>& levels,
                           double gamma) {
  MarkReport rep;
  rep.levels = levels;
  rep.level = levels.front();
  rep.gamma = gamma;
  rep.gammas = split_gamma(levels, gamma, options.split);
  // 1. Each level: its band, the modulation, the coefficients written back.
  for (std::size_t k = 0; k < levels.size(); ++k) {
    LevelBand b = make_band(s, levels[k], options.embed.map, true);
    EmbedOptions eo = options.embed;
    eo.gamma = rep.gammas[k];
    const EmbedCounts c = embed(b.band, key, eo);
    rep.counts.marked += c.marked;
    rep.counts.skipped += c.skipped;
    rep.counts.along_normal += c.along_normal;
    rep.counts.clamped += c.clamped;
    rep.counts.no_normal += c.no_normal;
    if (k == 0) {
      rep.components_marked = b.components_used;
      rep.components_skipped = b.components_skipped;
      rep.components_outside = b.components_outside;
    }
    std::vector<double>& W = s.wavelets.levels[std::size_t(levels[k])];
    for (std::size_t j = 0; j < b.coefficient.size(); ++j)
      for (int i = 0; i < 3; ++i) W[3 * b.coefficient[j] + i] = b.band.w[3 * j + i];
  }
  // 2. The record (never the key), then the marked geometry: the stream's positions always hold
  //    its current geometry, synthesized from the marked level as every reader of the stream
  //    does (synthesis_level).
  MarkRecord m;
  m.level = rep.level;
  m.gamma = rep.gammas.front();
  m.n_theta = options.embed.map.n_theta;
  m.n_phi = options.embed.map.n_phi;
  m.pole_band_deg = options.embed.map.pole_band_deg;
  m.coefficients_marked = rep.counts.marked;
  s.mark = m;
  synthesize_lazy(*s.hierarchy, s.wavelets, s.positions, synthesis_level(s));
  return rep;
}

// The mark of the marked stream `s` read back as a detector reads an unattacked copy of the
// written file: the marked geometry in the source's pose, normalized again (the mark moves the
// pose a little: docs/embedding.md "Read-back"), analysed with the embedder's hierarchy (the one
// a detector recovers from the same connectivity), the default detector's tests over every
// frame variant; rep.z is the best z of those tests, rep.z_needed their threshold.
void read_back(Stream& s, std::string_view key, const MarkOptions& options, MarkReport& rep) {
  DetectStreamOptions dso;
  dso.detect.map = options.embed.map;
  Stream copy;
  copy.source.name = s.source.name;
  copy.positions = positions_in_source_pose(s);
  // The faces lent to the copy, not copied (the detector keeps what it needs), and given back.
  std::vector<std::uint32_t>& faces = s.source.mesh.faces;
  copy.source.mesh.faces.swap(faces);
  std::optional<StreamDetector> det;
  try {
    det.emplace(copy, *s.hierarchy, dso);
  } catch (...) {
    faces.swap(copy.source.mesh.faces);
    throw;
  }
  faces.swap(copy.source.mesh.faces);
  const Verdict v = det->detect(key);
  rep.z = v.has_combined && !(v.combined.z <= v.result.z) ? v.combined.z : v.result.z;
  rep.z_needed = z_threshold(bonferroni(dso.detect.p_false, std::max<std::size_t>(det->tests(), 1)));
}

// MRMS (percent of the diagonal) of the stream's geometry against `before` (the reference
// prepared once, in the source pose).
double mrms_of(const Stream& s, const DistanceReference& before) {
  return before.mrms_percent(Mesh{positions_in_source_pose(s), s.source.mesh.faces}, s.source.name);
}

// The state of the stream that marking changes (the coefficients of the marked levels, the
// positions), kept so that every attempt of the budget search starts from the unmarked stream.
struct Unmarked {
  std::vector<std::vector<double>> levels;
  std::vector<double> positions;
  std::optional<MarkRecord> mark;

  Unmarked(const Stream& s, const std::vector<int>& marked) : positions(s.positions), mark(s.mark) {
    for (int l : marked) levels.push_back(s.wavelets.levels[std::size_t(l)]);
  }
  void restore(Stream& s, const std::vector<int>& marked) const {
    for (std::size_t k = 0; k < marked.size(); ++k) s.wavelets.levels[std::size_t(marked[k])] = levels[k];
    s.positions = positions;
    s.mark = mark;
  }
};

// The distortion budget (MarkOptions::mrms_percent): displacement is linear in γ (but for
// clamped moduli), so γ is scaled by budget / MRMS, a little under, until it lands within 1 %
// below the budget; the largest γ tried within the budget is kept (every γ over it: the last
// scale-down, whatever it gives). Leaves `s` marked at the γ chosen; the report has its MRMS.
MarkReport mark_within_budget(Stream& s, std::string_view key, const MarkOptions& options,
                              const std::vector<int>& levels) {
  const double budget = *options.mrms_percent;
  CompareOptions co;
  co.samples = kMrmsSamples;
  const DistanceReference before(Mesh{positions_in_source_pose(s), s.source.mesh.faces}, co, s.source.name);
  const Unmarked unmarked(s, levels);
  double gamma = options.embed.gamma > 0.0 ? options.embed.gamma : EmbedOptions{}.gamma;
  std::optional<MarkReport> best;
  bool marked_best = false;  // whether `s` holds the mark of `best`
  for (int attempt = 0; attempt < kMrmsAttempts; ++attempt) {
    if (attempt > 0) unmarked.restore(s, levels);
    MarkReport rep = modulate_levels(s, key, options, levels, gamma);
    rep.mrms_percent = mrms_of(s, before);
    marked_best = rep.mrms_percent <= budget && (!best || gamma > best->gamma);
    if (marked_best) best = rep;
    if (!(rep.mrms_percent > 0.0)) break;  // nothing moves (no coefficient in the pole band)
    if (rep.mrms_percent <= budget && rep.mrms_percent >= 0.99 * budget) break;
    gamma *= 0.995 * budget / rep.mrms_percent;
  }
  if (marked_best) return *best;
  unmarked.restore(s, levels);
  if (best) {  // an earlier attempt: the same mark again
    modulate_levels(s, key, options, levels, best->gamma);
    return *best;
  }
  MarkReport rep = modulate_levels(s, key, options, levels, gamma);
  rep.mrms_percent = mrms_of(s, before);
  return rep;
}

}  // namespace

const char* to_string(LevelSplit split) { return split == LevelSplit::coarse ? "coarse" : "equal"; }

int synthesis_level(const Stream& s) { return s.mark ? s.mark->level : 0; }

MarkReport mark_stream(Stream& s, std::string_view key, const MarkOptions& options) {
  validate(options.embed);
  if (options.mrms_percent && !(*options.mrms_percent > 0.0 && std::isfinite(*options.mrms_percent)))
    throw UsageError("mrms: the distortion budget must be a positive percentage");
  if (!s.hierarchy) throw InputError(s.source.name, "", "stream has no coefficients (analyze its hierarchy first)");
  // γ and the map cells are defined in the normalized frame (docs/design.md §4, §8): a mark made in
  // the file's own coordinates would not be found by a normalizing detector.
  if (!s.pose)
    throw InputError(s.source.name, "", "stream is not normalized (normalize the mesh before analyzing its hierarchy)");
  const std::vector<int> levels = levels_to_mark(s, options);
  MarkReport rep = options.mrms_percent ? mark_within_budget(s, key, options, levels)
                                        : modulate_levels(s, key, options, levels, options.embed.gamma);
  read_back(s, key, options, rep);
  return rep;
}

Stream StreamDetector::start(const Stream& input, const DetectStreamOptions& options) {
  validate(options.detect);
  Stream s;
  s.source = input.source;
  s.positions = input.positions;
  if (options.normalize) {
    s.pose = compute_pose(current_mesh(s), {}, s.source.name);
    s.positions = apply_pose(*s.pose, s.positions);
  }
  return s;
}

// ---- a hierarchy known in advance (reference detection, docs/reference.md) ----
StreamDetector::StreamDetector(const Stream& input, const Hierarchy& hierarchy, const DetectStreamOptions& options) {
  Stream s = start(input, options);
  if (std::size_t(hierarchy.num_vertices) != s.positions.size() / 3)
    throw std::invalid_argument("StreamDetector: the hierarchy is not the stream's (vertex counts differ)");
  require_levels(hierarchy, 1, s.source.name);
  if (s.pose) refine_by_base(*s.pose, s.positions, hierarchy.levels.front().faces);
  s.wavelets = analyze_lazy(hierarchy, s.positions);
  s.hierarchy = hierarchy;
  prepare(s, options);
}
// ---- end of the known-hierarchy form ----

StreamDetector::StreamDetector(const Stream& input, const DetectStreamOptions& options) {
  Stream s = start(input, options);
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
    if (s.pose) refine_by_base(*s.pose, s.positions, strict.levels.front().faces);
    s.wavelets = analyze_lazy(strict, s.positions);
    s.hierarchy = std::move(strict);
  } else {
    ao.relaxed = true;
    analyze_stream(s, ao);
  }
  prepare(s, options);
}

void StreamDetector::prepare(Stream& s, const DetectStreamOptions& options) {
  depth_ = s.hierarchy->depth();
  std::vector<int> candidates;
  if (options.level) {
    candidates.push_back(resolve_level(*options.level, depth_, s.source.name));
  } else {
    for (int l = 0; l < depth_; ++l) candidates.push_back(l);
  }
  // Frames the normalization cannot tell apart (a symmetric shape: docs/design.md §4,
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
  std::vector<std::vector<LevelBand>> bands(variants);  // bands[v]: the usable levels of variant v
  const std::vector<double> base_positions = s.positions;
  for (std::size_t v = 0; v < variants; ++v) {
    if (v > 0) {
      s.positions = base_positions;
      for (std::size_t i = 0; i < s.pose->component.size(); ++i) {
        std::uint32_t c = s.pose->component[i];
        if (c == kNoComponent || v >= frames[c].size()) continue;
        const auto& P = frames[c][v];
        double y[3];
        for (int r = 0; r < 3; ++r)
          y[r] = P[3 * r] * base_positions[3 * i] + P[3 * r + 1] * base_positions[3 * i + 1] +
                 P[3 * r + 2] * base_positions[3 * i + 2];
        for (int r = 0; r < 3; ++r) s.positions[3 * i + r] = y[r];
      }
      s.wavelets = analyze_lazy(*s.hierarchy, s.positions);
    }
    for (int l : candidates) {
      LevelBand b = make_band(s, l, options.detect.map, false);
      if (b.band.size() > 0) bands[v].push_back(std::move(b));
    }
  }
  build_tests(bands, options);
}

const char* to_string(LevelTest mode) {
  return mode == LevelTest::each ? "each" : mode == LevelTest::combined ? "combined" : "both";
}

void StreamDetector::build_tests(const std::vector<std::vector<LevelBand>>& bands, const DetectStreamOptions& options) {
  tests_ = 0;
  for (const auto& vb : bands) tests_ += count_tests(vb.size(), options.levels);
  DetectOptions o = options.detect;
  if (tests_ > 0) o.p_false = bonferroni(options.detect.p_false, tests_);
  for (const auto& vb : bands) add_tests(vb, options.levels, o, levels_, detectors_, combined_);
}

Verdict StreamDetector::detect(std::string_view key) const {
  Verdict v;
  v.levels_tried = tests_;
  if (tests_ == 0) return v;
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
  for (std::size_t i = 0; i < combined_.size(); ++i) {
    DetectResult r = combined_[i].detect(map);
    if (i == 0 || r.z > v.combined.z) v.combined = r;
  }
  v.has_combined = !combined_.empty();
  if (detectors_.empty()) v.result = v.combined;  // LevelTest::combined: the one test is the result
  v.detected = v.result.detected || (v.has_combined && v.combined.detected);
  return v;
}

}  // namespace wm
