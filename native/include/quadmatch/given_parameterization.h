// A given periodic global parameterization as input (the paper: the input may be "a given periodic
// global parameterization"): per-corner uv from an OBJ's texture coordinates or a Blender UV map,
// validated (across every edge the two sides' uv must differ by a quarter turn plus a translation),
// turned into the cross field it implies and the per-face gradients the Poisson solve then fits.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "quadmatch/geometry.h"
#include "quadmatch/intake.h"

namespace quadmatch {

using CornerUV = std::array<double, 2>;

/// Reads an OBJ's texture coordinates per face corner ("f v/vt ..."), in the order of `arrays`'
/// face corners. The file must hold the same faces (same vertex indices, same order) as `arrays`,
/// e.g. the mesh file itself or the output of `--uv-out`. Throws InputError naming the first mismatch.
std::vector<CornerUV> readCornerUVs(const std::string& path, const MeshArrays& arrays);

/// Per-input-corner uv (arrays' face corner order) to per-halfedge uv of the triangulated mesh
/// (the uv of the corner at to_vertex(h) in face(h); boundary halfedges get 0).
std::vector<CornerUV> cornerUVsOnHalfedges(const SurfaceMesh& surface, const MeshArrays& arrays,
                                           const std::vector<CornerUV>& inputCornerUV);

/// The direction (unit complex in the face frame) of the given map's u axis in a face whose u and v
/// have the 3D gradients gu, gv: the inverse of the rotation in the polar decomposition of its Jacobian.
Complex givenAxis(const FaceFrames& frames, int face, const Vec3& gu, const Vec3& gv);

/// What a given parameterization tells the later stages.
struct GivenParameterization {
  std::vector<std::array<Vec3, 2>> gradients;  ///< #F: 3D gradients of u and v (units per world length)
  std::vector<Complex> power;                  ///< #F: the implied cross field (givenAxis)^4
  std::vector<int> rotation;                   ///< #H: k with R^k (uv of edge(h) in face(h)) = its uv in face(opp h)
  std::vector<int> index4;                     ///< #V: index x 4 from the uv cone angles (4 - angle sum / 90 deg)
  double unit = 0.0;                           ///< world length of one uv unit (mean over the edges)
  double maxTransitionResidual = 0.0;          ///< largest relative misfit of an edge's quarter-turn transition
};

/// Validates per-halfedge uv (finite, no degenerate uv triangle, every interior edge a quarter turn
/// plus a translation within `tolerance` relative to the edge's uv length) and derives the field and
/// gradients. Throws InputError naming the edge or face (in input numbering) and what to do.
GivenParameterization analyzeGivenUV(const SurfaceMesh& surface, const FaceFrames& frames,
                                     const std::vector<CornerUV>& halfedgeUV, double tolerance = 1e-6);

}  // namespace quadmatch
