#include "quadmatch/quad_input.h"

#include <algorithm>
#include <numeric>
#include <string>

#include "quadmatch/errors.h"

namespace quadmatch {
namespace {

using OpenMesh::HalfedgeHandle;
using OpenMesh::VertexHandle;

/// Grid steps per quad edge: local charts span [0,1]^2, so 2^30 leaves ample headroom in int64.
constexpr int kQuadGridBits = 30;

int quadOf(int face) { return face / 2; }

/// Quad edges leaving v (diagonals skipped), CCW.
std::vector<HalfedgeHandle> quadEdgesCCW(const TriMesh& mesh, const std::vector<char>& isDiagonal, VertexHandle v) {
  std::vector<HalfedgeHandle> out;
  for (auto h : mesh.voh_ccw_range(v))
    if (!isDiagonal[mesh.edge_handle(h).idx()]) out.push_back(h);
  return out;
}

int findRoot(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

}  // namespace

QuadStructure analyzeQuadStructure(const SurfaceMesh& surface) {
  const TriMesh& mesh = surface.mesh;
  QuadStructure q;
  q.isDiagonal.assign(mesh.n_edges(), 0);
  for (auto e : mesh.edges())
    if (!e.is_boundary() && quadOf(e.h0().face().idx()) == quadOf(e.h1().face().idx())) q.isDiagonal[e.idx()] = 1;
  q.quadValence.assign(mesh.n_vertices(), 0);
  for (const auto& quad : surface.quads)
    for (int v : quad) ++q.quadValence[v];
  for (auto v : mesh.vertices()) {
    const int regular = v.is_boundary() ? 2 : 4;
    if (q.quadValence[v.idx()] != regular) q.irregularVertices.push_back(v.idx());
  }

  // Separatrices: from every irregular vertex along every quad edge, straight on through regular
  // vertices (the edge two steps round), until an irregular vertex or the boundary. The walk is
  // reversible, so it cannot cycle without coming back to its (irregular) start.
  q.isBaseComplexEdge.assign(mesh.n_edges(), 0);
  for (auto e : mesh.edges())
    if (e.is_boundary()) q.isBaseComplexEdge[e.idx()] = 1;
  std::vector<char> walked(mesh.n_halfedges(), 0);
  for (int start : q.irregularVertices) {
    for (HalfedgeHandle h : quadEdgesCCW(mesh, q.isDiagonal, VertexHandle(start))) {
      if (walked[h.idx()]) continue;
      ++q.baseComplexSeparatrices;
      while (true) {
        walked[h.idx()] = 1;
        q.isBaseComplexEdge[mesh.edge_handle(h).idx()] = 1;
        const VertexHandle w = mesh.to_vertex_handle(h);
        if (mesh.is_boundary(w) || q.quadValence[w.idx()] != 4) break;
        const auto around = quadEdgesCCW(mesh, q.isDiagonal, w);
        const HalfedgeHandle back = mesh.opposite_halfedge_handle(h);
        size_t i = 0;
        while (around[i] != back) ++i;
        h = around[(i + 2) % around.size()];
      }
      walked[mesh.opposite_halfedge_handle(h).idx()] = 1;  // the same separatrix seen from its end
    }
  }

  // Patches: quads joined across edges that are not on a separatrix.
  const int nq = int(surface.quads.size());
  std::vector<int> parent(static_cast<size_t>(nq));
  std::iota(parent.begin(), parent.end(), 0);
  for (auto e : mesh.edges()) {
    if (e.is_boundary() || q.isBaseComplexEdge[e.idx()]) continue;
    const int a = findRoot(parent, quadOf(e.h0().face().idx())), b = findRoot(parent, quadOf(e.h1().face().idx()));
    if (a != b) parent[a] = b;
  }
  q.baseComplexPatchOfQuad.assign(static_cast<size_t>(nq), -1);
  std::vector<int> idOfRoot(static_cast<size_t>(nq), -1);
  for (int i = 0; i < nq; ++i) {
    int& id = idOfRoot[findRoot(parent, i)];
    if (id < 0) id = int(q.baseComplexPatches++);
    q.baseComplexPatchOfQuad[i] = id;
  }
  return q;
}

Parameterization quadParameterization(const SurfaceMesh& surface, const QuadStructure& quads,
                                      const FaceFrames& frames, const Features& features) {
  const TriMesh& mesh = surface.mesh;
  for (auto e : mesh.edges())
    if (features.isFeatureEdge[e.idx()] && quads.isDiagonal[e.idx()])
      throw InputError("sharp edge between vertices " + std::to_string(surface.vertexToInput[e.v0().idx()]) + " and " +
                       std::to_string(surface.vertexToInput[e.v1().idx()]) +
                       " is a diagonal of a quad, not a quad edge: only quad edges can be layout constraints");
  Parameterization param;
  param.gridBits = kQuadGridBits;
  const int64_t unit = int64_t(1) << kQuadGridBits;
  const GridUV square[4] = {{0, 0}, {unit, 0}, {unit, unit}, {0, unit}};
  double length = 0.0;
  size_t quadEdges = 0;
  for (auto e : mesh.edges())
    if (!quads.isDiagonal[e.idx()]) {
      length += mesh.calc_edge_length(e);
      ++quadEdges;
    }
  param.h = quadEdges ? length / double(quadEdges) : 1.0;

  auto uvOf = [&](int face, int vertex) {
    const auto& quad = surface.quads[quadOf(face)];
    for (int k = 0; k < 4; ++k)
      if (quad[k] == vertex) return square[k];
    throw SolverError("quad charts: vertex " + std::to_string(vertex) + " is not a corner of its quad");
  };
  param.cornerUV.assign(mesh.n_halfedges(), GridUV{0, 0});
  for (auto h : mesh.halfedges())
    if (!h.is_boundary()) param.cornerUV[h.idx()] = uvOf(h.face().idx(), h.to().idx());

  // Transitions: the rotation taking the shared edge's direction in one chart to that in the other.
  param.transition.assign(mesh.n_halfedges(), Transition{});
  param.isCutEdge.assign(mesh.n_edges(), 0);
  for (auto e : mesh.edges()) {
    if (e.is_boundary() || quads.isDiagonal[e.idx()]) continue;
    const auto h = e.h0(), o = e.h1();
    const GridUV a = param.cornerUV[h.prev().idx()], b = param.cornerUV[h.idx()];  // from, to in face(h)
    const GridUV a2 = param.cornerUV[o.idx()], b2 = param.cornerUV[o.prev().idx()];  // same points in face(o)
    const GridUV d{b[0] - a[0], b[1] - a[1]}, d2{b2[0] - a2[0], b2[1] - a2[1]};
    Transition t;
    while (t.rotation < 4 && rotateQuarter(d, t.rotation) != d2) ++t.rotation;
    if (t.rotation == 4) throw SolverError("quad charts: edge " + std::to_string(e.idx()) + " has no quarter-turn transition");
    const GridUV ra = rotateQuarter(a, t.rotation);
    t.translation = {a2[0] - ra[0], a2[1] - ra[1]};
    param.transition[h.idx()] = t;
    param.transition[o.idx()] = t.inverse();
    param.isCutEdge[e.idx()] = t.rotation != 0 || t.translation != GridUV{0, 0};
  }

  // The combed field: the world direction of +u in each triangle, in the face frame.
  param.combed.resize(mesh.n_faces());
  for (auto f : mesh.faces()) {
    const auto h0 = f.halfedge(), h1 = h0.next(), h2 = h1.next();
    const Vec3 p0 = mesh.point(h0.to()), p1 = mesh.point(h1.to()), p2 = mesh.point(h2.to());
    const GridUV& u0 = param.cornerUV[h0.idx()];
    const GridUV& u1 = param.cornerUV[h1.idx()];
    const GridUV& u2 = param.cornerUV[h2.idx()];
    const double a = double(u1[0] - u0[0]), b = double(u2[0] - u0[0]);
    const double c = double(u1[1] - u0[1]), d = double(u2[1] - u0[1]);
    const double det = a * d - b * c;
    // dp/du = ((p1 - p0) d - (p2 - p0) c) / det
    const Vec3 du = ((p1 - p0) * d - (p2 - p0) * c) / det;
    const Complex z = frames.coordinate(f.idx(), du);
    param.combed[f.idx()] = std::abs(z) > 0 ? z / std::abs(z) : Complex(1, 0);
  }

  param.isolineCoordinate.assign(mesh.n_edges(), -1);
  for (auto e : mesh.edges()) {
    if (!features.isFeatureEdge[e.idx()]) continue;
    const auto h = e.h0().is_boundary() ? e.h1() : e.h0();
    const GridUV& a = param.cornerUV[h.prev().idx()];
    const GridUV& b = param.cornerUV[h.idx()];
    param.isolineCoordinate[e.idx()] = a[0] == b[0] ? 0 : 1;
  }
  // Checks (the same as the Poisson stage's): exact by construction, kept as a guard.
  for (auto e : mesh.edges()) {
    if (e.is_boundary()) continue;
    const auto h = e.h0(), o = e.h1();
    const Transition& t = param.transition[h.idx()];
    const GridUV a = t.apply(param.cornerUV[h.idx()]), b = t.apply(param.cornerUV[h.prev().idx()]);
    if (a != param.cornerUV[o.prev().idx()] || b != param.cornerUV[o.idx()]) param.maxTransitionError = 1.0;
  }
  for (auto f : mesh.faces()) {
    const auto h0 = f.halfedge(), h1 = h0.next(), h2 = h1.next();
    if (orient2d(param.cornerUV[h0.idx()], param.cornerUV[h1.idx()], param.cornerUV[h2.idx()]) <= 0)
      ++param.flippedTriangles;
  }
  param.cutEdges = size_t(std::count(param.isCutEdge.begin(), param.isCutEdge.end(), 1));
  return param;
}

CrossField quadCrossField(const SurfaceMesh& surface, const QuadStructure& quads, const Parameterization& charts,
                          const Features& features) {
  const TriMesh& mesh = surface.mesh;
  CrossField field;
  field.direction = charts.combed;
  field.power.resize(mesh.n_faces());
  for (size_t f = 0; f < field.direction.size(); ++f) {
    const Complex z2 = field.direction[f] * field.direction[f];
    field.power[f] = z2 * z2;
  }
  field.constrained.assign(mesh.n_faces(), 0);
  for (auto e : mesh.edges())
    if (features.isFeatureEdge[e.idx()])
      for (auto h : {e.h0(), e.h1()})
        if (!h.is_boundary()) field.constrained[h.face().idx()] = 1;
  field.index4.assign(mesh.n_vertices(), 0);
  for (auto v : mesh.vertices()) {
    const int k = quads.quadValence[v.idx()];
    field.index4[v.idx()] = v.is_boundary() ? 2 - k : 4 - k;
    field.indexSum4 += field.index4[v.idx()];
  }
  for (int v : quads.irregularVertices) {
    Singularity s;
    s.vertex = v;
    s.index4 = field.index4[v];
    s.boundary = mesh.is_boundary(VertexHandle(v));
    s.valence = (s.boundary ? 3 : 4) - s.index4;
    field.singularities.push_back(s);
  }
  return field;
}

}  // namespace quadmatch
