// Stage 5a: the geometry of the chosen separatrices. Closed separatrices and boundary edges are the
// traced isolines themselves; a triangle edge is the straight line in parameter space between its two
// singularities (the parametric geodesic homotopic to base + height), traced exactly across faces
// and charts. An edge whose straight line meets another singularity or the boundary is rejected.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "quadmatch/features.h"
#include "quadmatch/singularity_graph.h"

namespace quadmatch {

struct LayoutCurve {
  int edge = -1;                ///< graph edge id (a closed feature loop: kFeatureLoopCurve - k)
  bool closed = false;          ///< ends where it starts, through no corner (a closed feature loop)
  std::vector<Vec3> points;     ///< on the surface
  std::vector<SurfacePoint> path;  ///< the same points as mesh locations
};

struct SeparatrixGeometry {
  std::vector<LayoutCurve> curves;
  std::vector<int> rejected;    ///< graph edges whose straight line could not be traced
  std::map<std::string, size_t> rejectedBecause;  ///< why (for the stats)
};

/// Traces the straight separatrix of every edge in `chosen`. With keepCurves false only the verdicts
/// are wanted (the candidate check): `curves` stays empty.
SeparatrixGeometry traceChosenSeparatrices(const TriMesh& mesh, const Parameterization& param, const PortSet& ports,
                                           const SingularityGraph& graph, const std::vector<int>& chosen,
                                           bool keepCurves = true);

/// Curve id of the first closed feature loop (the k-th is kFeatureLoopCurve - k; -1 and -2 mean no
/// curve and the boundary in the layout's edge labels).
constexpr int kFeatureLoopCurve = -3;

/// The closed loops of sharp edges that no port lies on (a spool's rims, a crease round a barrel):
/// every vertex on two sharp edges and on no boundary. Only creases between singularities become
/// fixed edges of G (paper 6), so these would run through patches; each is an exact isoline, and it
/// is added to the layout as a curve of its own when that keeps the layout valid. Loops with a vertex
/// on more than two sharp edges (creases that meet) are left out.
std::vector<LayoutCurve> closedFeatureLoops(const TriMesh& mesh, const Features& features, const PortSet& ports);

}  // namespace quadmatch
