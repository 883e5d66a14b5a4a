// Stage 5b: the mesh split along the layout curves (every new vertex lies on the original surface),
// the patches between them, and their validation: each patch must be a topological disk with exactly
// four corners. Corners are combinatorial (where the boundary switches from one curve to another, or
// where a curve ends), as in the definition of a quad layout; their angles in parameter space give
// the RSD and the count of distorted corners.
#pragma once
#include <array>
#include <vector>

#include "quadmatch/separatrices.h"

namespace quadmatch {

struct PatchLayout {
  TriMesh mesh;                          ///< the split mesh
  std::vector<int> originalFace;         ///< per face of `mesh`: the face of the input it lies in
  std::vector<int> patchOfFace;          ///< per face of `mesh`
  std::vector<char> isLayoutEdge;        ///< per edge of `mesh`: on a separatrix or the boundary
  std::vector<std::array<double, 2>> cornerUV;  ///< per halfedge of `mesh`: uv in the original face's chart
  size_t patches = 0, nonQuadPatches = 0, nonDiskPatches = 0, corners = 0;
  /// Corners whose angle in parameter space is outside (45, 135) degrees: a quad, but a distorted one.
  size_t distortedCorners = 0;
  /// Turns of more than 45 degrees along a patch side (should be 0: sides are straight in uv).
  size_t kinks = 0;
  /// Points where a curve crosses itself (corners on all four sides, like any crossing).
  size_t selfCrossings = 0;
  /// Closed feature loops without singularities laid out as curves of their own (separatrices.h).
  size_t featureLoops = 0;
  /// Defects of the split itself (0 for a sound map; a map that lost precision can make crossings
  /// coincide): triangles left out because with them the split is not one manifold mesh, and cuts
  /// through a triangle that did not end on its boundary. Either makes the layout not valid.
  size_t splitTrianglesLeftOut = 0, splitBrokenCuts = 0;
  /// The curves (LayoutCurve::edge) on the boundary of a patch that is not a quad disk or has a
  /// distorted corner, sorted: which of the curves to suspect.
  std::vector<int> curvesOfFlawedPatches;
  std::vector<char> cornerOfHalfedge;    ///< per halfedge of `mesh`: its corner wedge is a patch corner
  std::vector<int> wedgeOfHalfedge;      ///< per halfedge: the wedge (fan of corners between layout edges) of its corner
  double rsdAnglesPercent = 0.0;         ///< std/mean of patch corner angles in parameter space
  bool valid = false;
  std::vector<std::vector<int>> nonQuadBoundaries;  ///< per non-quad patch: the graph edges bounding it
  /// Per non-quad or non-disk patch: patch id, corners found, the distorted corners' angles
  /// (degrees, rounded), Euler characteristic (for diagnosis and the stats).
  struct BadPatch {
    int patch = -1, corners = 0, euler = 1;
    std::vector<int> distortedAngles;
  };
  std::vector<BadPatch> badPatches;
  std::vector<std::array<double, 2>> patchUV;  ///< per halfedge of `mesh`: per-patch unit-square UV (valid patches)
  size_t uvFlipped = 0;                  ///< faces whose per-patch UV triangle is not positively oriented
  /// The quad patches with flipped UV triangles, in order (degenerate in the parameterization, e.g. two
  /// corners at one uv beside a fold at a crease tip: Screwdriver at 45 degrees), for the user to find them.
  std::vector<int> uvFlippedPatches;
  /// Per patch: integer side lengths (u along its first side, v along its second), shared by opposite
  /// sides and across every patch boundary: patchUV x patchSize is seamless in lengths. {0, 0} for
  /// patches that are not quads.
  std::vector<std::array<int, 2>> patchSize;
  /// Per patch: the unrounded lengths behind patchSize, in parametric units (the mean length of the
  /// chain of sides each direction belongs to; 0 for patches that are not quads), for other grids.
  std::vector<std::array<double, 2>> patchChainLength;
  std::vector<int> sideOfHalfedge;       ///< per halfedge on a quad patch's boundary: 4 x patch + side (0-3), else -1
  /// UV quality of the quad patches' faces, from the singular values s1 >= s2 of each face's map
  /// from its 3D triangle (in parametric units, world / h) to patchUV scaled to a rectangle:
  /// area-weighted mean and 95th percentile of the angle distortion s1 / s2 and of the area
  /// distortion max(s1 s2, 1 / (s1 s2)); 1 is conformal / area-preserving. A face whose UV
  /// triangle is squeezed to (nearly) nothing (s1 / s2 or the area distortion beyond 1e4, e.g. beside
  /// a fold of the parameterization at a crease corner) has no meaningful ratio: it is counted in
  /// `collapsed` and left out of the means, which it would otherwise swamp.
  struct UVDistortion {
    double angleMean = 0, angleP95 = 0, areaMean = 0, areaP95 = 0;
    size_t collapsed = 0;
  };
  UVDistortion uvDistortion;       ///< against each patch's own rectangle (means of its opposite sides)
  UVDistortion uvSizedDistortion;  ///< against its seamless integer rectangle (patchSize)
};

/// Per-patch UVs (paper section 7): each quad patch is unfolded into one chart and mapped to the unit
/// square by Floater's mean-value embedding, its boundary on the square's sides by arc length (the
/// sides stay straight, no triangle flips); the projective map of its four corners is the start,
/// and is kept where the embedding fails. (The paper maps by inverse bilinear interpolation, which
/// bends lines and can flip large triangles of distorted patches.) Patches that are not quads get none.
void computePatchUVs(const TriMesh& original, const Parameterization& param, PatchLayout& layout);

/// The distortion of patchUV scaled to `rectangle` (per patch: width, height; 0 = no UVs).
PatchLayout::UVDistortion measureUVDistortion(const Parameterization& param, const PatchLayout& layout,
                                              const std::vector<std::array<double, 2>>& rectangle);

/// Which of the split's triangles make one manifold mesh: none with a repeated vertex, no directed
/// edge in two of them, one fan round each vertex. OpenMesh's add_face asserts (the Debian library
/// keeps its assertions: an abort, not an invalid handle) when a face cannot be linked in at a
/// vertex, which a non-manifold set can make. A split of a sound map is manifold; a map that lost
/// precision (a mesh far from the origin, nearly collapsed triangles) can make a few crossings
/// coincide. The triangles left out are counted as failed faces: the layout is reported not valid.
/// (1 = kept; vertex indices below vertexCount.)
std::vector<char> manifoldTriangles(const std::vector<std::array<int, 3>>& triangles, size_t vertexCount);

PatchLayout buildPatchLayout(const TriMesh& mesh, const Parameterization& param, const SeparatrixGeometry& curves,
                             const Context& context);

/// Where each corner of the split mesh lies in the original triangle it came from: barycentric
/// weights of that triangle's three vertices (in its halfedge order), for carrying attributes over.
struct SourceCorners {
  std::vector<std::array<int, 3>> triangleVertices;          ///< per split face: the original triangle's vertices
  std::vector<std::array<std::array<double, 3>, 3>> weights;  ///< per split face, per corner: barycentric weights
};
/// `intakeTriangle` (SurfaceMesh's, when edges were split): the weights are then in those triangles.
SourceCorners computeSourceCorners(const TriMesh& original, const PatchLayout& layout,
                                   const std::vector<std::array<int32_t, 3>>& intakeTriangle = {});

/// Where a point of face `face` of the split mesh lies in the original triangle it came from, as
/// computeSourceCorners has it for the face's corners: that triangle's vertices, and the point's
/// barycentric weights (by areas in the triangle's plane, clamped into it).
struct SourcePoint {
  std::array<int, 3> triangleVertices{};
  std::array<double, 3> weights{};
};
SourcePoint sourcePointIn(const TriMesh& original, const PatchLayout& layout,
                          const std::vector<std::array<int32_t, 3>>& intakeTriangle, int face, const Vec3& point);

}  // namespace quadmatch
