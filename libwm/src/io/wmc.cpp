// The .wmc container; byte layout in docs/wmc-format.md, contract in wm/wmc.hpp.
#include "wm/wmc.hpp"

#include <sodium.h>

#include <cmath>
#include <cstring>
#include <set>

#include "wm/error.hpp"
#include "io/wmc_io.hpp"

namespace wm {

static_assert(sizeof(double) == 8, "IEEE-754 binary64 required");

namespace {

constexpr std::uint8_t kMagic[8] = {0x89, 'W', 'M', 'C', '\r', '\n', 0x1a, '\n'};
constexpr std::size_t kHeader = 16;    // magic, version, flags
constexpr std::size_t kSum = 16;       // BLAKE2b-128 per section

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

std::vector<std::uint8_t> encode_mesh(const Stream& s) {
  detail::ByteWriter w;
  w.array(s.positions);
  w.array(s.source.mesh.faces);
  w.array(s.source.welded_of_source);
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
    std::uint8_t flags = std::uint8_t((c.sign_unstable ? 1 : 0) | (c.axes_unstable ? 2 : 0) | (c.quartic_degenerate ? 4 : 0));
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
  if (h.num_vertices != nv) r.fail("hierarchy is for " + std::to_string(h.num_vertices) + " vertices, the mesh has " + std::to_string(nv));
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

std::vector<std::uint8_t> encode_wavelets(const Wavelets& wv) {
  detail::ByteWriter w;
  w.u64(wv.levels.size());
  for (const auto& l : wv.levels) w.array(l);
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
  if (p.component.size() != nv) r.fail("component map has " + std::to_string(p.component.size()) + " entries for " + std::to_string(nv) + " vertices");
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
  put_section(out, "MESH", encode_mesh(s));
  if (s.pose) put_section(out, "POSE", encode_pose(*s.pose));
  if (s.hierarchy) {
    put_section(out, "HIER", encode_hierarchy(*s.hierarchy));
    put_section(out, "COEF", encode_wavelets(s.wavelets));
  }
  if (s.mark) put_section(out, "MARK", encode_mark(*s.mark));
  put_section(out, "END ", {});
  return out;
}

Stream read_wmc(const std::vector<std::uint8_t>& b, const std::string& name) {
  if (!little_endian()) throw Error(name, "", "the .wmc reader needs a little-endian host");
  if (b.size() < 8 || std::memcmp(b.data(), kMagic, 8) != 0) throw InputError(name, "byte 0", "not a .wmc stream (wrong magic)");
  if (b.size() < kHeader) throw InputError(name, "byte 8", "truncated .wmc header");
  std::uint32_t version, flags;
  std::memcpy(&version, b.data() + 8, 4);
  std::memcpy(&flags, b.data() + 12, 4);
  if (version > kWmcVersion)
    throw InputError(name, "byte 8", "stream version " + std::to_string(version) + " is newer than this wm reads (" +
                                         std::to_string(kWmcVersion) + "); upgrade wm");
  if (version == 0) throw InputError(name, "byte 8", "invalid stream version 0");
  if (flags != 0) throw InputError(name, "byte 12", "unknown header flags");

  Stream s;
  bool have_src = false, have_mesh = false, ended = false;
  std::vector<double> positions;
  std::vector<std::uint32_t> faces, map;
  // POSE and HIER are decoded after MESH, whose vertex count they are checked against.
  std::optional<detail::ByteReader> pose_reader, hier_reader;
  bool have_coef = false;
  std::set<std::string> seen;
  std::size_t pos = kHeader;
  while (!ended) {
    if (b.size() - pos < 12) throw InputError(name, at_byte(pos), "truncated stream: section header missing (no END section)");
    char tag[5] = {0, 0, 0, 0, 0};
    std::memcpy(tag, b.data() + pos, 4);
    std::uint64_t len;
    std::memcpy(&len, b.data() + pos + 4, 8);
    std::string place = std::string("section ") + tag;
    if (len > b.size() - pos - 12 || b.size() - pos - 12 - len < kSum)
      throw InputError(name, at_byte(pos), "truncated stream: " + place + " claims " + std::to_string(len) + " bytes");
    std::uint8_t sum[kSum];
    checksum(b.data() + pos, 12 + len, sum);
    if (std::memcmp(sum, b.data() + pos + 12 + len, kSum) != 0)
      throw InputError(name, at_byte(pos), "checksum mismatch in " + place + " (corrupt stream)");
    const std::uint8_t* payload = b.data() + pos + 12;
    detail::ByteReader r(payload, len, name, place, pos + 12);
    std::string t(tag);
    if (!seen.insert(t).second) throw InputError(name, at_byte(pos), place + " appears twice");
    if (t == "SRC ") {
      Format f = format_from_name(r.str());
      if (!is_mesh_format(f)) r.fail("unknown source format");
      s.source.format = f;
      s.source.name = r.str();
      s.source.bytes = r.blob();
      std::uint64_t nres = r.u64();
      for (std::uint64_t i = 0; i < nres; ++i) {
        Resource res;
        res.uri = r.str();
        res.bytes = r.blob();
        s.source.resources.push_back(std::move(res));
      }
      have_src = true;
    } else if (t == "MESH") {
      positions = r.array<double>();
      faces = r.array<std::uint32_t>();
      map = r.array<std::uint32_t>();
      have_mesh = true;
    } else if (t == "POSE") {
      pose_reader.emplace(payload, len, name, place, pos + 12);
    } else if (t == "HIER") {
      hier_reader.emplace(payload, len, name, place, pos + 12);
    } else if (t == "COEF") {
      std::uint64_t nl = r.u64();
      if (nl > 64) r.fail("implausible level count " + std::to_string(nl));
      for (std::uint64_t i = 0; i < nl; ++i) s.wavelets.levels.push_back(r.array<double>());
      have_coef = true;
    } else if (t == "MARK") {
      MarkRecord m;
      m.level = r.pod<std::int32_t>();
      m.gamma = r.f64();
      m.n_theta = r.u32();
      m.n_phi = r.u32();
      m.pole_band_deg = r.f64();
      m.coefficients_marked = r.u64();
      if (!(m.gamma >= 0 && std::isfinite(m.gamma)) || m.n_theta == 0 || m.n_phi == 0 || !(m.pole_band_deg >= 0 && m.pole_band_deg < 90))
        r.fail("invalid marking parameters");
      s.mark = m;
    } else if (t == "END ") {
      ended = true;
    } else {
      throw InputError(name, at_byte(pos), "unknown " + place);
    }
    if (t != "POSE" && t != "HIER" && !r.done()) r.fail("unexpected bytes at the end of the section");
    pos += 12 + len + kSum;
  }
  if (pos != b.size()) throw InputError(name, at_byte(pos), "unexpected data after the END section");
  if (!have_src || !have_mesh) throw InputError(name, "", std::string("stream lacks its ") + (have_src ? "MESH" : "SRC") + " section");

  // Re-parse the source document: it gives the format-private layout the writers need, and it
  // must agree with the MESH section.
  std::vector<Resource> resources = std::move(s.source.resources);
  Document doc = read_document(std::move(s.source.bytes), s.source.name, ReadOptions{}, std::move(resources));
  if (doc.format != s.source.format || doc.mesh.faces != faces || doc.welded_of_source != map ||
      positions.size() != doc.mesh.positions.size())
    throw InputError(name, "section MESH", "mesh does not match the source document");
  s.source = std::move(doc);
  s.positions = std::move(positions);
  for (std::size_t i = 0; i < s.positions.size(); ++i)
    if (!std::isfinite(s.positions[i]))
      throw InputError(name, "section MESH", "vertex " + std::to_string(i / 3) + " has a non-finite coordinate");
  if (pose_reader) {
    s.pose = decode_pose(*pose_reader, s.source.mesh.num_vertices());
    if (!pose_reader->done()) pose_reader->fail("unexpected bytes at the end of the section");
  }
  if (bool(hier_reader) != have_coef) throw InputError(name, "", "HIER and COEF sections must come together");
  if (hier_reader) {
    s.hierarchy = decode_hierarchy(*hier_reader, s.source.mesh.num_vertices());
    if (!hier_reader->done()) hier_reader->fail("unexpected bytes at the end of the section");
    validate_hierarchy(*s.hierarchy, name);
    if (s.wavelets.levels.size() != s.hierarchy->levels.size())
      throw InputError(name, "section COEF", "coefficients for " + std::to_string(s.wavelets.levels.size()) +
                                                 " levels, hierarchy has " + std::to_string(s.hierarchy->levels.size()));
    for (std::size_t l = 0; l < s.wavelets.levels.size(); ++l) {
      if (s.wavelets.levels[l].size() != 3 * s.hierarchy->levels[l].num_odd())
        throw InputError(name, "section COEF", "level " + std::to_string(l) + " has the wrong number of coefficients");
      for (double x : s.wavelets.levels[l])
        if (!std::isfinite(x)) throw InputError(name, "section COEF", "level " + std::to_string(l) + " has a non-finite coefficient");
    }
  }
  if (s.mark && !s.hierarchy) throw InputError(name, "section MARK", "a marked stream needs its HIER and COEF sections");
  if (s.mark && (s.mark->level < 0 || s.mark->level >= s.hierarchy->depth()))
    throw InputError(name, "section MARK", "marked level " + std::to_string(s.mark->level) + " does not exist");
  return s;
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
