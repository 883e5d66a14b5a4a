// Output beyond the paper's layout: a conforming quad mesh made from a valid layout. Each quad patch
// becomes a grid of nu x nv quads, its inner points where the per-patch UVs put the grid (i / nu,
// j / nv) on the split mesh, so every point lies on the input surface. The grid sizes are the
// patches' seamless chain lengths (PatchLayout::patchChainLength) over the quad size, rounded: one
// size per chain of opposite and shared sides. The points on a side are put at equal fractions of
// its arc length along the side itself, as the per-patch UVs put it, so the grids of two patches
// meet point for point along their common side and are joined there by the layout's topology (a
// corner is its vertex, the m-th point along a side the (n - m)-th along the side across), not by
// position: two distinct vertices of the input at one point stay two. Its irregular inner vertices
// are the layout's singularities.
#pragma once
#include <array>
#include <vector>

#include <nlohmann/json.hpp>

#include "quadmatch/patch_layout.h"

namespace quadmatch {

struct QuadMeshOptions {
  /// Quad edge length in parametric units (the layout's h, --sizing of the bounding diagonal):
  /// 1 gives the grids of PatchLayout::patchSize; 2 about a quarter of the quads.
  double quadSize = 1.0;
  /// More quads than this are refused (InputError): a quad size far too small for the mesh (the CLI
  /// with 2M quads on Fertility peaks at 1.1 GB).
  size_t maxQuads = 2'000'000;
};

struct QuadMesh {
  std::vector<Vec3> points;
  std::vector<std::array<int, 4>> quads;     ///< counter-clockwise seen from outside, like the input's faces
  std::vector<int> patchOfQuad;              ///< the layout patch each quad lies in
  std::vector<int> faceOfQuad;               ///< the face of the split mesh under each quad's centre (-1: none)
  std::vector<int> faceOfPoint;              ///< per point: a face of the split mesh it lies on (-1: none)
  /// Per-patch uv: the patches' grid points in their unit squares ((i / nu, j / nv), one per point of
  /// each patch's grid, so a point on a side has one per patch), and per quad its corners' ones.
  std::vector<std::array<double, 2>> uv;
  std::vector<std::array<int, 4>> quadUV;
  std::vector<std::array<int, 2>> gridSize;  ///< per layout patch: nu, nv ({0, 0} for one that is not a quad)
  /// Inner grid points that no UV triangle of their patch covers (beside a side that is not straight
  /// in uv, where the patch kept its projective map; or flipped UVs): put on the nearest triangle.
  size_t pointsNotCovered = 0;
  /// Edges used twice in one direction: more than two quads, or two layout curves between the same
  /// two corners that are one quad wide (they become one edge). 0 on a sound mesh.
  size_t nonManifoldEdges = 0;
  /// Quads left out because two of their corners are one point: where a patch's two sides at a
  /// corner are one curve (the patch meets itself round that corner, a layout vertex of valence 1;
  /// ABC 3 has one), the grid's quad at that corner folds onto itself. The mesh has a hole there.
  size_t degenerateQuads = 0;
  /// Quads whose normal (the cross product of their diagonals) points against the surface's there.
  size_t flippedQuads = 0;
  /// Corner angles in 3D: mean and 95th percentile of |angle - 90| degrees, and the smallest angle.
  double angleDeviationMeanDeg = 0, angleDeviationP95Deg = 0, minAngleDeg = 0;
  size_t boundaryEdges = 0;      ///< edges of one quad: the surface's boundary (none on a closed one)
  /// Inner vertices of valence other than 4 (boundary ones are not counted: their valence follows
  /// the boundary's angle, 2 at a convex corner, 3 along a side, 4 at a concave corner).
  size_t irregularVertices = 0;
  int eulerCharacteristic = 0;
  double timeS = 0.0;
};

/// The quad mesh of a valid layout whose patches have UVs (computePatchUVs). Throws InputError when
/// the layout is not valid or the quad size is not positive or gives more than options.maxQuads.
QuadMesh extractQuadMesh(const PatchLayout& layout, const QuadMeshOptions& options);

/// The stats JSON's "quad_mesh": quads, vertices, irregular_vertices, euler_characteristic, the
/// defect counts, the corner angles, quad_size and time_s.
nlohmann::json quadMeshStats(const QuadMesh& quads, const QuadMeshOptions& options);

}  // namespace quadmatch
