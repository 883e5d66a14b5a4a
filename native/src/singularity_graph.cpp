#include "quadmatch/singularity_graph.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <tuple>
#include <queue>
#include <set>
#include <unordered_map>

#include "quadmatch/errors.h"
#include "quadmatch/geometry.h"
#include "quadmatch/two_threads.h"

namespace quadmatch {
namespace {

using OpenMesh::FaceHandle;
using OpenMesh::HalfedgeHandle;
using OpenMesh::VertexHandle;

const GridUV kAxes[4] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};

int sign128(__int128 x) { return x > 0 ? 1 : (x < 0 ? -1 : 0); }

/// The traced line x_k = c + sigma*eps, travelling in direction s along coordinate 1-k, in the chart
/// of the current face. `start` is the start singularity expressed in the same chart.
struct LineState {
  int k = 0;
  int64_t c = 0;
  int sigma = 1;
  int s = 1;
  GridUV start{0, 0};

  void transform(const Transition& t) {
    GridUV point{0, 0};
    point[k] = c;
    const GridUV p = t.apply(point);
    GridUV perturb{0, 0}, dir{0, 0};
    perturb[k] = sigma;
    dir[1 - k] = s;
    const GridUV rp = rotateQuarter(perturb, t.rotation), rd = rotateQuarter(dir, t.rotation);
    k = rp[0] != 0 ? 0 : 1;
    c = p[k];
    sigma = int(rp[k]);
    s = int(rd[1 - k]);
    start = t.apply(start);
  }
  /// Exact progress (grid steps) of a point of the line.
  int64_t progress(const GridUV& p) const { return s * (p[1 - k] - start[1 - k]); }
  GridUV direction() const {
    GridUV d{0, 0};
    d[1 - k] = s;
    return d;
  }
};

struct Isoline {
  int port = -1, vertex = -1;
  LineState line;
  int face = -1;
  HalfedgeHandle entry;  ///< halfedge of `face` through which the line entered (invalid at the start)
  int64_t progress = 0;  ///< at the entry point
  int64_t lmax = 0;      ///< Lmax on the isoline's connected component (grid steps)
  int stalledSteps = 0;  ///< faces crossed in a row without progress
  IsolineStop stop = IsolineStop::Running;
  bool onFeature = true;
  Transition chart;  ///< start chart -> chart of `face`
  std::vector<Vec3> polyline;
  std::vector<SurfacePoint> path;
  std::vector<TraceStep> steps;
};

struct Segment {
  int iso;
  int next;  ///< the next segment in the same face and direction (-1: none)
  LineState line;
};

struct Hit {  // an intersection of two isolines
  int i, j;
  int64_t li, lj;        ///< exact progress of both at the point
  bool jLeftOfI, iLeftOfJ;
};

struct CandidateEdge {
  int base = -1, height = -1;  ///< isoline ids (-1 height for closed/virtual edges)
  int64_t lBase = 0, lHeight = 0;
  bool farLeftOfBase = false;   ///< the height's singularity is left of the base isoline
  bool baseLeftOfHeight = false;
  bool fixed = false;           ///< a closed separatrix along feature edges
};

}  // namespace

std::vector<char> singularityFreeWindow(const std::vector<WindowCandidate>& candidates) {
  std::vector<char> accepted(candidates.size(), 0);
  int64_t num[2] = {1, 1}, den[2] = {1, 1};  // per side (0 right, 1 left): tan of the window angle
  bool first[2] = {true, true};
  for (size_t k = 0; k < candidates.size(); ++k) {
    const auto& c = candidates[k];
    const int side = c.left ? 1 : 0;
    const __int128 lhs = __int128(c.lHeight) * den[side], rhs = __int128(num[side]) * c.lBase;
    if (!(lhs < rhs || (lhs == rhs && first[side] && c.lHeight == c.lBase))) continue;
    accepted[k] = 1;
    first[side] = false;
    num[side] = c.lHeight;
    den[side] = c.lBase;
  }
  return accepted;
}

std::array<int, 2> c1PortOffsets(const GridUV& di, const GridUV& dj, int64_t li, int64_t lj) {
  // s_j left of gamma_i iff cross(d_i, -d_j) > 0, and the other way round.
  const bool jLeftOfI = -(di[0] * dj[1] - di[1] * dj[0]) > 0;
  const bool iLeftOfJ = -(dj[0] * di[1] - dj[1] * di[0]) > 0;
  if (lj < li) return {0, jLeftOfI ? -1 : 1};
  return {iLeftOfJ ? -1 : 1, 0};
}

std::array<int, 2> hypotenusePortOffsets(const GridUV& di, const GridUV& dj, int64_t li, int64_t lj) {
  const GridUV h{li * di[0] - lj * dj[0], li * di[1] - lj * dj[1]};  // from s_i to s_j
  auto closest = [](const GridUV& axis, const GridUV& v) {
    int best = 0;
    __int128 bestDot = 0;
    for (int k = 0; k < 4; ++k) {  // k quarter turns CCW from the port's own axis
      const GridUV a = rotateQuarter(axis, k);
      const __int128 d = __int128(a[0]) * v[0] + __int128(a[1]) * v[1];
      if (k == 0 || d > bestDot) {
        bestDot = d;
        best = k;
      }
    }
    return best == 3 ? -1 : best;
  };
  return {closest(di, h), closest(dj, GridUV{-h[0], -h[1]})};
}

SingularityGraph buildSingularityGraph(const TriMesh& mesh, const Features& features, const Parameterization& param,
                                       const PortSet& portSet, const GraphOptions& options, const Context& context) {
  SingularityGraph result;
  const double unit = std::ldexp(1.0, param.gridBits);
  // Lmax per connected component: lmaxFactor diagonals of the part the isoline runs on. With the
  // mesh's diagonal, the isolines round a small separate part (a tetrahedron a thousandth of the
  // model across) wound round it thousands of times, each lap crossing all the others: 134 million
  // intersections and 10 GB once the spiral stop was lifted.
  int componentCount = 0;
  const std::vector<int> componentOf = vertexComponents(mesh, &componentCount);
  std::vector<double> componentDiagonal(size_t(componentCount), options.diagonal);
  if (componentCount > 1) {  // (one part: the mesh's own, exactly as before)
    componentDiagonal = componentDiagonals(mesh, componentOf, componentCount);
    for (double& d : componentDiagonal) d = std::min(d, options.diagonal);
  }
  auto lmaxAt = [&](int vertex) {
    // (Clamped: a huge lmax-factor overflowed to a negative Lmax, every isoline stopped at once.)
    const double steps = options.lmaxFactor * componentDiagonal[componentOf[vertex]] / param.h * unit;
    return steps < 0x1p60 ? int64_t(steps) : int64_t(1) << 60;
  };
  const int nPorts = int(portSet.ports.size());

  // Port -> its vertex's port range (for the b +- 1 neighbours).
  std::vector<int> portVertexSlot(static_cast<size_t>(nPorts), -1);
  for (size_t s = 0; s + 1 < portSet.firstPort.size(); ++s)
    for (int p = portSet.firstPort[s]; p < portSet.firstPort[s + 1]; ++p) portVertexSlot[p] = int(s);
  std::vector<char> hasPorts(mesh.n_vertices(), 0);
  for (int v : portSet.singularVertices) hasPorts[v] = 1;
  auto neighbourPort = [&](int p, int offset) {
    const int slot = portVertexSlot[p];
    const int first = portSet.firstPort[slot], count = portSet.firstPort[slot + 1] - first;
    const bool boundary = mesh.is_boundary(VertexHandle(portSet.ports[p].vertex));
    int local = p - first + offset;
    if (boundary) return (local < 0 || local >= count) ? -1 : first + local;
    return first + ((local % count) + count) % count;
  };

  // Graph ports: the real ones first (same ids), virtual ones appended.
  for (const Port& p : portSet.ports) {
    MatchingGraph::Port gp;
    gp.vertex = p.vertex;
    gp.index = p.order;
    result.graph.ports.push_back(gp);
  }

  // One isoline per port.
  std::vector<Isoline> isolines(static_cast<size_t>(nPorts));
  for (int p = 0; p < nPorts; ++p) {
    const Port& port = portSet.ports[p];
    Isoline& iso = isolines[p];
    iso.port = p;
    iso.vertex = port.vertex;
    iso.lmax = lmaxAt(port.vertex);
    iso.face = mesh.face_handle(HalfedgeHandle(port.halfedge)).idx();
    const GridUV d = kAxes[port.direction];
    iso.line.k = d[0] != 0 ? 1 : 0;  // moving along u keeps v constant
    iso.line.s = int(d[1 - iso.line.k]);
    iso.line.start = param.cornerUV[port.halfedge];
    iso.line.c = iso.line.start[iso.line.k];
    // Perturb to the counter-clockwise side of the port (its own face), except for the last tangent
    // port of a boundary vertex, whose face lies clockwise.
    const GridUV ccw = rotateQuarter(d, 1);
    iso.line.sigma = int(ccw[iso.line.k]);
    const bool lastTangent = port.kind == PortKind::BoundaryTangent && port.order > 0;
    if (lastTangent) iso.line.sigma = -iso.line.sigma;
    iso.polyline.push_back(mesh.point(VertexHandle(port.vertex)));
    iso.path.push_back(SurfacePoint::atVertex(port.vertex));
  }

  // The segments crossed so far, per face and per direction (k) in the order they were added: one
  // list threaded through one array (a vector per face cost an allocation for most of the faces
  // crossed); a line only meets the other direction's, so it walks only their list (the walk's cache
  // misses were a third of the graph's time on Cheese).
  std::vector<Segment> segments;
  std::vector<int> firstInFace(2 * mesh.n_faces(), -1), lastInFace(2 * mesh.n_faces(), -1);  // [2 f + k]
  std::vector<Hit> hits;
  // Spiral rule memory: where each pair of isolines (lower id in the high bits) last met. A hash map:
  // the ordered map's lookups were a fifth of the graph's time on Cheese (2.5 million meetings of 1.9
  // million pairs).
  std::unordered_map<uint64_t, std::pair<int64_t, int64_t>> lastMeeting;
  lastMeeting.reserve(64 * size_t(nPorts));  // (Cheese: 194 pairs per port, Fertility 57)
  std::vector<CandidateEdge> closedEdges;                                 // exact hits, boundary hits
  std::vector<std::pair<int, int>> closedPorts;                           // (port, port or virtual)

  using Event = std::pair<int64_t, int>;
  std::priority_queue<Event, std::vector<Event>, std::greater<Event>> heap;
  for (int p = 0; p < nPorts; ++p) heap.push({0, p});
  const double rho = options.rho;
  const size_t guardSteps = 50 * mesh.n_faces() + 1000;
  size_t steps = 0;

  auto spiralCheck = [&](int i, int j, int64_t li, int64_t lj) {
    if (rho <= 0) return;
    auto key = std::minmax(i, j);
    const int64_t a = i < j ? li : lj, b = i < j ? lj : li;
    const auto [it, first] =
        lastMeeting.try_emplace((uint64_t(uint32_t(key.first)) << 32) | uint32_t(key.second), a, b);
    bool havePrevious = !first;
    std::pair<int64_t, int64_t> previous{0, 0};
    if (havePrevious) {
      previous = it->second;
      it->second = {a, b};
    } else if (isolines[key.first].vertex == isolines[key.second].vertex) {
      // Adjacent ports of one singularity first meet at the singularity itself.
      havePrevious = neighbourPort(key.first, 1) == key.second || neighbourPort(key.first, -1) == key.second;
    }
    if (!havePrevious) return;
    const double da = std::abs(double(a - previous.first)), db = std::abs(double(b - previous.second));
    if (da > rho * db && isolines[key.first].stop == IsolineStop::Running) isolines[key.first].stop = IsolineStop::Spiral;
    else if (db > rho * da && isolines[key.second].stop == IsolineStop::Running)
      isolines[key.second].stop = IsolineStop::Spiral;
  };

  while (!heap.empty()) {
    auto [progressKey, id] = heap.top();
    heap.pop();
    Isoline& iso = isolines[id];
    if (iso.stop != IsolineStop::Running) continue;
    if (++steps > guardSteps || hits.size() > options.maxIntersections) {  // (a memory bound too)
      iso.stop = IsolineStop::Guard;
      continue;
    }
    if ((steps & 4095) == 0) context.checkCancelled();
    const FaceHandle f(iso.face);
    iso.steps.push_back({iso.face, iso.chart, iso.progress});
    HalfedgeHandle hs[3];
    hs[0] = mesh.halfedge_handle(f);
    hs[1] = mesh.next_halfedge_handle(hs[0]);
    hs[2] = mesh.next_halfedge_handle(hs[1]);
    GridUV q[3];
    int64_t phi[3];
    int sgn[3];
    for (int i = 0; i < 3; ++i) {
      q[i] = param.cornerUV[hs[i].idx()];
      phi[i] = q[i][iso.line.k] - iso.line.c;
      sgn[i] = phi[i] > 0 ? 1 : (phi[i] < 0 ? -1 : -iso.line.sigma);
    }
    // Exact hit of another singular vertex ahead on the unperturbed line: a closed separatrix.
    int hitCorner = -1;
    int64_t hitProgress = 0;
    int zeroCorners = 0;
    for (int i = 0; i < 3; ++i) {
      if (phi[i] != 0) continue;
      ++zeroCorners;
      const int w = mesh.to_vertex_handle(hs[i]).idx();
      if (!hasPorts[w]) continue;
      const int64_t lw = iso.line.progress(q[i]);
      if (lw < iso.progress || lw <= 0) continue;  // behind, or the start itself (a loop back to it counts)
      if (hitCorner < 0 || lw < hitProgress) {
        hitCorner = i;
        hitProgress = lw;
      }
    }
    // Exit edge: hs[i] runs from corner i-1 to corner i; it is crossed when their signs differ.
    int exitEdge = -1;
    if (!iso.entry.is_valid()) {
      for (int i = 0; i < 3; ++i)
        if (mesh.to_vertex_handle(hs[i]).idx() == iso.vertex) exitEdge = (i + 2) % 3;
    } else {
      for (int i = 0; i < 3; ++i)
        if (sgn[(i + 2) % 3] != sgn[i] && hs[i] != iso.entry) exitEdge = i;
    }
    if (exitEdge < 0 || sgn[(exitEdge + 2) % 3] == sgn[exitEdge]) {
      iso.stop = IsolineStop::Guard;  // cannot happen with exact data; stop instead of looping
      continue;
    }
    // Does the segment run along a feature edge?
    // (A face the line only touches at one vertex is part of a fan around a vertex on the line.)
    bool alongFeature = zeroCorners == 1;
    if (zeroCorners >= 2)
      for (int i = 0; i < 3; ++i)
        if (phi[i] == 0 && phi[(i + 2) % 3] == 0 && features.isFeatureEdge[mesh.edge_handle(hs[i]).idx()])
          alongFeature = true;
    if (!alongFeature) iso.onFeature = false;

    // Exit point and its progress.
    const int a = (exitEdge + 2) % 3, b = exitEdge;
    const long double t = (long double)phi[a] / (long double)(phi[a] - phi[b]);
    const int along = 1 - iso.line.k;
    const long double exitAlong = q[a][along] + t * (long double)(q[b][along] - q[a][along]);
    const int64_t exitProgress = int64_t(std::floor(iso.line.s * (exitAlong - iso.line.start[along])));
    {
      const Vec3 pa = mesh.point(mesh.to_vertex_handle(hs[a])), pb = mesh.point(mesh.to_vertex_handle(hs[b]));
      iso.polyline.push_back(pa + (pb - pa) * double(t));
      // hs[b] runs from corner a to corner b.
      iso.path.push_back(SurfacePoint::onHalfedge(mesh, hs[b], phi[a] == 0 ? 0.0 : (phi[b] == 0 ? 1.0 : double(t))));
    }

    // Intersections with the other segments in this face (perturbed crossing point inside the face).
    const int faceOrientation = sign128(orient2d(q[0], q[1], q[2])) >= 0 ? 1 : -1;
    for (int k = firstInFace[2 * f.idx() + 1 - iso.line.k]; k >= 0; k = segments[k].next) {
      const Segment& other = segments[k];
      GridUV p;
      p[iso.line.k] = iso.line.c;
      p[other.line.k] = other.line.c;
      const bool mineFirst = id < other.iso;  // the lower isoline id's perturbation dominates
      bool inside = true;
      for (int i = 0; i < 3 && inside; ++i) {
        const GridUV& u = q[(i + 2) % 3];
        const GridUV& v = q[i];
        int o = sign128(orient2d(u, v, p));
        if (o == 0) {
          const GridUV e{v[0] - u[0], v[1] - u[1]};
          auto term = [&](const LineState& l) {  // sign of sigma * cross(e, e_k)
            const int64_t cr = l.k == 0 ? -e[1] : e[0];
            return l.sigma * (cr > 0 ? 1 : (cr < 0 ? -1 : 0));
          };
          const LineState& first = mineFirst ? iso.line : other.line;
          const LineState& second = mineFirst ? other.line : iso.line;
          o = term(first);
          if (o == 0) o = term(second);
        }
        inside = o == faceOrientation;
      }
      if (!inside) continue;
      const int64_t li = iso.line.progress(p), lj = other.line.progress(p);
      if (li <= 0 || lj <= 0) continue;
      const GridUV di = iso.line.direction(), dj = other.line.direction();
      Hit hit;
      hit.i = id;
      hit.j = other.iso;
      hit.li = li;
      hit.lj = lj;
      // s_j is left of gamma_i iff cross(d_i, -d_j) > 0; s_i left of gamma_j iff cross(d_j, -d_i) > 0.
      hit.jLeftOfI = -(di[0] * dj[1] - di[1] * dj[0]) > 0;
      hit.iLeftOfJ = -(dj[0] * di[1] - dj[1] * di[0]) > 0;
      if (other.iso != id) hits.push_back(hit);
      spiralCheck(id, other.iso, li, lj);
    }
    segments.push_back({id, -1, iso.line});
    const int added = int(segments.size()) - 1;
    const int list = 2 * f.idx() + iso.line.k;
    (lastInFace[list] >= 0 ? segments[lastInFace[list]].next : firstInFace[list]) = added;
    lastInFace[list] = added;

    if (hitCorner >= 0 && hitProgress <= exitProgress + 1) {
      // Closed separatrix: find the port of w that points back along the line.
      const int w = mesh.to_vertex_handle(hs[hitCorner]).idx();
      const GridUV back{-iso.line.direction()[0], -iso.line.direction()[1]};
      int backPort = -1;
      {
        HalfedgeHandle h = hs[hitCorner];
        Transition toCorner;  // from this face's chart into the chart of face(h)
        for (size_t guard = 0; guard < 64 && backPort < 0; ++guard) {
          const GridUV dir = rotateQuarter(back, toCorner.rotation);
          for (int s = 0; s + 1 < int(portSet.firstPort.size()) && backPort < 0; ++s) {
            if (portSet.singularVertices[s] != w) continue;
            for (int p = portSet.firstPort[s]; p < portSet.firstPort[s + 1]; ++p)
              if (portSet.ports[p].halfedge == h.idx() && kAxes[portSet.ports[p].direction] == dir) backPort = p;
          }
          const HalfedgeHandle opp = mesh.opposite_halfedge_handle(h);
          if (mesh.is_boundary(opp)) break;
          toCorner = param.transition[h.idx()].compose(toCorner);
          h = mesh.prev_halfedge_handle(opp);
          if (h == hs[hitCorner]) break;
        }
        if (backPort < 0) {  // try the clockwise side too (boundary vertices)
          HalfedgeHandle g = hs[hitCorner];
          Transition toCorner2;
          for (size_t guard = 0; guard < 64 && backPort < 0; ++guard) {
            const HalfedgeHandle nextOut = mesh.next_halfedge_handle(g);
            const HalfedgeHandle opp = mesh.opposite_halfedge_handle(nextOut);
            if (mesh.is_boundary(opp)) break;
            toCorner2 = param.transition[nextOut.idx()].compose(toCorner2);
            g = opp;
            const GridUV dir = rotateQuarter(back, toCorner2.rotation);
            for (int s = 0; s + 1 < int(portSet.firstPort.size()) && backPort < 0; ++s) {
              if (portSet.singularVertices[s] != w) continue;
              for (int p = portSet.firstPort[s]; p < portSet.firstPort[s + 1]; ++p)
                if (portSet.ports[p].halfedge == g.idx() && kAxes[portSet.ports[p].direction] == dir) backPort = p;
            }
          }
        }
      }
      iso.polyline.back() = mesh.point(VertexHandle(w));
      iso.path.back() = SurfacePoint::atVertex(w);
      iso.progress = hitProgress;
      iso.stop = IsolineStop::Singularity;
      // Back into the port it left: no separatrix (it would be a loop, which no matching can use).
      // Only a parameterization folded round w gives one (Sharp sphere at 30 degrees).
      if (backPort >= 0 && backPort == iso.port) {
        ++result.loopSeparatrices;
      } else if (backPort >= 0) {
        CandidateEdge e;
        e.base = id;
        e.height = -1;
        e.lBase = hitProgress;
        e.lHeight = 0;
        e.fixed = iso.onFeature;
        closedEdges.push_back(e);
        closedPorts.push_back({iso.port, backPort});
      }
      continue;
    }

    const HalfedgeHandle exitHalfedge = hs[exitEdge];
    const HalfedgeHandle across = mesh.opposite_halfedge_handle(exitHalfedge);
    // A line that stops advancing (on CAD meshes it can go back and forth between faces that are
    // degenerate in uv) would cross the same faces until the step guard, each step scanning a
    // growing bucket: minutes instead of a second (Wheel, ABC 6). A fan around a vertex on the line
    // is the longest legitimate run without progress.
    iso.stalledSteps = exitProgress > iso.progress ? 0 : iso.stalledSteps + 1;
    iso.progress = std::max(exitProgress, iso.progress);
    if (iso.stalledSteps > 1024) {
      iso.stop = IsolineStop::Guard;
      continue;
    }
    if (mesh.is_boundary(across)) {
      iso.stop = IsolineStop::Boundary;
      CandidateEdge e;
      e.base = id;
      e.height = -1;
      e.lBase = iso.progress;
      closedEdges.push_back(e);
      closedPorts.push_back({iso.port, -1});  // virtual port
      continue;
    }
    // Not along a feature curve (a rim, a crease) all the way so far: such a line is a fixed curve of
    // every layout and ends at the next port on it, however long (Blender's open cylinder of 32 quads
    // round, laid out from its quads: its rim, 32 units round against an Lmax of 9, had no separatrix).
    if (iso.progress >= iso.lmax && !iso.onFeature) {
      iso.stop = IsolineStop::Lmax;
      continue;
    }
    iso.line.transform(param.transition[exitHalfedge.idx()]);
    iso.chart = param.transition[exitHalfedge.idx()].compose(iso.chart);
    iso.face = mesh.face_handle(across).idx();
    iso.entry = across;
    heap.push({iso.progress, id});
  }

  // Candidate edges from the intersections: per base isoline, the singularity-free window.
  std::vector<CandidateEdge> candidates;
  std::vector<std::array<int, 2>> candidatePorts;
  std::vector<std::array<int, 2>> twinConflicts;
  {
    std::vector<std::vector<std::pair<int, bool>>> asBase(static_cast<size_t>(nPorts));  // (hit index, flipped)
    for (size_t h = 0; h < hits.size(); ++h) {
      if (hits[h].li >= hits[h].lj) asBase[hits[h].i].push_back({int(h), false});
      if (hits[h].lj >= hits[h].li) asBase[hits[h].j].push_back({int(h), true});
    }
    std::map<std::pair<size_t, int>, int> edgeOfHitAndBase;
    for (int base = 0; base < nPorts; ++base) {
      if (portSet.ports[base].kind == PortKind::BoundaryTangent) continue;  // tangent isolines do not collect
      auto& list = asBase[base];
      auto baseLength = [&](const std::pair<int, bool>& x) { return x.second ? hits[x.first].lj : hits[x.first].li; };
      std::sort(list.begin(), list.end(), [&](const auto& x, const auto& y) { return baseLength(x) < baseLength(y); });
      std::vector<WindowCandidate> window;
      for (const auto& item : list) {
        const Hit& hit = hits[item.first];
        window.push_back({item.second ? hit.lj : hit.li, item.second ? hit.li : hit.lj,
                          item.second ? hit.iLeftOfJ : hit.jLeftOfI});
      }
      const std::vector<char> accepted = singularityFreeWindow(window);
      for (size_t w = 0; w < list.size(); ++w) {
        if (!accepted[w]) continue;
        const auto& item = list[w];
        const Hit& hit = hits[item.first];
        const int other = item.second ? hit.i : hit.j;
        const int64_t lb = window[w].lBase, lh = window[w].lHeight;
        const bool otherLeft = window[w].left;
        const bool baseLeftOfOther = item.second ? hit.jLeftOfI : hit.iLeftOfJ;
        // C1: the far end uses the port one quarter turn towards the base.
        const int farPort = neighbourPort(other, otherLeft ? -1 : 1);
        if (farPort < 0 || portSet.ports[farPort].vertex == portSet.ports[base].vertex) continue;
        // Nor ends one with a height at a port tangent to the boundary (paper 5: only the ports
        // pointing inside collect): its straight line would enter the corner obliquely and split its
        // quarter turn into two wedges (Beetle: a 20 degree one, a 3-corner patch).
        if (portSet.ports[farPort].kind == PortKind::BoundaryTangent && lh > 0) continue;
        CandidateEdge e;
        e.base = base;
        e.height = other;
        e.lBase = lb;
        e.lHeight = lh;
        e.farLeftOfBase = otherLeft;
        e.baseLeftOfHeight = baseLeftOfOther;
        edgeOfHitAndBase[{size_t(item.first), base}] = int(candidates.size());
        candidates.push_back(e);
        candidatePorts.push_back({base, farPort});
      }
    }
    // Equal legs: both edges of the hit exist; they are twins in conflict.
    for (size_t h = 0; h < hits.size(); ++h) {
      if (hits[h].li != hits[h].lj) continue;
      auto a = edgeOfHitAndBase.find({h, hits[h].i}), b = edgeOfHitAndBase.find({h, hits[h].j});
      if (a != edgeOfHitAndBase.end() && b != edgeOfHitAndBase.end()) twinConflicts.push_back({a->second, b->second});
    }
  }

  // Assemble the matching graph: closed/virtual edges, then the candidates. The same separatrix found
  // from both ends is merged; different separatrices between the same two ports (a closed one and an
  // L-shaped one going round another way) stay parallel edges, since which is cheaper depends on alpha.
  std::map<std::tuple<int, int, int, int64_t, int64_t>, int> edgeByGeometry;
  std::vector<int> candidateEdgeId(candidates.size(), -1);
  auto addEdge = [&](int u, int v, int64_t lb, int64_t lh, bool fixed, const EdgeOrigin& origin) {
    auto key = std::minmax(u, v);
    const auto geometry = std::make_tuple(key.first, key.second, int(origin.kind), lb, lh);
    auto it = edgeByGeometry.find(geometry);
    if (it != edgeByGeometry.end() && !result.graph.ports[v].isVirtual) {
      auto& existing = result.graph.edges[it->second];
      existing.fixed = existing.fixed || fixed;
      return it->second;
    }
    MatchingGraph::Edge e;
    e.u = u;
    e.v = v;
    e.lBase = double(lb) / unit;
    e.lHeight = double(lh) / unit;
    e.fixed = fixed;
    result.graph.edges.push_back(e);
    result.origins.push_back(origin);
    edgeByGeometry[geometry] = int(result.graph.edges.size()) - 1;
    return int(result.graph.edges.size()) - 1;
  };
  std::vector<int> closedEdgeId(closedEdges.size(), -1);
  for (size_t k = 0; k < closedEdges.size(); ++k) {
    auto [from, to] = closedPorts[k];
    const bool fixed = closedEdges[k].fixed;
    if (to == -1) {
      MatchingGraph::Port vp;
      vp.isVirtual = true;
      result.graph.ports.push_back(vp);
      to = int(result.graph.ports.size()) - 1;
      ++result.virtualPorts;
    }
    EdgeOrigin origin;
    origin.kind = result.graph.ports[to].isVirtual ? EdgeOrigin::Virtual : EdgeOrigin::Closed;
    origin.baseIsoline = closedEdges[k].base;
    origin.lBase = closedEdges[k].lBase;
    closedEdgeId[k] = addEdge(from, to, closedEdges[k].lBase, 0, fixed, origin);
  }
  for (size_t k = 0; k < candidates.size(); ++k) {
    EdgeOrigin origin;
    origin.kind = EdgeOrigin::Triangle;
    origin.baseIsoline = candidates[k].base;
    origin.lBase = candidates[k].lBase;
    origin.lHeight = candidates[k].lHeight;
    origin.farLeftOfBase = candidates[k].farLeftOfBase;
    candidateEdgeId[k] = addEdge(candidatePorts[k][0], candidatePorts[k][1], candidates[k].lBase,
                                 candidates[k].lHeight, false, origin);
  }

  // Conflicts: twins, and illegal crossings (Algorithm 1): at every intersection that produced an
  // edge, lay the triangles of the edges with a leg on either isoline into the local frame and mark
  // pairs whose bases are parallel and whose hypotenuses cross.
  const auto conflictStart = std::chrono::steady_clock::now();
  std::vector<std::pair<int, int>> conflicts;  // with repeats until sorted and made unique below
  for (auto [a, b] : twinConflicts)
    if (candidateEdgeId[a] != candidateEdgeId[b])
      conflicts.push_back(std::minmax(candidateEdgeId[a], candidateEdgeId[b]));
  {
    // Items: the triangle candidates, then the closed and boundary separatrices as degenerate
    // triangles (height 0: the hypotenuse is the base itself), which a triangle's hypotenuse can
    // cross illegally just as well.
    std::vector<CandidateEdge> items = candidates;
    std::vector<int> itemEdge(candidateEdgeId);
    for (size_t k = 0; k < closedEdges.size(); ++k) {
      items.push_back(closedEdges[k]);
      itemEdge.push_back(closedEdgeId[k]);
    }
    std::vector<std::vector<int>> legs(static_cast<size_t>(nPorts));  // item ids with a leg on an isoline
    for (size_t k = 0; k < items.size(); ++k) {
      legs[items[k].base].push_back(int(k));
      if (items[k].height >= 0) legs[items[k].height].push_back(int(k));
    }
    struct Tri {
      int edge;
      bool baseAlongX;
      std::array<int64_t, 2> p, q;  // hypotenuse
    };
    auto triangleOn = [&](int k, int isoId, bool isoIsX, int64_t offset, int64_t ySj) {
      // Frame: gamma_i along x (isoIsX) with progress L at x = L - offset; gamma_j along y from s_j at
      // (0, ySj) towards the origin.
      const CandidateEdge& e = items[k];
      const bool onBase = e.base == isoId;
      const int64_t legHere = onBase ? e.lBase : e.lHeight;  // progress of the right angle on this isoline
      const int64_t legAcross = onBase ? e.lHeight : e.lBase;
      const bool farLeft = onBase ? e.farLeftOfBase : e.baseLeftOfHeight;
      Tri t;
      t.edge = k;
      if (isoIsX) {
        const std::array<int64_t, 2> s{-offset, 0}, m{legHere - offset, 0};
        t.p = s;
        t.q = {m[0], farLeft ? legAcross : -legAcross};
        t.baseAlongX = onBase;
      } else {
        const int64_t sgn = ySj > 0 ? 1 : -1;
        const std::array<int64_t, 2> s{0, ySj}, m{0, ySj - sgn * legHere};
        // Travel direction -sgn e_y; its left is rot90(0, -sgn) = (sgn, 0).
        t.p = s;
        t.q = {farLeft ? sgn * legAcross : -sgn * legAcross, m[1]};
        t.baseAlongX = !onBase;
      }
      return t;
    };
    auto properCross = [](const Tri& a, const Tri& b) {
      auto orient = [](const std::array<int64_t, 2>& o, const std::array<int64_t, 2>& u,
                       const std::array<int64_t, 2>& v) {
        return sign128(__int128(u[0] - o[0]) * (v[1] - o[1]) - __int128(u[1] - o[1]) * (v[0] - o[0]));
      };
      const int o1 = orient(a.p, a.q, b.p), o2 = orient(a.p, a.q, b.q);
      const int o3 = orient(b.p, b.q, a.p), o4 = orient(b.p, b.q, a.q);
      return o1 * o2 < 0 && o3 * o4 < 0;
    };
    // Every other intersection on each core (they are independent), each with its own list. A pair
    // is found again at every intersection inside both triangles: the lists are made unique whenever
    // they have doubled (a flattened cup: 7 million conflicts, found so often that the lists grew
    // past 7 GB).
    std::vector<std::pair<int, int>> found[2];
    onTwoThreads([&](int part) {
      size_t uniqueAt = size_t(1) << 22;
      for (size_t h = size_t(part); h < hits.size(); h += 2) {
        if (found[part].size() > uniqueAt) {
          std::sort(found[part].begin(), found[part].end());
          found[part].erase(std::unique(found[part].begin(), found[part].end()), found[part].end());
          uniqueAt = std::max(uniqueAt, 2 * found[part].size());
        }
        const Hit& hit = hits[h];
        if (legs[hit.i].empty() || legs[hit.j].empty()) continue;
        const int64_t ySj = hit.jLeftOfI ? hit.lj : -hit.lj;
        std::vector<Tri> onI, onJ;
        // Only triangles whose leg on the isoline reaches the intersection can cross there.
        auto legLength = [&](int k, int isoId) {
          return items[k].base == isoId ? items[k].lBase : items[k].lHeight;
        };
        for (int k : legs[hit.i])
          if (legLength(k, hit.i) >= hit.li) onI.push_back(triangleOn(k, hit.i, true, hit.li, ySj));
        for (int k : legs[hit.j])
          if (legLength(k, hit.j) >= hit.lj) onJ.push_back(triangleOn(k, hit.j, false, hit.li, ySj));
        for (const Tri& a : onI)
          for (const Tri& b : onJ) {
            const int ea = itemEdge[a.edge], eb = itemEdge[b.edge];
            if (ea == eb || a.baseAlongX != b.baseAlongX) continue;
            if (properCross(a, b)) found[part].push_back(std::minmax(ea, eb));
          }
        if (part == 0 && (h & 1023) == 0) context.checkCancelled();  // the caller's thread only
      }
    });
    for (const auto& list : found) conflicts.insert(conflicts.end(), list.begin(), list.end());
  }
  std::sort(conflicts.begin(), conflicts.end());
  conflicts.erase(std::unique(conflicts.begin(), conflicts.end()), conflicts.end());
  for (const auto& [a, b] : conflicts) result.graph.conflicts.push_back({a, b});
  result.conflictsTimeS = std::chrono::duration<double>(std::chrono::steady_clock::now() - conflictStart).count();

  // Statistics and traces.
  double totalLength = 0;
  for (const Isoline& iso : isolines) {
    SeparatrixTrace trace;
    trace.port = iso.port;
    trace.stop = iso.stop;
    trace.length = double(iso.progress) / unit;
    trace.polyline = iso.polyline;
    trace.steps = iso.steps;
    trace.path = iso.path;
    totalLength += trace.length;
    switch (iso.stop) {
      case IsolineStop::Spiral: ++result.stoppedBySpiral; break;
      case IsolineStop::Lmax: ++result.stoppedByLmax; break;
      case IsolineStop::Boundary: ++result.stoppedAtBoundary; break;
      case IsolineStop::Singularity: ++result.stoppedAtSingularity; break;
      case IsolineStop::Guard: ++result.stoppedByGuard; break;
      default: break;
    }
    result.traces.push_back(std::move(trace));
  }
  result.averageSeparatrixLength = isolines.empty() ? 0.0 : totalLength / double(isolines.size());
  result.intersections = hits.size();
  for (const auto& e : result.graph.edges) result.fixedEdges += e.fixed;
  return result;
}

}  // namespace quadmatch
