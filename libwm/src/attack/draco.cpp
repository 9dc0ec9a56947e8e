// The draco attack of wm/attack.hpp: the welded mesh encoded with the Draco library (positions
// quantized to B bits, edgebreaker at compression level 7 like draco_encoder's default:
// speed 3) and decoded again. A lossless integer attribute carries each point's input vertex
// through the codec, so the decoded faces (reordered, corners possibly rotated) are mapped back
// to the input's source vertices and origin faces (attack/simplify.cpp), and every other datum
// of the file is kept; only the positions change, to the decoded (quantized) ones.
#include <cmath>
#include <cstring>
#include <memory>

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>

#include "wm/attack.hpp"
#include "wm/topology.hpp"
#include "wm/error.hpp"
#include "attack/topology_parts.hpp"

namespace wm::detail {

Rewrite draco_rewrite(const Document& doc, const std::vector<double>& positions, const DracoOptions& o,
                      AttackReport& rep) {
  const Mesh& m = doc.mesh;
  const std::size_t nv = m.num_vertices(), nf = m.num_faces();
  draco::Mesh dm;
  dm.set_num_points(static_cast<std::uint32_t>(nv));
  draco::GeometryAttribute pa;
  pa.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, 12, 0);
  const int pos = dm.AddAttribute(pa, true, static_cast<std::uint32_t>(nv));
  draco::GeometryAttribute ia;
  ia.Init(draco::GeometryAttribute::GENERIC, nullptr, 1, draco::DT_UINT32, false, 4, 0);
  const int idx = dm.AddAttribute(ia, true, static_cast<std::uint32_t>(nv));
  for (std::size_t v = 0; v < nv; ++v) {
    float p[3];
    for (std::size_t k = 0; k < 3; ++k) {
      p[k] = static_cast<float>(positions[3 * v + k]);
      if (!std::isfinite(p[k]))
        throw OutputError(doc.name, "vertex " + std::to_string(v), "not finite as a 32-bit float");
    }
    const std::uint32_t id = static_cast<std::uint32_t>(v);
    dm.attribute(pos)->SetAttributeValue(draco::AttributeValueIndex(static_cast<std::uint32_t>(v)), p);
    dm.attribute(idx)->SetAttributeValue(draco::AttributeValueIndex(static_cast<std::uint32_t>(v)), &id);
  }
  for (std::size_t f = 0; f < nf; ++f) {
    draco::Mesh::Face face;
    for (int c = 0; c < 3; ++c) face[c] = draco::PointIndex(m.faces[3 * f + std::size_t(c)]);
    dm.AddFace(face);
  }
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, o.position_bits);
  enc.SetSpeedOptions(3, 3);
  draco::EncoderBuffer buffer;
  const draco::Status st = enc.EncodeMeshToBuffer(dm, &buffer);
  if (!st.ok()) throw OutputError(doc.name, "", std::string("Draco encoding failed: ") + st.error_msg());
  draco::DecoderBuffer in;
  in.Init(buffer.data(), buffer.size());
  draco::Decoder dec;
  auto result = dec.DecodeMeshFromBuffer(&in);
  if (!result.ok())
    throw OutputError(doc.name, "", std::string("Draco decoding failed: ") + result.status().error_msg());
  std::unique_ptr<draco::Mesh> out = std::move(result).value();
  const draco::PointAttribute* dp = out->GetNamedAttribute(draco::GeometryAttribute::POSITION);
  const draco::PointAttribute* di = out->GetNamedAttribute(draco::GeometryAttribute::GENERIC);
  if (!dp || !di) throw OutputError(doc.name, "", "internal: Draco lost an attribute");

  std::vector<double> fresh = positions;  // vertices no face uses keep theirs (they are dropped anyway)
  std::vector<std::uint32_t> of_point(out->num_points());
  for (draco::PointIndex p(0); p < out->num_points(); ++p) {
    std::uint32_t id = 0;
    float xyz[3];
    di->GetMappedValue(p, &id);
    dp->GetMappedValue(p, xyz);
    if (id >= nv) throw OutputError(doc.name, "", "internal: Draco returned an unknown point");
    of_point[p.value()] = id;
    for (std::size_t k = 0; k < 3; ++k) fresh[3 * std::size_t(id) + k] = double(xyz[k]);
  }
  std::vector<std::uint32_t> faces;
  faces.reserve(3 * out->num_faces());
  std::size_t collapsed = 0;
  auto same = [&](std::uint32_t a, std::uint32_t b) {
    return fresh[3 * std::size_t(a)] == fresh[3 * std::size_t(b)] &&
           fresh[3 * std::size_t(a) + 1] == fresh[3 * std::size_t(b) + 1] &&
           fresh[3 * std::size_t(a) + 2] == fresh[3 * std::size_t(b) + 2];
  };
  for (draco::FaceIndex f(0); f < out->num_faces(); ++f) {
    const draco::Mesh::Face& face = out->face(f);
    const std::uint32_t a = of_point[face[0].value()], b = of_point[face[1].value()], c = of_point[face[2].value()];
    // Quantization can put two corners on one grid point: such a face has no area and goes
    // (the STL and glTF readers would drop or refuse it).
    if (same(a, b) || same(b, c) || same(a, c)) {
      ++collapsed;
      continue;
    }
    faces.insert(faces.end(), {a, b, c});
  }
  rep.integers = {{"position_bits", std::uint64_t(o.position_bits)},
                  {"encoded_bytes", buffer.size()},
                  {"faces_after", faces.size() / 3},
                  {"collapsed_faces_removed", collapsed}};
  return rewrite_from_welded_faces(doc, faces, fresh);
}

}  // namespace wm::detail
