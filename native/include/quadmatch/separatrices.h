// Stage 5a: the geometry of the chosen separatrices. Closed separatrices and boundary edges are the
// traced isolines themselves; a triangle edge is the straight line in parameter space between its two
// singularities (the parametric geodesic homotopic to base + height), traced exactly across faces
// and charts. An edge whose straight line meets another singularity or the boundary is rejected.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "quadmatch/singularity_graph.h"

namespace quadmatch {

struct LayoutCurve {
  int edge = -1;                ///< graph edge id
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

}  // namespace quadmatch
