// Intake: the triangles of one input polygon. A fan from the first corner is right only for convex
// polygons; a CAD or Boolean n-gon (a cube face round a hole, a side with a vertex in the middle of
// an edge) is concave or has straight corners, and its fan overlaps itself or has triangles of no
// area. So polygons are cut by ear clipping in their own plane, which gives the fan where it is valid.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

namespace quadmatch {

using Point3 = std::array<double, 3>;

/// The n - 2 triangles of the polygon `corners[0..n)` (indices into `points`), in its orientation.
/// Ears are clipped in corner order from corner 1, so a convex polygon gets the fan from corner 0.
/// An ear is taken only if it is convex in the polygon's plane (Newell normal), has more than
/// `minArea`, holds no other corner and its new edge is not `isKnownEdge` (an edge of another face,
/// which it would make non-manifold); where no ear is all of that, the first convex one with area,
/// then the fan of what is left (the intake's checks then name the face). Each new edge is passed
/// to `addEdge`.
std::vector<std::array<int32_t, 3>> triangulatePolygon(const std::vector<Point3>& points, const int32_t* corners,
                                                       int n, double minArea,
                                                       const std::function<bool(int32_t, int32_t)>& isKnownEdge,
                                                       const std::function<void(int32_t, int32_t)>& addEdge);

}  // namespace quadmatch
