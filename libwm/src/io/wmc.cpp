// The .wmc container; byte layout in docs/wmc-format.md, contract in wm/wmc.hpp.
#include "wm/wmc.hpp"

#include <sodium.h>

#include <cmath>
#include <cstring>
#include <optional>
#include <set>

#include "wm/error.hpp"
#include "io/wmc_io.hpp"
#include "wm/normalize.hpp"
#include "wm/wavelet.hpp"

namespace wm {

static_assert(sizeof(double) == 8, "IEEE-754 binary64 required");

namespace {

constexpr std::uint8_t kMagic[8] = {0x89, 'W', 'M', 'C', '\r', '\n', 0x1a, '\n'};
constexpr std::size_t kHeader = 16;  // magic, version, flags
constexpr std::size_t kSum = 16;     // BLAKE2b-128 per section

bool little_endian() {
  const std::uint16_t one = 1;
  std::uint8_t b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

void checksum(const std::uint8_t* data, std::size_t n, std::uint8_t out[kSum]) {
  static const int ready = sodium_init();  // thread-safe one-time init (returns 1 if already done)
  (void)ready;
  crypto_generichash(out, kSum, data, n, nullptr, 0);
}

void put_section(std::vector<std::uint8_t>& out, const char tag[4], const std::vector<std::uint8_t>& payload) {
  std::size_t start = out.size();
  out.insert(out.end(), tag, tag + 4);
  std::uint64_t n = payload.size();
  std::uint8_t len[8];
  std::memcpy(len, &n, 8);
  out.insert(out.end(), len, len + 8);
  out.insert(out.end(), payload.begin(), payload.end());
  std::uint8_t sum[kSum];
  checksum(out.data() + start, out.size() - start, sum);
  out.insert(out.end(), sum, sum + kSum);
}

std::vector<std::uint8_t> encode_source(const Document& d) {
  detail::ByteWriter w;
  w.str(format_name(d.format));
  w.str(d.name);
  w.blob(d.bytes.data(), d.bytes.size());
  w.u64(d.resources.size());
  for (const Resource& r : d.resources) {
    w.str(r.uri);
    w.blob(r.bytes.data(), r.bytes.size());
  }
  return std::move(w.bytes);
}

// MESH (version 2): how the positions come back, then the positions only when they cannot be
// recomputed. Faces and the welded map are the re-parsed source's, never stored.
constexpr std::uint8_t kPositionsOfSource = 0;     // the source document's welded positions
constexpr std::uint8_t kPositionsPosed = 1;        // the POSE applied to those
constexpr std::uint8_t kPositionsStored = 2;       // stored
constexpr std::uint8_t kPositionsSynthesized = 3;  // synthesized from a level (u32) over the reference

// COEF (version 2), per level: the reference's lazy analysis, or stored.
constexpr std::uint8_t kLevelAnalysed = 0;
constexpr std::uint8_t kLevelStored = 1;

// The reference geometry a version-2 stream recomputes from: the source's positions, posed when
// the stream has a POSE.
std::vector<double> reference_positions(const Stream& s) {
  return s.pose ? apply_pose(*s.pose, s.source.mesh.positions) : s.source.mesh.positions;
}

std::vector<double> synthesized_from(const Stream& s, std::vector<double> positions, int level) {
  synthesize_lazy(*s.hierarchy, s.wavelets, positions, level);
  return positions;
}

// Every kind other than "stored" is written only when the reader's recomputation gives back
// exactly these values (the writer recomputes and compares bit for bit).
std::vector<std::uint8_t> encode_mesh(const Stream& s, const std::vector<double>& reference) {
  detail::ByteWriter w;
  if (s.positions == s.source.mesh.positions) {
    w.u8(kPositionsOfSource);
  } else if (s.pose && s.positions == reference) {
    w.u8(kPositionsPosed);
  } else {
    // A marked stream: its geometry synthesized from the marked level (the embedder's order).
    const int from = s.mark && s.hierarchy ? s.mark->level : -1;
    if (from >= 0 && synthesized_from(s, reference, from) == s.positions) {
      w.u8(kPositionsSynthesized);
      w.u32(std::uint32_t(from));
    } else {
      w.u8(kPositionsStored);
      w.array(s.positions);
    }
  }
  return std::move(w.bytes);
}

std::vector<std::uint8_t> encode_pose(const Pose& p) {
  detail::ByteWriter w;
  w.array(p.component);
  w.u64(p.components.size());
  for (const ComponentPose& c : p.components) {
    for (double x : c.centre) w.f64(x);
    for (double x : c.rotation) w.f64(x);
    w.f64(c.scale);
    w.f64(c.area);
    for (double x : c.eigenvalues) w.f64(x);
    for (double x : c.skewness) w.f64(x);
    for (double x : c.kurtosis) w.f64(x);
    w.u32(c.vertices);
    w.u32(c.faces);
    // Flags: bit 0 sign unstable, 1 axes unstable, 2 quartic degenerate, 3-5 axis k's sign free.
    // Groups: bits 0-1 axis k+1 in axis k's eigenvalue cluster, bits 2-3 interchangeable with it.
    std::uint8_t flags =
        std::uint8_t((c.sign_unstable ? 1 : 0) | (c.axes_unstable ? 2 : 0) | (c.quartic_degenerate ? 4 : 0));
    std::uint8_t groups = 0;
    for (int k = 0; k < 3; ++k)
      if (c.sign_free[std::size_t(k)]) flags = std::uint8_t(flags | (8 << k));
    for (int k = 0; k < 2; ++k) {
      if (c.cluster[std::size_t(k + 1)] == c.cluster[std::size_t(k)]) groups = std::uint8_t(groups | (1 << k));
      if (c.tie[std::size_t(k + 1)] == c.tie[std::size_t(k)]) groups = std::uint8_t(groups | (4 << k));
    }
    w.u8(flags);
    w.u8(groups);
  }
  return std::move(w.bytes);
}

std::vector<std::uint8_t> encode_hierarchy(const Hierarchy& h) {
  detail::ByteWriter w;
  w.u32(h.num_vertices);
  w.u64(h.levels.size());
  for (const HierarchyLevel& l : h.levels) {
    w.array(l.odd);
    w.array(l.parents);
    w.array(l.faces);
  }
  w.u64(h.reports.size());
  for (const LevelReport& r : h.reports) {
    w.u32(r.faces);
    w.u32(r.covered_faces);
    w.u64(r.components.size());
    for (const ComponentReport& c : r.components) {
      w.u32(c.component);
      w.u32(c.faces);
      w.u32(c.covered_faces);
      w.u32(c.candidates);
      w.u32(c.chosen);
      w.array(c.energies);
      w.u8(c.kept ? 1 : 0);
      w.str(c.note);
    }
  }
  w.str(h.stop_reason);
  w.u8(h.failed ? 1 : 0);
  return std::move(w.bytes);
}

Hierarchy decode_hierarchy(detail::ByteReader& r, std::size_t nv) {
  Hierarchy h;
  h.num_vertices = r.u32();
  if (h.num_vertices != nv)
    r.fail("hierarchy is for " + std::to_string(h.num_vertices) + " vertices, the mesh has " + std::to_string(nv));
  std::uint64_t levels = r.u64();
  if (levels > 64) r.fail("implausible level count " + std::to_string(levels));
  for (std::uint64_t i = 0; i < levels; ++i) {
    HierarchyLevel l;
    l.odd = r.array<std::uint32_t>();
    l.parents = r.array<std::uint32_t>();
    l.faces = r.array<std::uint32_t>();
    h.levels.push_back(std::move(l));
  }
  std::uint64_t reports = r.u64();
  if (reports > levels) r.fail("more level reports than levels");
  for (std::uint64_t i = 0; i < reports; ++i) {
    LevelReport rep;
    rep.faces = r.u32();
    rep.covered_faces = r.u32();
    std::uint64_t nc = r.u64();
    for (std::uint64_t k = 0; k < nc; ++k) {
      ComponentReport c;
      c.component = r.u32();
      c.faces = r.u32();
      c.covered_faces = r.u32();
      c.candidates = r.u32();
      c.chosen = r.u32();
      c.energies = r.array<double>();
      c.kept = r.u8() != 0;
      c.note = r.str();
      rep.components.push_back(std::move(c));
    }
    h.reports.push_back(std::move(rep));
  }
  h.stop_reason = r.str();
  h.failed = r.u8() != 0;
  return h;
}

std::vector<std::uint8_t> encode_wavelets(const Stream& s, const std::vector<double>& reference) {
  detail::ByteWriter w;
  const Wavelets& wv = s.wavelets;
  w.u64(wv.levels.size());
  const Wavelets analysed = analyze_lazy(*s.hierarchy, reference);
  for (std::size_t l = 0; l < wv.levels.size(); ++l) {
    const bool same = l < analysed.levels.size() && analysed.levels[l] == wv.levels[l];
    w.u8(same ? kLevelAnalysed : kLevelStored);
    if (!same) w.array(wv.levels[l]);
  }
  return std::move(w.bytes);
}

std::vector<std::uint8_t> encode_mark(const MarkRecord& m) {
  detail::ByteWriter w;
  w.pod(m.level);
  w.f64(m.gamma);
  w.u32(m.n_theta);
  w.u32(m.n_phi);
  w.f64(m.pole_band_deg);
  w.u64(m.coefficients_marked);
  return std::move(w.bytes);
}

Pose decode_pose(detail::ByteReader& r, std::size_t nv) {
  Pose p;
  p.component = r.array<std::uint32_t>();
  if (p.component.size() != nv)
    r.fail("component map has " + std::to_string(p.component.size()) + " entries for " + std::to_string(nv) +
           " vertices");
  std::uint64_t n = r.u64();
  const std::uint64_t record = 8 * (3 + 9 + 1 + 1 + 3 + 3 + 3) + 4 + 4 + 1 + 1;
  if (n > (1ull << 40) / record) r.fail("component count is implausible");
  for (std::uint64_t i = 0; i < n; ++i) {
    ComponentPose c;
    for (double& x : c.centre) x = r.f64();
    for (double& x : c.rotation) x = r.f64();
    c.scale = r.f64();
    c.area = r.f64();
    for (double& x : c.eigenvalues) x = r.f64();
    for (double& x : c.skewness) x = r.f64();
    for (double& x : c.kurtosis) x = r.f64();
    c.vertices = r.u32();
    c.faces = r.u32();
    std::uint8_t flags = r.u8(), groups = r.u8();
    if ((flags & 0xC0) || (groups & 0xF0) || (groups & 4 && !(groups & 1)) || (groups & 8 && !(groups & 2)))
      r.fail("component " + std::to_string(i) + " has invalid flags");
    c.sign_unstable = flags & 1;
    c.axes_unstable = flags & 2;
    c.quartic_degenerate = flags & 4;
    for (int k = 0; k < 3; ++k) c.sign_free[std::size_t(k)] = flags & (8 << k);
    for (int k = 0; k < 2; ++k) {
      c.cluster[std::size_t(k + 1)] = groups & (1 << k) ? c.cluster[std::size_t(k)] : std::uint8_t(k + 1);
      c.tie[std::size_t(k + 1)] = groups & (4 << k) ? c.tie[std::size_t(k)] : std::uint8_t(k + 1);
    }
    if (!(c.scale > 0)) r.fail("component " + std::to_string(i) + " has a non-positive scale");
    p.components.push_back(c);
  }
  for (std::uint32_t c : p.component)
    if (c != kNoComponent && c >= p.components.size()) r.fail("component index " + std::to_string(c) + " out of range");
  return p;
}

}  // namespace

std::vector<std::uint8_t> write_wmc(const Stream& s) {
  if (!little_endian()) throw Error("", "", "the .wmc writer needs a little-endian host");
  std::vector<std::uint8_t> out(kMagic, kMagic + 8);
  detail::ByteWriter h;
  h.u32(kWmcVersion);
  h.u32(0);
  out.insert(out.end(), h.bytes.begin(), h.bytes.end());
  put_section(out, "SRC ", encode_source(s.source));
  const std::vector<double> reference = reference_positions(s);
  put_section(out, "MESH", encode_mesh(s, reference));
  if (s.pose) put_section(out, "POSE", encode_pose(*s.pose));
  if (s.hierarchy) {
    put_section(out, "HIER", encode_hierarchy(*s.hierarchy));
    put_section(out, "COEF", encode_wavelets(s, reference));
  }
  if (s.mark) put_section(out, "MARK", encode_mark(*s.mark));
  put_section(out, "END ", {});
  return out;
}

namespace {

// What the walk over the sections found; decoded after it, in dependency order (the source
// document first: MESH, POSE and HIER are checked against its vertex count).
struct Sections {
  std::uint32_t version = 0;
  Stream s;
  bool have_src = false, ended = false;
  std::optional<detail::ByteReader> mesh, pose, hier, coef;
};

std::uint32_t read_header(const std::vector<std::uint8_t>& b, const std::string& name) {
  if (!little_endian()) throw Error(name, "", "the .wmc reader needs a little-endian host");
  if (b.size() < 8 || std::memcmp(b.data(), kMagic, 8) != 0)
    throw InputError(name, "byte 0", "not a .wmc stream (wrong magic)");
  if (b.size() < kHeader) throw InputError(name, "byte 8", "truncated .wmc header");
  std::uint32_t version, flags;
  std::memcpy(&version, b.data() + 8, 4);
  std::memcpy(&flags, b.data() + 12, 4);
  if (version > kWmcVersion)
    throw InputError(name, "byte 8",
                     "stream version " + std::to_string(version) + " is newer than this wm reads (" +
                         std::to_string(kWmcVersion) + "); upgrade wm");
  if (version == 0) throw InputError(name, "byte 8", "invalid stream version 0");
  if (flags != 0) throw InputError(name, "byte 12", "unknown header flags");
  return version;
}

void decode_source(detail::ByteReader& r, Document& src) {
  Format f = format_from_name(r.str());
  if (!is_mesh_format(f)) r.fail("unknown source format");
  src.format = f;
  src.name = r.str();
  src.bytes = r.blob();
  // A braced list is evaluated left to right: the URI, then the bytes.
  for (std::uint64_t i = 0, n = r.u64(); i < n; ++i) src.resources.push_back(Resource{r.str(), r.blob()});
}

MarkRecord decode_mark(detail::ByteReader& r) {
  MarkRecord m;
  m.level = r.pod<std::int32_t>();
  m.gamma = r.f64();
  m.n_theta = r.u32();
  m.n_phi = r.u32();
  m.pole_band_deg = r.f64();
  m.coefficients_marked = r.u64();
  if (!(m.gamma >= 0 && std::isfinite(m.gamma)) || m.n_theta == 0 || m.n_phi == 0 ||
      !(m.pole_band_deg >= 0 && m.pole_band_deg < 90))
    r.fail("invalid marking parameters");
  return m;
}

// One section at `pos`: its length and checksum checked, its payload decoded or kept for later.
// Returns the offset of the next section.
std::size_t read_section(const std::vector<std::uint8_t>& b, std::size_t pos, const std::string& name,
                         std::set<std::string>& seen, Sections& out) {
  if (b.size() - pos < 12)
    throw InputError(name, at_byte(pos), "truncated stream: section header missing (no END section)");
  char tag[5] = {0, 0, 0, 0, 0};
  std::memcpy(tag, b.data() + pos, 4);
  std::uint64_t len;
  std::memcpy(&len, b.data() + pos + 4, 8);
  const std::string place = std::string("section ") + tag;
  if (len > b.size() - pos - 12 || b.size() - pos - 12 - len < kSum)
    throw InputError(name, at_byte(pos), "truncated stream: " + place + " claims " + std::to_string(len) + " bytes");
  std::uint8_t sum[kSum];
  checksum(b.data() + pos, 12 + len, sum);
  if (std::memcmp(sum, b.data() + pos + 12 + len, kSum) != 0)
    throw InputError(name, at_byte(pos), "checksum mismatch in " + place + " (corrupt stream)");
  const std::uint8_t* payload = b.data() + pos + 12;
  detail::ByteReader r(payload, len, name, place, pos + 12);
  const std::string t(tag);
  if (!seen.insert(t).second) throw InputError(name, at_byte(pos), place + " appears twice");
  auto later = [&](std::optional<detail::ByteReader>& slot) { slot.emplace(payload, len, name, place, pos + 12); };
  if (t == "SRC ") {
    decode_source(r, out.s.source);
    out.have_src = true;
  } else if (t == "MESH") {
    later(out.mesh);
  } else if (t == "POSE") {
    later(out.pose);
  } else if (t == "HIER") {
    later(out.hier);
  } else if (t == "COEF") {
    later(out.coef);
  } else if (t == "MARK") {
    out.s.mark = decode_mark(r);
  } else if (t == "END ") {
    out.ended = true;
  } else {
    throw InputError(name, at_byte(pos), "unknown " + place);
  }
  if ((t == "SRC " || t == "MARK" || t == "END ") && !r.done()) r.fail("unexpected bytes at the end of the section");
  return pos + 12 + len + kSum;
}

void section_done(detail::ByteReader& r) {
  if (!r.done()) r.fail("unexpected bytes at the end of the section");
}

// The source document parsed again: it gives the format-private layout the writers need.
void reparse_source(Stream& s) {
  std::vector<Resource> resources = std::move(s.source.resources);
  s.source = read_document(std::move(s.source.bytes), s.source.name, ReadOptions{}, std::move(resources));
}

// MESH: version 1 stores positions, faces and map (which must agree with the source); version 2
// says how the positions come back (docs/wmc-format.md). After COEF: a synthesized kind needs it.
void decode_mesh(detail::ByteReader& r, std::uint32_t version, Stream& s, const std::vector<double>& reference,
                 const std::string& name) {
  const Document& doc = s.source;
  if (version == 1) {
    s.positions = r.array<double>();
    const std::vector<std::uint32_t> faces = r.array<std::uint32_t>(), map = r.array<std::uint32_t>();
    if (doc.mesh.faces != faces || doc.welded_of_source != map || s.positions.size() != doc.mesh.positions.size())
      throw InputError(name, "section MESH", "mesh does not match the source document");
  } else {
    const std::uint8_t kind = r.u8();
    if (kind == kPositionsOfSource) {
      s.positions = doc.mesh.positions;
    } else if (kind == kPositionsPosed) {
      if (!s.pose) r.fail("posed positions without a POSE section");
      s.positions = reference;
    } else if (kind == kPositionsSynthesized) {
      const std::uint32_t from = r.u32();
      if (!s.hierarchy || from >= std::uint32_t(s.hierarchy->depth()))
        r.fail("synthesized from a level that does not exist");
      s.positions = synthesized_from(s, reference, int(from));
    } else if (kind == kPositionsStored) {
      s.positions = r.array<double>();
      if (s.positions.size() != doc.mesh.positions.size())
        throw InputError(name, "section MESH", "mesh does not match the source document");
    } else {
      r.fail("unknown positions kind " + std::to_string(kind));
    }
  }
  section_done(r);
  for (std::size_t i = 0; i < s.positions.size(); ++i)
    if (!std::isfinite(s.positions[i]))
      throw InputError(name, "section MESH", "vertex " + std::to_string(i / 3) + " has a non-finite coordinate");
}

// COEF after HIER: every level stored (version 1), or per level stored or analysed again from
// the reference geometry (version 2).
void decode_coefficients(detail::ByteReader& r, std::uint32_t version, Stream& s, const std::vector<double>& reference,
                         const std::string& name) {
  const std::uint64_t nl = r.u64();
  if (nl > 64) r.fail("implausible level count " + std::to_string(nl));
  if (nl != s.hierarchy->levels.size())
    throw InputError(name, "section COEF",
                     "coefficients for " + std::to_string(nl) + " levels, hierarchy has " +
                         std::to_string(s.hierarchy->levels.size()));
  std::optional<Wavelets> analysed;
  for (std::uint64_t l = 0; l < nl; ++l) {
    const std::uint8_t kind = version == 1 ? kLevelStored : r.u8();
    if (kind == kLevelStored) {
      s.wavelets.levels.push_back(r.array<double>());
      continue;
    }
    if (kind != kLevelAnalysed) r.fail("unknown coefficients kind " + std::to_string(kind));
    if (!analysed) analysed = analyze_lazy(*s.hierarchy, reference);
    s.wavelets.levels.push_back(analysed->levels[l]);
  }
  section_done(r);
  for (std::size_t l = 0; l < s.wavelets.levels.size(); ++l) {
    if (s.wavelets.levels[l].size() != 3 * s.hierarchy->levels[l].num_odd())
      throw InputError(name, "section COEF", "level " + std::to_string(l) + " has the wrong number of coefficients");
    for (double x : s.wavelets.levels[l])
      if (!std::isfinite(x))
        throw InputError(name, "section COEF", "level " + std::to_string(l) + " has a non-finite coefficient");
  }
}

}  // namespace

Stream read_wmc(const std::vector<std::uint8_t>& b, const std::string& name) {
  // 1. Header and sections, each checked against its checksum.
  Sections in;
  in.version = read_header(b, name);
  std::set<std::string> seen;
  std::size_t pos = kHeader;
  while (!in.ended) pos = read_section(b, pos, name, seen, in);
  if (pos != b.size()) throw InputError(name, at_byte(pos), "unexpected data after the END section");
  if (!in.have_src || !in.mesh)
    throw InputError(name, "", std::string("stream lacks its ") + (in.have_src ? "MESH" : "SRC") + " section");
  // 2. The source, then what depends on it: the pose, the hierarchy, the coefficients, the positions.
  Stream& s = in.s;
  reparse_source(s);
  const std::size_t nv = s.source.mesh.num_vertices();
  if (in.pose) {
    s.pose = decode_pose(*in.pose, nv);
    section_done(*in.pose);
  }
  if (bool(in.hier) != bool(in.coef)) throw InputError(name, "", "HIER and COEF sections must come together");
  const std::vector<double> reference = in.version == 1 ? std::vector<double>{} : reference_positions(s);
  if (in.hier) {
    s.hierarchy = decode_hierarchy(*in.hier, nv);
    section_done(*in.hier);
    validate_hierarchy(*s.hierarchy, name);
    decode_coefficients(*in.coef, in.version, s, reference, name);
  }
  decode_mesh(*in.mesh, in.version, s, reference, name);
  // 3. The mark needs its level.
  if (s.mark && !s.hierarchy)
    throw InputError(name, "section MARK", "a marked stream needs its HIER and COEF sections");
  if (s.mark && (s.mark->level < 0 || s.mark->level >= s.hierarchy->depth()))
    throw InputError(name, "section MARK", "marked level " + std::to_string(s.mark->level) + " does not exist");
  return std::move(s);
}

std::vector<double> positions_in_source_pose(const Stream& s) {
  if (!s.pose) return s.positions;
  std::vector<double> x = apply_inverse_pose(*s.pose, s.positions);
  // Undoing the pose costs a few ulps. Where the result differs from the coordinate stored in
  // the file by no more than that (2^-43 of the component's size, far below any mark), the
  // stored coordinate is returned, so that untouched vertices are written back bit for bit.
  const std::vector<double>& stored = s.source.mesh.positions;
  for (std::size_t v = 0; v < s.pose->component.size(); ++v) {
    std::uint32_t c = s.pose->component[v];
    if (c == kNoComponent) continue;
    const double tol = 0x1p-43 / s.pose->components[c].scale;
    for (int k = 0; k < 3; ++k)
      if (std::abs(x[3 * v + k] - stored[3 * v + k]) <= tol) x[3 * v + k] = stored[3 * v + k];
  }
  return x;
}

}  // namespace wm
