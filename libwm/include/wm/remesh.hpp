// wm/remesh.hpp — any triangle mesh to a semi-regular one (docs/remesh.md).
//
// The watermark of the paper (§4.1) needs meshes with subdivision connectivity: a coarse base
// mesh refined by J complete 1-to-4 splits. remesh_rewrite builds one whose vertices lie on the
// input surface, in the spirit of MAPS (Lee et al., SIGGRAPH 1998) and successive
// self-parameterization (Liu et al., SIGGRAPH 2021):
//
//   1. features: boundary edges, seams (edges across which the document stores different source
//      copies of a vertex: UV seams, hard normal edges, material or primitive borders) and,
//      optionally, edges whose dihedral angle exceeds feature_angle_degrees;
//   2. simplification by half-edge collapses, cheapest first (quadric error plus a size term);
//      the removed vertex's 1-ring is flattened by the conformal map z^a (a half disk on each side
//      of a feature), and the collapse is accepted only when every triangle of the new fan is
//      positively oriented and not a sliver there, its 3D normal does not turn over, and the link
//      condition holds. Feature vertices are removed only along their feature path (exactly two
//      feature edges), so features end on base edges and are never crossed. Each collapse is
//      recorded (the flattened ring, the faces before and after);
//   3. the base is split J times by subdivide_midpoint (wm/subdivide.hpp);
//   4. each output vertex, a (base face, dyadic barycentric) pair, is mapped back through the
//      records, newest first, to an (input face, barycentric) pair: its position and every
//      per-vertex datum are that barycentric combination of the face's corners;
//   5. optional smoothing (smoothing_iterations, default 0): Jacobi sweeps of tangential
//      relaxation on the input surface; a vertex not at a base vertex or on a feature base edge
//      moves halfway to the mean of its neighbours and is put back at the closest point of the
//      input faces near it in its chart (docs/remesh.md has its measured cost in accuracy).
//
// The result is a Rewrite (wm/rewrite.hpp): rewrite_document writes it in any format with its
// attributes interpolated. Components (vertex-connected) are remeshed independently; one that
// cannot be remeshed (non-manifold, inconsistently oriented, a base that cannot get small enough)
// is passed through unchanged and reported. Deterministic for any thread count.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wm/document.hpp"
#include "wm/rewrite.hpp"

namespace wm {

struct RemeshOptions {
  int levels = 4;  // J, the number of 1-to-4 splits of the base, 0 … 8
  // Target size. base_faces > 0: the base face count (shared among components by face count);
  // else faces > 0: the output face count (base = faces / 4^J); else about the input's count.
  std::size_t base_faces = 0;
  std::size_t faces = 0;
  // Edges whose dihedral angle (between face normals) exceeds this many degrees are features,
  // and so are the vertices where a feature path (boundary, seam, sharp edge) turns by more than
  // it (corners, never removed); ≤ 0 or ≥ 180: neither.
  double feature_angle_degrees = 0;
  int smoothing_iterations = 0;  // step 5 sweeps; 0 = none (default: it costs accuracy, docs/remesh.md)
  // Flip repair rounds after step 5: the vertices of faces whose normal opposes the input's
  // interpolated normal, and their neighbours, get two relaxation sweeps per round (the others
  // stay). 0 = none (default: it helps smooth meshes and costs accuracy on protrusions).
  int flip_repair_rounds = 0;
};

// What happened to one vertex-connected component.
struct RemeshComponentReport {
  std::uint32_t component = 0;  // vertex_components numbering of doc.mesh
  std::size_t input_faces = 0;
  bool remeshed = false;
  std::string reason;            // why it was passed through ("" if remeshed)
  std::size_t base_faces = 0;    // base reached (0 if not remeshed)
  std::size_t output_faces = 0;  // base_faces · 4^J, or input_faces if passed through
  std::size_t collapses = 0;     // collapses performed
};

struct RemeshTimes {
  double features = 0, simplify = 0, split = 0, map = 0, smooth = 0, rewrite = 0;  // seconds
};

struct RemeshResult {
  Rewrite rewrite;  // the new topology over doc's source vertices
  Mesh mesh;        // the welded output (positions, faces), for checks
  std::vector<RemeshComponentReport> components;
  int levels = 0;  // J
  RemeshTimes times;
  std::size_t remeshed_components() const noexcept;
};

// Remeshes doc.mesh. Throws UsageError for options out of range, InputError (naming doc.name)
// when no component at all can be remeshed (the reasons of every component in the message).
RemeshResult remesh_rewrite(const Document& doc, const RemeshOptions& options = {});

// Quality figures of a remesh of `doc`, for reports and tests.
struct RemeshQuality {
  std::size_t flipped_faces = 0;                 // normal opposite to the interpolated input normal
  std::size_t degenerate_faces = 0;              // area ≤ 1e-12 · diagonal²
  std::vector<std::size_t> min_angle_histogram;  // 9 bins of 10° of each face's smallest angle
};

// Per face of r.rewrite: its normal against the sum over its corners of the input's vertex
// normal (area-weighted face normals of doc.mesh) interpolated with the corner's weights.
RemeshQuality remesh_quality(const Document& doc, const RemeshResult& r);

}  // namespace wm
