// Stage 3: the singularity graph G (paper section 6, Algorithm 1): isolines grow from every port at
// unit parametric speed, traced exactly on the fixed-point grid with symbolic perturbation; their
// intersections give candidate separatrices (ratio test, singularity-free window), exact hits of
// another singularity give closed separatrices, boundary hits give virtual ports; isolines stop by
// the spiral rule or at Lmax.
#pragma once
#include <vector>

#include "quadmatch/matching.h"
#include "quadmatch/ports.h"

namespace quadmatch {

struct GraphOptions {
  double rho = 10.0;         ///< spiral stop ratio (paper eq. 2-3); <= 0 disables it
  double lmaxFactor = 3.0;   ///< Lmax = lmaxFactor x bounding diagonal / h (of the isoline's connected component)
  double diagonal = 1.0;     ///< bounding diagonal of the mesh (world units)
  /// Beyond this many intersections the isolines stop (a memory bound: 32 bytes each, and the
  /// candidates' pass needs as much again). The largest graph of the shared meshes has 2.5 million
  /// (Cheese, 4846 singularities); isolines trapped in a small region would cross each other without
  /// end once the spiral stop is lifted.
  size_t maxIntersections = size_t(1) << 24;
};

enum class IsolineStop { Running, Boundary, Singularity, Spiral, Lmax, Guard };

/// One face crossed by an isoline: chart maps the start face's chart into this face's chart.
struct TraceStep {
  int face = -1;
  Transition chart;
  int64_t progressIn = 0;  ///< grid steps at the entry point
};

struct SeparatrixTrace {
  int port = -1;
  std::vector<TraceStep> steps;
  IsolineStop stop = IsolineStop::Running;
  double length = 0.0;                 ///< parametric units
  std::vector<Vec3> polyline;          ///< 3D points (for pictures)
  std::vector<SurfacePoint> path;      ///< the same points on the mesh
};

/// How a graph edge was found, so that its geometry can be rebuilt (stage 5).
struct EdgeOrigin {
  enum Kind { Closed, Virtual, Triangle } kind = Closed;
  int baseIsoline = -1;       ///< = port id of the base isoline
  int64_t lBase = 0, lHeight = 0;  ///< grid steps
  bool farLeftOfBase = false;
};

struct SingularityGraph {
  MatchingGraph graph;                 ///< ports (real + virtual), candidate edges, conflicts
  std::vector<EdgeOrigin> origins;     ///< per graph edge
  std::vector<SeparatrixTrace> traces; ///< one per real port
  size_t virtualPorts = 0, fixedEdges = 0, intersections = 0;
  size_t stoppedBySpiral = 0, stoppedByLmax = 0, stoppedAtBoundary = 0, stoppedAtSingularity = 0;
  size_t stoppedByGuard = 0;  ///< isolines that stopped advancing (degenerate faces in uv) or hit the step or intersection budget
  size_t loopSeparatrices = 0;  ///< isolines back into the port they left (left out of the graph)
  double averageSeparatrixLength = 0.0;
  double conflictsTimeS = 0.0;
};

/// A candidate triangle on one base isoline: legs along the base and across it, and the side of the
/// far singularity.
struct WindowCandidate {
  int64_t lBase = 0, lHeight = 0;
  bool left = false;
};

/// The singularity-free window (paper section 6.2): candidates sorted by lBase; each side keeps the
/// smallest accepted angle atan(lHeight / lBase), starting at 45 degrees (equality accepted only by the
/// first candidate of a side, the equal-legs case). Returns one accept flag per candidate.
std::vector<char> singularityFreeWindow(const std::vector<WindowCandidate>& candidates);

/// Condition C1 (paper section 6.1) for an intersection of isoline i (from port a of s_i, direction
/// di in the local chart, progress li) and isoline j (port b of s_j, dj, lj): the port offsets at
/// s_i and s_j (0, +1 = next CCW, -1) of the edge it creates. By the table (longer leg is the base).
std::array<int, 2> c1PortOffsets(const GridUV& di, const GridUV& dj, int64_t li, int64_t lj);
/// The same by geometry: at each end, the port within 45 degrees of the hypotenuse.
std::array<int, 2> hypotenusePortOffsets(const GridUV& di, const GridUV& dj, int64_t li, int64_t lj);

SingularityGraph buildSingularityGraph(const TriMesh& mesh, const Features& features, const Parameterization& param,
                                       const PortSet& ports, const GraphOptions& options, const Context& context);

}  // namespace quadmatch
