// Mesh types. OpenMesh appears in public headers only through this file.
#pragma once
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace quadmatch {

struct MeshTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using TriMesh = OpenMesh::TriMesh_ArrayKernelT<MeshTraits>;
using Vec3 = OpenMesh::Vec3d;

/// Raw polygon soup as it comes from a file or from Blender, before validation.
/// Faces are stored as counts plus a flat index list (Blender's loop layout).
struct MeshArrays {
  std::vector<std::array<double, 3>> vertices;  ///< #V positions
  std::vector<int32_t> faceSizes;               ///< #F polygon sizes
  std::vector<int32_t> faceIndices;             ///< sum(faceSizes) vertex indices, CCW per face
  bool fromStl = false;                         ///< STL soups get their vertices merged by position
  std::vector<std::string> readWarnings;        ///< what reading the file could not keep (intake reports them)

  size_t numFaces() const { return faceSizes.size(); }
};

/// Unordered vertex pair naming an edge of the input (used for sharp edges).
using VertexPair = std::array<int32_t, 2>;

}  // namespace quadmatch
