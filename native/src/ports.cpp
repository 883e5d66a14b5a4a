#include "quadmatch/ports.h"

#include <algorithm>

#include "quadmatch/geometry.h"

namespace quadmatch {
namespace {

using OpenMesh::HalfedgeHandle;
using OpenMesh::VertexHandle;

const GridUV kAxes[4] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};

__int128 cross2(const GridUV& a, const GridUV& b) { return __int128(a[0]) * b[1] - __int128(a[1]) * b[0]; }
__int128 dot2(const GridUV& a, const GridUV& b) { return __int128(a[0]) * b[0] + __int128(a[1]) * b[1]; }
GridUV minus(const GridUV& a, const GridUV& b) { return {a[0] - b[0], a[1] - b[1]}; }

void addVertexPorts(const TriMesh& mesh, const Parameterization& param, int v, int expected, PortSet& set) {
  const auto corners = cornersCCW(mesh, VertexHandle(v));
  const bool boundary = mesh.is_boundary(VertexHandle(v));
  const size_t before = set.ports.size();
  for (size_t i = 0; i < corners.size(); ++i) {
    const HalfedgeHandle h = corners[i];
    const GridUV& p = param.cornerUV[h.idx()];
    const GridUV right = minus(param.cornerUV[mesh.next_halfedge_handle(h).idx()], p);
    const GridUV left = minus(param.cornerUV[mesh.prev_halfedge_handle(h).idx()], p);
    std::vector<int> accepted;
    for (int d = 0; d < 4; ++d) {
      const __int128 r = cross2(right, kAxes[d]), l = cross2(kAxes[d], left);
      bool inside = r > 0 && l > 0;
      bool onRight = r == 0 && dot2(kAxes[d], right) > 0;
      // Half-open sectors; the boundary's last edge closes the last sector.
      bool onLeft = boundary && i + 1 == corners.size() && l == 0 && dot2(kAxes[d], left) > 0;
      if (inside || onRight || onLeft) accepted.push_back(d);
    }
    // Within one (convex) sector, CCW order from `right` is the order of the angle to `right`.
    std::sort(accepted.begin(), accepted.end(), [&](int a, int b) {
      const bool aOnRight = cross2(right, kAxes[a]) == 0, bOnRight = cross2(right, kAxes[b]) == 0;
      if (aOnRight != bOnRight) return aOnRight;
      return cross2(kAxes[a], kAxes[b]) > 0;
    });
    for (int d : accepted) {
      Port port;
      port.vertex = v;
      port.halfedge = h.idx();
      port.direction = d;
      port.order = int(set.ports.size() - before);
      port.kind = PortKind::Interior;
      if (boundary) {
        const bool first = i == 0 && cross2(right, kAxes[d]) == 0;
        const bool last = i + 1 == corners.size() && cross2(kAxes[d], left) == 0;
        port.kind = (first || last) ? PortKind::BoundaryTangent : PortKind::BoundaryInward;
      }
      set.ports.push_back(port);
    }
  }
  if (int(set.ports.size() - before) != expected) {
    ++set.countMismatches;
    set.mismatchedVertices.push_back(v);
  }
}

}  // namespace

PortSet computePorts(const TriMesh& mesh, const CrossField& field, const Parameterization& param) {
  PortSet set;
  for (const auto& s : field.singularities) {
    set.singularVertices.push_back(s.vertex);
    set.firstPort.push_back(int(set.ports.size()));
    addVertexPorts(mesh, param, s.vertex, s.valence, set);
  }
  // A connected component without any singularity (torus, cylinder, annulus): the paper treats one
  // regular vertex as a 4-port singularity. Per component: the interior vertex closest to its centroid.
  int components = 0;
  const std::vector<int> component = vertexComponents(mesh, &components);
  std::vector<char> hasSingularity(static_cast<size_t>(components), 0);
  for (const auto& s : field.singularities) hasSingularity[component[s.vertex]] = 1;
  std::vector<Vec3> centroid(static_cast<size_t>(components), Vec3(0, 0, 0));
  std::vector<double> count(static_cast<size_t>(components), 0.0);
  for (auto v : mesh.vertices()) {
    centroid[component[v.idx()]] += mesh.point(v);
    count[component[v.idx()]] += 1;
  }
  // A component with no interior vertex at all (a band of one row of quads between two rims: Blender's
  // open cylinder) takes its boundary vertex closest to the centroid instead, a regular one (3 ports):
  // its inward isoline crosses the band, and cut there the band is one disk with 4 corners.
  std::vector<int> chosen(static_cast<size_t>(components), -1), chosenOnBoundary(static_cast<size_t>(components), -1);
  std::vector<double> best(static_cast<size_t>(components), 1e300), bestOnBoundary = best;
  for (auto v : mesh.vertices()) {
    const int c = component[v.idx()];
    if (hasSingularity[c] || mesh.valence(v) == 0) continue;
    const double d = (mesh.point(v) - centroid[c] / count[c]).sqrnorm();
    int& pick = v.is_boundary() ? chosenOnBoundary[c] : chosen[c];
    double& bestSoFar = v.is_boundary() ? bestOnBoundary[c] : best[c];
    if (d < bestSoFar) {
      bestSoFar = d;
      pick = v.idx();
    }
  }
  for (int c = 0; c < components; ++c) {
    const bool onBoundary = chosen[c] < 0;
    const int v = onBoundary ? chosenOnBoundary[c] : chosen[c];
    if (v < 0) continue;
    set.forcedVertices.push_back(v);
    set.singularVertices.push_back(v);
    set.firstPort.push_back(int(set.ports.size()));
    addVertexPorts(mesh, param, v, onBoundary ? 3 : 4, set);
  }
  if (!set.forcedVertices.empty()) set.forcedVertex = set.forcedVertices.front();
  set.firstPort.push_back(int(set.ports.size()));
  return set;
}

}  // namespace quadmatch
