// wm/rewrite.hpp — writing a document with a NEW topology (crop, reorder, subdivide, …).
//
// write_document (wm/document.hpp) changes positions only. The attacks that change the topology
// describe the new mesh in terms of the document's SOURCE vertices (what the format stores: an
// OBJ `v`, a PLY/OFF vertex, an STL corner, a glTF POSITION element), so that every per-vertex
// datum can be rebuilt consistently (issue "attacks that change topology … rebuild the affected
// data consistently"; docs/design.md §11):
//
//   new source vertex i = Σ_k weights[k] · old source vertex sources[k],  k in [offsets[i], offsets[i+1])
//
// (a kept vertex is one old vertex with weight 1, an edge midpoint two with ½ each) at the new
// position positions[3i..3i+2] (the document's coordinates, like Document::mesh), and new faces
// as triangles of new source vertices, each with the old mesh face it comes from (face_origin,
// an index into doc.mesh's faces), which carries per-face data (PLY face properties, STL
// attribute bytes, OBJ groups and materials, the glTF primitive).
//
// What each format keeps (docs/attacks.md "Topology rewrite"):
//   PLY   every vertex property interpolated (integer types rounded and clamped), list properties
//         of the vertex element copied from the weight-dominant source; the face element rebuilt as
//         triangles with its other properties copied from the origin face (a per-corner
//         `texcoord` list is interpolated for the new corners instead); a tristrips element
//         becomes faces; other elements, comments and obj_info kept; same encoding.
//   OBJ   `v` lines regenerated (numbers after x y z, e.g. colours, interpolated); faces written
//         as triangles in the new order, the o/g/s/usemtl state of the origin face re-emitted
//         when it changes; other statements (mtllib, comments, …) kept. vt/vn: the input's lists
//         kept; a corner refers to its origin face's entry for that vertex (or the vertex's only
//         entry when it is on no seam), interpolated entries (normals renormalized) appended;
//         a face where that fails loses its vt (or vn) refs (warning). `l`/`p` are dropped.
//   OFF   the keyword kept; numbers after x y z interpolated (rounded if they were integers);
//         face colours copied from the origin face; comments dropped.
//   STL   rebuilt from the triangles: the header / solid name kept, facet normals recomputed,
//         binary attribute bytes copied from the origin facet.
//   glTF  per triangle primitive: every vertex attribute accessor rebuilt for the primitive's new
//         vertex list, as float except JOINTS_n (type kept); JOINTS_n, WEIGHTS_n (they belong
//         together; the weights divided by their sum over all WEIGHTS_n, so that they sum to 1)
//         and non-normalized integer attributes copied from the weight-dominant source, the
//         others interpolated; NORMAL renormalized, TANGENT xyz renormalized and w copied;
//         morph targets interpolated; new indices (unsigned short or int) and mode 4;
//         primitives that share POSITION, attributes and targets share the new accessors;
//         sparse data read and written dense; KHR_mesh_quantization positions written in their
//         own integer type; Draco primitives compressed again (a new payload with the input's
//         unique ids, method and quantization bits; docs/gltf.md "Topology rewrites"); the
//         triangles the weld left out of the mesh are kept where the rewrite keeps their
//         vertices. New data go to buffer 0 of a .glb, or to a new buffer; the old accessors and
//         views stay (unused data are only "info" for the Khronos validator).
//
// All terms of one new vertex must come from one glTF POSITION accessor (a new vertex never
// mixes primitives), and all corners of a face from the primitive of its origin face.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "wm/document.hpp"

namespace wm {

struct Rewrite {
  std::vector<std::uint32_t> offsets{0};   // num_vertices + 1
  std::vector<std::uint32_t> sources;      // old source vertices
  std::vector<double> weights;             // parallel to sources
  std::vector<double> positions;           // 3 per new source vertex
  std::vector<std::uint32_t> faces;        // 3 per new face: new source vertices
  std::vector<std::uint32_t> face_origin;  // per new face: index of an old face of doc.mesh

  std::size_t num_vertices() const noexcept { return offsets.size() - 1; }
  std::size_t num_faces() const noexcept { return faces.size() / 3; }
  // Appends a vertex; returns its index.
  std::uint32_t add_vertex(const std::vector<std::pair<std::uint32_t, double>>& terms, const double* position);
  void add_face(std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t origin);
};

// The source triangle of every face of doc.mesh, 3 per face (welded_of_source maps them onto
// doc.mesh.faces). For OBJ, PLY and OFF these are the faces themselves.
std::vector<std::uint32_t> source_faces(const Document& doc);

// Position of every source vertex (3 each): the position of its welded vertex in doc.mesh.
std::vector<double> source_positions(const Document& doc);

// Every source vertex kept with weight 1, every face kept: rewrite_document of it gives the
// input's mesh again (tested).
Rewrite identity_rewrite(const Document& doc);

// Writes `doc` with the topology of `r`, in options.format (unknown = the document's own; a
// conversion to another family writes the welded result alone, like write_document). Throws
// UsageError/Error for an inconsistent Rewrite (an index out of range), OutputError for data that
// cannot be stored.
Output rewrite_document(const Document& doc, const Rewrite& r, const WriteOptions& options = {});

}  // namespace wm
