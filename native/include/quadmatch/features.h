// Feature edges: the hard constraints of the layout (user-marked sharp edges, edges above a
// dihedral angle, boundary edges).
#pragma once
#include <cstdint>
#include <vector>

#include "quadmatch/mesh.h"

namespace quadmatch {

struct FeatureOptions {
  double sharpAngleDeg = 0.0;  ///< mark edges whose dihedral angle exceeds this; 0 = off
  /// Edges the angle must not mark (mesh edge indices): creases the layout let go (runLayout's last
  /// remedy). Edges the user marked stay sharp.
  std::vector<int> letGo;
};

struct Features {
  std::vector<char> isFeatureEdge;  ///< #E: sharp or boundary
  std::vector<char> isSharpEdge;    ///< #E: sharp (user or by angle), never boundary
  std::vector<char> isAngleNoise;   ///< #E: above the angle but left out (see angleNoise); never split,
                                    ///< so that the same edges are left out after the feature splits
  size_t userSharp = 0, angleSharp = 0, boundary = 0, total = 0;
  size_t angleNoise = 0;  ///< edges above the angle left out as tessellation noise (slivers, short spurs)
  size_t letGo = 0;       ///< edges above the angle left out because FeatureOptions::letGo names them
};

/// Combines the user's sharp edges (mesh edge indices), the angle threshold and the boundary. With
/// `inputFaceOfTriangle` (#F), an edge inside one input polygon (a quad's or n-gon's diagonal, which
/// the user never sees) is never marked by the angle.
Features detectFeatures(const TriMesh& mesh, const std::vector<int>& userSharpEdges, const FeatureOptions& options,
                        const std::vector<int32_t>* inputFaceOfTriangle = nullptr);

/// #V: 1 for the end vertices of feature edges (sharp or boundary).
std::vector<char> verticesOnFeatures(const TriMesh& mesh, const Features& features);

/// Signed dihedral angle of an interior edge (0 for a flat edge, > 0 convex), radians.
double dihedralAngle(const TriMesh& mesh, OpenMesh::EdgeHandle edge);

}  // namespace quadmatch
