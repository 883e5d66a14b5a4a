#include "quadmatch/separatrices.h"

#include <array>

#include <algorithm>

namespace quadmatch {
namespace {

using OpenMesh::HalfedgeHandle;
using OpenMesh::VertexHandle;

const GridUV kAxes[4] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};

int sign128(__int128 x) { return x > 0 ? 1 : (x < 0 ? -1 : 0); }
GridUV sub(const GridUV& a, const GridUV& b) { return {a[0] - b[0], a[1] - b[1]}; }
__int128 cross2(const GridUV& a, const GridUV& b) { return __int128(a[0]) * b[1] - __int128(a[1]) * b[0]; }
__int128 dot2(const GridUV& a, const GridUV& b) { return __int128(a[0]) * b[0] + __int128(a[1]) * b[1]; }

/// Does the corner sector of h (from `right` CCW to `left`, half-open) contain direction d? With
/// `closed`, the left edge belongs to it too (the last face at a boundary vertex).
bool sectorContains(const GridUV& d, const GridUV& right, const GridUV& left, bool closed) {
  const __int128 r = cross2(right, d), l = cross2(d, left);
  return (r > 0 && l > 0) || (r == 0 && dot2(d, right) > 0) || (closed && l == 0 && dot2(d, left) > 0);
}

/// Straight line P -> T in parameter space, walked face by face.
class StraightTracer {
 public:
  StraightTracer(const TriMesh& mesh, const Parameterization& param, const std::vector<char>& singular)
      : mesh_(mesh), param_(param), singular_(singular) {}

  /// Starts at vertex `from` (whose uv in the chart of corner `corner` is P) towards T (same chart).
  /// `portDirection` (same chart): the port the line leaves from, to turn from it towards the target.
  bool trace(HalfedgeHandle corner, GridUV portDirection, GridUV target, int targetVertex, std::vector<Vec3>& points,
             std::vector<SurfacePoint>& path) {
    points.push_back(mesh_.point(mesh_.to_vertex_handle(corner)));
    path.push_back(SurfacePoint::atVertex(mesh_.to_vertex_handle(corner).idx()));
    GridUV T = target;
    const GridUV P = param_.cornerUV[corner.idx()];
    const int turn = sign128(cross2(portDirection, sub(T, P)));
    if (!pivot(corner, T, turn)) return fail(Failure::Pivot);
    for (int guard = 0; guard < int(mesh_.n_faces()) * 4 + 100; ++guard) {
      // In face(corner_), starting at its corner vertex P = cornerUV[corner_], leave through the
      // opposite edge or through the entry edge's successor.
      const HalfedgeHandle h0 = mesh_.halfedge_handle(mesh_.face_handle(corner_));
      HalfedgeHandle hs[3] = {h0, mesh_.next_halfedge_handle(h0), mesh_.next_halfedge_handle(mesh_.next_halfedge_handle(h0))};
      GridUV q[3];
      int o[3];
      for (int i = 0; i < 3; ++i) {
        q[i] = param_.cornerUV[hs[i].idx()];
        o[i] = sign128(orient2d(P_, T_, q[i]));
      }
      // Exit: the edge (i-1 -> i) whose endpoints are on opposite sides, ahead of P, and not the entry.
      int exit = -1;
      for (int i = 0; i < 3; ++i) {
        const int a = (i + 2) % 3;
        if (hs[i] == entry_) continue;
        if (onVertexOnly_ >= 0 && (mesh_.to_vertex_handle(hs[i]).idx() == onVertexOnly_ ||
                                   mesh_.to_vertex_handle(hs[a]).idx() == onVertexOnly_))
          continue;  // at a pivot vertex: leave through the opposite edge
        if (o[a] * o[i] < 0 || (o[a] == 0) != (o[i] == 0)) exit = i;
      }
      if (exit < 0) return fail(Failure::NoExit);
      {
        // The whole face beyond the target: the line went past it (a singularity inside the
        // triangle makes the straight line miss the far end).
        const __int128 reach = dot2(sub(T_, P_), sub(T_, P_));
        bool beyond = true;
        for (int i = 0; i < 3; ++i) beyond = beyond && dot2(sub(q[i], P_), sub(T_, P_)) > reach;
        if (beyond) return fail(Failure::MissedTarget);
      }
      const int a = (exit + 2) % 3, b = exit;
      // Through a vertex exactly?
      for (int c : {a, b})
        if (o[c] == 0) {
          const int v = mesh_.to_vertex_handle(hs[c]).idx();
          if (dot2(sub(q[c], P_), sub(T_, P_)) <= 0) return fail(Failure::Backward);
          if (v == targetVertex && q[c] == T_) {
            points.push_back(mesh_.point(VertexHandle(v)));
            path.push_back(SurfacePoint::atVertex(v));
            return true;
          }
          if (singular_[v]) return fail(Failure::Singularity);  // another singularity on the line
          points.push_back(mesh_.point(VertexHandle(v)));
          path.push_back(SurfacePoint::atVertex(v));
          if (!pivot(hs[c], T_)) return fail(Failure::Pivot);
          goto next;
        }
      {
        const __int128 oa = orient2d(P_, T_, q[a]), ob = orient2d(P_, T_, q[b]);
        const double t = double(oa) / double(oa - ob);
        const Vec3 pa = mesh_.point(mesh_.to_vertex_handle(hs[a])), pb = mesh_.point(mesh_.to_vertex_handle(hs[b]));
        points.push_back(pa + (pb - pa) * t);
        path.push_back(SurfacePoint::onHalfedge(mesh_, hs[b], t));
        const HalfedgeHandle across = mesh_.opposite_halfedge_handle(hs[exit]);
        if (mesh_.is_boundary(across)) return fail(Failure::Boundary);
        const Transition& tr = param_.transition[hs[exit].idx()];
        P_ = tr.apply(P_);
        T_ = tr.apply(T_);
        entry_ = across;
        corner_ = mesh_.next_halfedge_handle(across);  // any corner of the new face
        onVertexOnly_ = -1;
      }
    next:;
    }
    return fail(Failure::Guard);
  }

  enum class Failure { Pivot, NoExit, MissedTarget, Backward, Singularity, Boundary, Guard, Count };
  std::array<size_t, size_t(Failure::Count)> failures{};


 private:
  bool fail(Failure why) {
    ++failures[size_t(why)];
    return false;
  }

  /// At the vertex of `corner` (uv = cornerUV[corner] in its chart, T in the same chart): find the
  /// face around the vertex whose corner sector contains T - P (half-open), and start there.
  /// `turn` says which way round to look: +1 counter-clockwise, -1 clockwise (at a singularity the
  /// angles round the vertex do not sum to 360 degrees, so a direction is found at the right place
  /// only by turning from the port towards it), 0 either (a regular vertex: counter-clockwise first).
  bool pivot(HalfedgeHandle corner, GridUV T, int turn = 0) {
    if (startIfSectorContains(corner, T, false)) return true;
    if (turn >= 0) {
      HalfedgeHandle h = corner;
      Transition chart;  // from corner's chart into h's chart
      for (size_t guard = 0; guard < 256; ++guard) {
        const HalfedgeHandle opp = mesh_.opposite_halfedge_handle(h);
        if (mesh_.is_boundary(opp)) break;
        chart = param_.transition[h.idx()].compose(chart);
        h = mesh_.prev_halfedge_handle(opp);
        if (h == corner) return false;
        if (startIfSectorContains(h, chart.apply(T), false)) return true;
      }
      if (turn > 0) return false;
    }
    HalfedgeHandle h = corner;
    Transition chart;
    for (size_t guard = 0; guard < 256; ++guard) {
      const HalfedgeHandle out = mesh_.next_halfedge_handle(h);
      const HalfedgeHandle opp = mesh_.opposite_halfedge_handle(out);
      if (mesh_.is_boundary(opp)) return false;
      chart = param_.transition[out.idx()].compose(chart);
      h = opp;
      if (h == corner) return false;
      if (startIfSectorContains(h, chart.apply(T), true)) return true;
    }
    return false;
  }

  /// If the sector of corner h contains the direction to t (h's chart), make h the current corner.
  bool startIfSectorContains(HalfedgeHandle h, const GridUV& t, bool closed) {
    const GridUV p = param_.cornerUV[h.idx()];
    const GridUV right = sub(param_.cornerUV[mesh_.next_halfedge_handle(h).idx()], p);
    const GridUV left = sub(param_.cornerUV[mesh_.prev_halfedge_handle(h).idx()], p);
    if (!sectorContains(sub(t, p), right, left, closed)) return false;
    corner_ = h;
    P_ = p;
    T_ = t;
    entry_ = HalfedgeHandle();
    onVertexOnly_ = mesh_.to_vertex_handle(h).idx();
    return true;
  }

  const TriMesh& mesh_;
  const Parameterization& param_;
  const std::vector<char>& singular_;
  HalfedgeHandle corner_, entry_;
  GridUV P_{0, 0}, T_{0, 0};
  int onVertexOnly_ = -1;
};

}  // namespace

SeparatrixGeometry traceChosenSeparatrices(const TriMesh& mesh, const Parameterization& param, const PortSet& ports,
                                           const SingularityGraph& graph, const std::vector<int>& chosen,
                                           bool keepCurves) {
  SeparatrixGeometry geometry;
  std::vector<char> singular(mesh.n_vertices(), 0);
  for (int v : ports.singularVertices) singular[v] = 1;
  StraightTracer tracer(mesh, param, singular);
  LayoutCurve curve;  // reused when only the verdicts are kept
  for (int e : chosen) {
    const EdgeOrigin& origin = graph.origins[e];
    curve.points.clear();
    curve.path.clear();
    curve.edge = e;
    const SeparatrixTrace& base = graph.traces[origin.baseIsoline];
    if (origin.kind != EdgeOrigin::Triangle) {
      if (!keepCurves) continue;
      curve.points = base.polyline;
      curve.path = base.path;
      geometry.curves.push_back(std::move(curve));
      continue;
    }
    // The corner m of the triangle lies on the base isoline at progress lBase: in the last step that
    // starts at or before it (the steps' progress never decreases).
    const auto after = std::upper_bound(base.steps.begin(), base.steps.end(), origin.lBase,
                                        [](int64_t l, const TraceStep& s) { return l < s.progressIn; });
    const TraceStep* step = after == base.steps.begin() ? nullptr : &*(after - 1);
    const Port& port = ports.ports[origin.baseIsoline];
    const MatchingGraph::Edge& edge = graph.graph.edges[e];
    const int farPort = edge.u == origin.baseIsoline ? edge.v : edge.u;
    const int farVertex = graph.graph.ports[farPort].vertex;
    if (!step) {
      geometry.rejected.push_back(e);
      continue;
    }
    const GridUV start = param.cornerUV[port.halfedge];
    const GridUV d = rotateQuarter(kAxes[port.direction], step->chart.rotation);
    const GridUV startHere = step->chart.apply(start);
    const GridUV left = rotateQuarter(d, 1);
    const int64_t side = origin.farLeftOfBase ? 1 : -1;
    const GridUV targetHere{startHere[0] + origin.lBase * d[0] + side * origin.lHeight * left[0],
                            startHere[1] + origin.lBase * d[1] + side * origin.lHeight * left[1]};
    const GridUV target = step->chart.inverse().apply(targetHere);
    if (!tracer.trace(HalfedgeHandle(port.halfedge), kAxes[port.direction], target, farVertex, curve.points,
                      curve.path)) {
      geometry.rejected.push_back(e);
      continue;
    }
    if (keepCurves) geometry.curves.push_back(std::move(curve));
  }
  const char* names[] = {"no_start_sector", "no_exit", "missed_target", "backward", "singularity_on_line",
                         "boundary", "guard"};
  for (size_t k = 0; k < tracer.failures.size(); ++k)
    if (tracer.failures[k]) geometry.rejectedBecause[names[k]] = tracer.failures[k];
  return geometry;
}

std::vector<LayoutCurve> closedFeatureLoops(const TriMesh& mesh, const Features& features, const PortSet& ports) {
  std::vector<char> portVertex(mesh.n_vertices(), 0);
  for (const Port& port : ports.ports) portVertex[port.vertex] = 1;
  std::vector<int> sharpDegree(mesh.n_vertices(), 0);
  std::vector<char> onBoundary(mesh.n_vertices(), 0);
  for (auto e : mesh.edges()) {
    if (features.isSharpEdge[e.idx()]) ++sharpDegree[e.v0().idx()], ++sharpDegree[e.v1().idx()];
    if (e.is_boundary()) onBoundary[e.v0().idx()] = onBoundary[e.v1().idx()] = 1;
  }
  std::vector<LayoutCurve> loops;
  std::vector<char> visited(mesh.n_edges(), 0);
  for (auto seed : mesh.edges()) {
    if (!features.isSharpEdge[seed.idx()] || visited[seed.idx()]) continue;
    // Walk the chain of sharp edges from seed.v0() through seed until it closes or meets a vertex that
    // is not a plain loop vertex.
    LayoutCurve loop;
    loop.closed = true;
    bool simple = true;
    auto keep = [&](OpenMesh::SmartVertexHandle v) {
      if (portVertex[v.idx()] || sharpDegree[v.idx()] != 2 || onBoundary[v.idx()]) simple = false;
      loop.path.push_back(SurfacePoint::atVertex(v.idx()));
      loop.points.push_back(mesh.point(v));
    };
    const auto start = seed.v0();
    auto edge = seed;
    auto v = start;
    keep(v);
    while (true) {
      visited[edge.idx()] = 1;
      v = edge.v0() == v ? edge.v1() : edge.v0();
      keep(v);
      if (v == start || !simple) break;
      OpenMesh::SmartEdgeHandle next;
      for (auto e : v.edges())
        if (features.isSharpEdge[e.idx()] && e != edge) next = e;
      if (!next.is_valid() || visited[next.idx()]) {
        simple = false;
        break;
      }
      edge = next;
    }
    if (!simple || v != start) continue;  // (the rest of an open chain is walked from its own seeds)
    loop.edge = kFeatureLoopCurve - int(loops.size());
    loops.push_back(std::move(loop));
  }
  return loops;
}

}  // namespace quadmatch
