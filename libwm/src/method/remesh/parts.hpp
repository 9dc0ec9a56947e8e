// Private: the steps of the remesher (wm/remesh.hpp, docs/remesh.md), one file each.
//   features.cpp  step 1: charts, feature edges, components that cannot be remeshed
//   simplify.cpp  step 2: flattened half-edge collapses and their records
//   map.cpp       steps 3-5: the split base as (base face, barycentric) points, mapped back
//                 through the records to the input, and the parameterization smoothing
//   remesh.cpp    the whole: targets per component, the Rewrite, the quality figures
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <unordered_set>
#include <vector>

#include "wm/document.hpp"
#include "wm/mesh.hpp"

namespace wm::detail::remesh {

inline constexpr std::uint32_t kNone = 0xffffffffu;

inline std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
  return a < b ? (std::uint64_t(a) << 32) | b : (std::uint64_t(b) << 32) | a;
}

// Step 1's result: what the simplification must respect.
struct Features {
  std::vector<std::uint32_t> chart;         // per input face: faces joined across non-feature edges
  std::unordered_set<std::uint64_t> edges;  // feature edges (edge_key of welded vertices)
  std::vector<std::uint8_t> count;          // per vertex: feature edges at it; 255 = never removed
  std::vector<std::uint8_t> boundary;       // per vertex: on a boundary edge
  std::vector<std::uint32_t> component;     // per vertex (vertex_components), kNone if unused
  std::uint32_t num_components = 0;
  std::vector<std::string> unusable;         // per component: why it cannot be remeshed, or ""
  std::vector<std::size_t> component_faces;  // per component
};

// The source copy of each face corner differs across a seam; `source_faces` gives them
// (3 per face of `mesh`). feature_angle_degrees ≤ 0 or ≥ 180: no dihedral features.
Features find_features(const Mesh& mesh, const std::vector<std::uint32_t>& source_faces, double feature_angle_degrees);

// One recorded collapse: the removed vertex (at the origin) and its ring, flattened; the faces
// it removed and the contiguous range of faces it created.
struct Collapse {
  std::uint32_t first_point = 0, num_points = 0;  // into Records::vertex / Records::uv
  std::uint32_t first_old = 0, num_old = 0;       // into Records::old_faces
  std::uint32_t first_new = 0, num_new = 0;       // face ids
};

struct Records {
  std::vector<std::uint32_t> vertex;  // per point: welded vertex
  std::vector<double> uv;             // per point: 2 coordinates in the flattened ring
  std::vector<std::uint32_t> old_faces;
  std::vector<Collapse> collapses;
};

// Step 2's state and result. Faces are never changed in place: a collapse kills its old faces
// and appends new ones, so a face id names one triangle for ever.
struct Simplified {
  std::vector<std::array<std::uint32_t, 3>> faces;  // every face ever made; the first are the input's
  std::vector<std::int32_t> created_by;             // per face: its collapse, or -1 for an input face
  std::vector<std::uint32_t> chart;                 // per face
  std::vector<char> alive;
  Records records;
  std::vector<std::size_t> component_faces;    // alive faces per component at the end
  std::vector<std::size_t> collapses;          // per component
  std::unordered_set<std::uint64_t> features;  // feature edges of the alive faces at the end
};

// Collapses vertices of each component until its alive face count is at most target[c] or no
// valid collapse remains. Components with a non-empty Features::unusable are left alone.
Simplified simplify(const Mesh& mesh, const Features& features, const std::vector<std::size_t>& target);

// A point of a face of the simplification: face id and barycentric coordinates w.r.t. its corners.
struct SurfacePoint {
  std::uint32_t face = kNone;
  std::array<double, 3> bary{0, 0, 0};
};

// Step 4: maps a point of any face (alive or not) back through the records to an input face.
SurfacePoint map_to_input(const Simplified& s, SurfacePoint p);

// Step 5: tangential relaxation on the input surface. Each vertex of `split` not frozen moves
// towards the mean of its neighbours and is put back on the input surface at the closest point
// of the input faces near it in its chart (its new face and barycentric). Jacobi sweeps: the
// result does not depend on the thread count.
void smooth_on_surface(const Mesh& mesh, const Features& features, const Mesh& split, const std::vector<char>& frozen,
                       int iterations, std::vector<SurfacePoint>& points);

// Flip repair: up to `rounds` times, the vertices of output faces whose normal opposes the
// input's interpolated vertex normal, and their neighbours, get two sweeps of the relaxation
// above (the others stay). Returns the flipped faces left.
std::size_t repair_flips(const Mesh& mesh, const Features& features, const Mesh& split, const std::vector<char>& frozen,
                         int rounds, std::vector<SurfacePoint>& points);

// Steps 3-4 for the base `base_face_ids` (alive face ids, in base order) split `levels` times by
// subdivide_midpoint into `split` (its faces come 4^levels per base face, in base order): a point
// of the base per vertex of `split`, mapped to the input. frozen[v] is set for base vertices and
// points on feature base edges (step 5 leaves them).
std::vector<SurfacePoint> place_vertices(const Simplified& s, const std::vector<std::uint32_t>& base_face_ids,
                                         const Mesh& split, int levels, std::vector<char>& frozen);

}  // namespace wm::detail::remesh
