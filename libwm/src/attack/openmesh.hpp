// Private: the OpenMesh mesh type of the attacks that use OpenMesh (attack/loop.cpp,
// attack/simplify.cpp). Include it before the OpenMesh tool headers.
#pragma once

// GCC 12 reports a false "may be used uninitialized" inside OpenMesh's property containers when
// their templates are instantiated in our files (a system header, but the instantiation is ours).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>

namespace wm::detail {

struct OpenMeshTraits : OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<OpenMeshTraits>;

}  // namespace wm::detail
