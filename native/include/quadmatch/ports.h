// Ports: the outgoing isoline directions at every singular vertex, in CCW order (paper section 6),
// found per face in its own chart with half-open sectors (exact on the grid).
#pragma once
#include <vector>

#include "quadmatch/parameterization.h"

namespace quadmatch {

enum class PortKind { Interior, BoundaryTangent, BoundaryInward };

struct Port {
  int vertex = -1;
  int halfedge = -1;   ///< the corner (incoming halfedge at `vertex`) whose face contains the port
  int direction = 0;   ///< axis in that face's chart: 0 +u, 1 +v, 2 -u, 3 -v
  int order = 0;       ///< CCW position at the vertex
  PortKind kind = PortKind::Interior;
};

struct PortSet {
  std::vector<Port> ports;
  std::vector<int> singularVertices;  ///< vertices with ports, in order; ports of each are contiguous
  std::vector<int> firstPort;         ///< per singular vertex: index of its first port (plus one sentinel)
  int forcedVertex = -1;              ///< a regular vertex used as a 4-port singularity (surfaces without any)
  std::vector<int> forcedVertices;    ///< one per connected component without singularities (the first is forcedVertex)
  size_t countMismatches = 0;         ///< vertices whose port count differs from the valence (should be 0)
  std::vector<int> mismatchedVertices;  ///< those vertices, in order
};

PortSet computePorts(const TriMesh& mesh, const CrossField& field, const Parameterization& param);

}  // namespace quadmatch
