// Output: the split mesh as polygons. The layout is computed on triangles, but an input polygon the
// layout does not cut (a quad mesh laid out along its quads) is handed back whole, so that the CLI's
// OBJ and the add-on's mesh keep the user's polygons where they can.
#pragma once
#include <cstdint>
#include <vector>

#include "quadmatch/intake.h"
#include "quadmatch/patch_layout.h"

namespace quadmatch {

/// Polygons over the corners of the split mesh's triangles (corner 3 f + k is the k-th corner of
/// face f of `layout.mesh`, in its halfedge order). An input polygon comes back whole when it has
/// more than 3 sides, its n - 2 triangles lie in one patch and have only its own vertices as corners,
/// and its per-patch UVs are strictly convex (so that no triangle of it is flipped whatever diagonals
/// a renderer draws); its other triangles are kept as they are. Polygons are in the order of their
/// first triangle.
struct OutputPolygons {
  std::vector<int32_t> corner;     ///< per loop: the triangle corner it takes its vertex and UV from
  std::vector<int32_t> loopTotal;  ///< per polygon: its number of corners
  std::vector<int32_t> triangle;   ///< per polygon: one of its triangles (for per-face data)
  size_t wholeInputPolygons = 0;   ///< input polygons with more than 3 sides handed back whole
};

/// `input` is the mesh as given (its polygons, in input vertex numbering); `surface` the intake's
/// result for it and `source` computeSourceCorners(surface.mesh, layout, surface.intakeTriangle).
OutputPolygons computeOutputPolygons(const MeshArrays& input, const SurfaceMesh& surface, const PatchLayout& layout,
                                     const SourceCorners& source);

}  // namespace quadmatch
