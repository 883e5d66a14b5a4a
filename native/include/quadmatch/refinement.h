// Mesh preparation between intake and the field: edges that join two vertices of feature curves
// (sharp or boundary) without being on one are split at their midpoints; then so are the inner
// edges of regions between features that have too few vertices for their singularities.
//
// Why: the parameterization keeps every feature curve on an isoline, straight between the quad
// corners the field gives it. A CAD tessellation has triangles whose three vertices all lie on
// feature curves (a disc fanned from its rim, a strip between two creases, a boundary ear). When two
// or three of them lie on one straight side, the triangle has to collapse onto it, and its
// collapse flips the triangles around it and gives the singularities there extra ports (Spool with
// its edges above 30 degrees sharp: 17 flipped triangles, 8 of 8 singularities with wrong ports, no
// layout). A midpoint is a free vertex: it lets the triangles fold flat along the side without any
// collapsing. The shape does not change: every new vertex lies on an edge of the input.
#pragma once
#include <vector>

#include "quadmatch/features.h"
#include "quadmatch/intake.h"

namespace quadmatch {

/// Splits, in place, every edge that is neither a feature nor on the boundary but whose two
/// vertices are on features (the features detectFeatures finds with these options and sharp
/// edges). Updates the surface's per-triangle and per-vertex maps (new vertices map to input -1;
/// `intakeTriangle` says where each triangle lies in the intake's triangles) and its
/// info.featureSplitEdges. Edge indices of the kept edges do not change, so `sharpEdges` stays valid.
/// Pure quad input is left alone (its quads are used as they are). Returns the number of edges split.
size_t splitEdgesBetweenFeatures(SurfaceMesh& surface, const std::vector<int>& sharpEdges,
                                 const FeatureOptions& options);

/// A region between features that must hold more quarter turns of index than it has vertices inside
/// (a flat disc fanned from one centre vertex inside a sharp rim needs +4: four +1/4 singularities,
/// and with one vertex the field puts +4/4 on it, a valence-0 vertex no quad layout can surround; ABC
/// 5 and 9 at 30 degrees) has the edges at its inner vertices split at their midpoints (all its inner
/// edges when it has none; a lone triangle, a component of one face, is split at its centroid), up to three
/// times. Same maps and guarantees as splitEdgesBetweenFeatures; counted in info.regionSplitEdges and
/// info.regionSplitFaces. Returns the number of edges and triangles split.
size_t splitRegionsShortOfVertices(SurfaceMesh& surface, const std::vector<int>& sharpEdges,
                                   const FeatureOptions& options);

}  // namespace quadmatch
