#include "quadmatch/patch_layout.h"

#include <algorithm>
#include <functional>
#include <numeric>
#include <cmath>
#include <map>
#include <set>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseLU>
#include <Eigen/IterativeLinearSolvers>

#include "quadmatch/errors.h"
#include "quadmatch/geometry.h"
#include "quadmatch/two_threads.h"

namespace quadmatch {
namespace {

using OpenMesh::EdgeHandle;
using OpenMesh::FaceHandle;
using OpenMesh::HalfedgeHandle;
using OpenMesh::VertexHandle;

struct Node {
  int id;
  double x, y;
};

struct Polygon {
  std::vector<Node> nodes;
  std::vector<int> label;  ///< per edge (node i -> i+1): chord id in the face, or -1
};

/// Global vertices of the split mesh: the input's, points on edges, crossings and cell centres.
struct VertexRegistry {
  std::vector<Vec3> positions;
  std::map<std::pair<int, long long>, int> edgePoints;
  std::map<std::array<int, 3>, int> crossings;
  std::vector<int> selfCrossings;  ///< crossings of two chords of the same curve

  int add(const Vec3& p) {
    positions.push_back(p);
    return int(positions.size()) - 1;
  }
};

long long quantize(double t) { return std::llround(t * 1099511627776.0); }  // 2^40

/// Floater's mean-value embedding of one patch into the unit square: the boundary wedges go onto
/// the square's sides by arc length in the unfolded chart (corners onto the square's corners), the
/// interior wedges solve the mean-value system. Writes layout.patchUV for the patch's corners.
template <class Position>
void embedInSquare(const TriMesh& mesh, PatchLayout& layout, const std::vector<int>& faces,
                   const std::vector<HalfedgeHandle>& loop, const Position& position) {
  const double square[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  size_t first = 0;
  while (first < loop.size() && !layout.cornerOfHalfedge[loop[first].idx()]) ++first;
  if (first == loop.size()) return;
  // The patch's wedges, sorted: local index by binary search.
  std::vector<int> wedges;
  wedges.reserve(3 * faces.size());
  for (int f : faces)
    for (auto g : mesh.fh_range(FaceHandle(f))) wedges.push_back(layout.wedgeOfHalfedge[g.idx()]);
  std::sort(wedges.begin(), wedges.end());
  wedges.erase(std::unique(wedges.begin(), wedges.end()), wedges.end());
  auto localOf = [&](int wedge) { return int(std::lower_bound(wedges.begin(), wedges.end(), wedge) - wedges.begin()); };
  std::vector<std::array<double, 2>> fixedAt(wedges.size());
  std::vector<char> isFixed(wedges.size(), 0);
  int side = -1;
  std::vector<size_t> run;
  auto closeRun = [&]() {
    if (side < 0 || run.empty()) return;
    std::vector<double> length{0.0};
    for (size_t k = 1; k < run.size(); ++k) {
      const auto a = position(loop[run[k - 1]]), b = position(loop[run[k]]);
      length.push_back(length.back() + std::hypot(b[0] - a[0], b[1] - a[1]));
    }
    const double total = length.back() > 0 ? length.back() : 1.0;
    const auto& s0 = square[side % 4];
    const auto& s1 = square[(side + 1) % 4];
    for (size_t k = 0; k < run.size(); ++k) {
      const double t = length[k] / total;
      const int local = localOf(layout.wedgeOfHalfedge[loop[run[k]].idx()]);
      fixedAt[local] = {s0[0] + t * (s1[0] - s0[0]), s0[1] + t * (s1[1] - s0[1])};
      isFixed[local] = 1;
    }
  };
  for (size_t i = 0; i <= loop.size(); ++i) {
    const size_t idx = (first + i) % loop.size();
    if (layout.cornerOfHalfedge[loop[idx].idx()]) {
      if (!run.empty()) run.push_back(idx);  // the corner ends the previous side
      closeRun();
      ++side;
      run.assign(1, idx);
    } else {
      run.push_back(idx);
    }
  }
  // Interior wedges and their mean-value weights, tan(angle / 2) / length, with tan(angle / 2) =
  // |a x b| / (|a| |b| + a . b): positive, so with the square's convex boundary no triangle flips.
  std::vector<int> unknownOf(wedges.size(), -1);
  int n = 0;
  for (size_t k = 0; k < wedges.size(); ++k)
    if (!isFixed[k]) unknownOf[k] = n++;
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(size_t(9) * faces.size());
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n, 2);
  for (int f : faces)
    for (auto g : mesh.fh_range(FaceHandle(f))) {
      const int i = unknownOf[localOf(layout.wedgeOfHalfedge[g.idx()])];
      if (i < 0) continue;
      const auto xi = position(g);
      const HalfedgeHandle next = mesh.next_halfedge_handle(g), prev = mesh.prev_halfedge_handle(g);
      const auto xn = position(next), xp = position(prev);
      const double ax = xn[0] - xi[0], ay = xn[1] - xi[1], bx = xp[0] - xi[0], by = xp[1] - xi[1];
      const double la = std::hypot(ax, ay), lb = std::hypot(bx, by);
      const double sine = std::abs(ax * by - ay * bx), cosine = ax * bx + ay * by, denominator = la * lb + cosine;
      // (Degenerate corners, 0 or 180 degrees, get a small weight, as before.)
      const double halfTan = sine > 1e-9 * la * lb && denominator > 1e-12 * la * lb ? sine / denominator : 1e-3;
      for (const auto& [other, length] : {std::pair{next, la}, std::pair{prev, lb}}) {
        const double weight = halfTan / std::max(length, 1e-300);
        entries.emplace_back(i, i, weight);
        const int local = localOf(layout.wedgeOfHalfedge[other.idx()]);
        if (unknownOf[local] >= 0) {
          entries.emplace_back(i, unknownOf[local], -weight);
        } else {
          rhs(i, 0) += weight * fixedAt[local][0];
          rhs(i, 1) += weight * fixedAt[local][1];
        }
      }
    }
  Eigen::MatrixXd solution(n, 2);
  if (n > 0) {
    Eigen::SparseMatrix<double> system(n, n);
    system.setFromTriplets(entries.begin(), entries.end());
    // Iteratively from the current UVs (the projective map's, close already); a sparse LU where that
    // does not converge.
    Eigen::BiCGSTAB<Eigen::SparseMatrix<double>> iterative(system);
    iterative.setTolerance(1e-12);
    Eigen::MatrixXd start(n, 2);
    for (int f : faces)
      for (auto g : mesh.fh_range(FaceHandle(f)))
        if (const int u = unknownOf[localOf(layout.wedgeOfHalfedge[g.idx()])]; u >= 0)
          start.row(u) << layout.patchUV[g.idx()][0], layout.patchUV[g.idx()][1];
    bool solved = iterative.info() == Eigen::Success && start.allFinite();
    for (int c = 0; c < 2 && solved; ++c) {
      solution.col(c) = iterative.solveWithGuess(rhs.col(c), start.col(c));
      solved = iterative.info() == Eigen::Success && solution.col(c).allFinite();
    }
    if (!solved) {
      Eigen::SparseLU<Eigen::SparseMatrix<double>> lu(system);
      if (lu.info() != Eigen::Success) return;
      solution = lu.solve(rhs);
    }
  }
  for (int f : faces)
    for (auto g : mesh.fh_range(FaceHandle(f))) {
      const int local = localOf(layout.wedgeOfHalfedge[g.idx()]);
      const int u = unknownOf[local];
      layout.patchUV[g.idx()] = u >= 0 ? std::array<double, 2>{solution(u, 0), solution(u, 1)} : fixedAt[local];
    }
}

}  // namespace

std::vector<char> manifoldTriangles(const std::vector<std::array<int, 3>>& triangles, size_t vertexCount) {
  std::vector<char> keep(triangles.size(), 1);
  for (size_t t = 0; t < triangles.size(); ++t) {
    const auto& tri = triangles[t];
    const bool inRange = std::all_of(tri.begin(), tri.end(), [&](int v) { return v >= 0 && size_t(v) < vertexCount; });
    keep[t] = inRange && tri[0] != tri[1] && tri[1] != tri[2] && tri[2] != tri[0];
  }
  std::vector<int> starStart(vertexCount + 1), star;
  for (bool changed = true; changed;) {  // a triangle left out can split a fan elsewhere: again
    changed = false;
    std::fill(starStart.begin(), starStart.end(), 0);
    for (size_t t = 0; t < triangles.size(); ++t)
      if (keep[t])
        for (int v : triangles[t]) ++starStart[size_t(v) + 1];
    std::partial_sum(starStart.begin(), starStart.end(), starStart.begin());
    star.assign(size_t(starStart.back()), 0);
    std::vector<int> fill(starStart.begin(), starStart.end() - 1);
    for (size_t t = 0; t < triangles.size(); ++t)
      if (keep[t])
        for (int v : triangles[t]) star[size_t(fill[size_t(v)]++)] = int(t);
    std::vector<int> after, before, group, size;  // per triangle of a star (reused)
    for (size_t v = 0; v < vertexCount; ++v) {
      const int* begin = star.data() + starStart[v];
      const int n = starStart[v + 1] - starStart[v];
      if (n < 2) continue;  // (one triangle is one fan)
      // The vertices after and before v in each triangle of its star.
      after.resize(size_t(n));
      before.resize(size_t(n));
      for (int i = 0; i < n; ++i) {
        const auto& tri = triangles[size_t(begin[i])];
        const int k = tri[0] == int(v) ? 0 : tri[1] == int(v) ? 1 : 2;
        after[size_t(i)] = tri[size_t((k + 1) % 3)];
        before[size_t(i)] = tri[size_t((k + 2) % 3)];
      }
      bool repeated = false;  // a directed edge from v in two triangles: both left out
      for (int i = 0; i < n; ++i)
        for (int j = i + 1; j < n; ++j)
          if (after[size_t(i)] == after[size_t(j)]) {
            keep[size_t(begin[i])] = keep[size_t(begin[j])] = 0;
            repeated = true;
          }
      if (repeated) {
        changed = true;
        continue;
      }
      // Fans: triangles joined across their shared edges at v (labels spread to the smallest);
      // all but the largest left out.
      group.resize(size_t(n));
      std::iota(group.begin(), group.end(), 0);
      for (bool merged = true; merged;) {
        merged = false;
        for (int i = 0; i < n; ++i)
          for (int j = 0; j < n; ++j)
            if (after[size_t(i)] == before[size_t(j)] && group[size_t(i)] != group[size_t(j)]) {
              group[size_t(i)] = group[size_t(j)] = std::min(group[size_t(i)], group[size_t(j)]);
              merged = true;
            }
      }
      size.assign(size_t(n), 0);
      for (int i = 0; i < n; ++i) ++size[size_t(group[size_t(i)])];
      const int largest = int(std::max_element(size.begin(), size.end()) - size.begin());
      if (size[size_t(largest)] == n) continue;
      for (int i = 0; i < n; ++i)
        if (group[size_t(i)] != largest) keep[size_t(begin[i])] = 0;
      changed = true;
    }
  }
  return keep;
}

PatchLayout buildPatchLayout(const TriMesh& mesh, const Parameterization& param, const SeparatrixGeometry& curves,
                             const Context& context) {
  PatchLayout layout;
  VertexRegistry registry;
  for (auto v : mesh.vertices()) registry.add(mesh.point(v));
  size_t brokenSegments = 0;

  auto onEdge = [&](const SurfacePoint& p, EdgeHandle e, double& t) {
    if (p.vertex >= 0) {
      const auto h = mesh.halfedge_handle(e, 0);
      if (mesh.from_vertex_handle(h).idx() == p.vertex) return t = 0.0, true;
      if (mesh.to_vertex_handle(h).idx() == p.vertex) return t = 1.0, true;
      return false;
    }
    if (p.edge == e.idx()) return t = p.t, true;
    return false;
  };
  auto facesOf = [&](const SurfacePoint& p) {
    std::vector<int> faces;
    if (p.vertex >= 0) {
      for (auto f : mesh.vf_range(VertexHandle(p.vertex))) faces.push_back(f.idx());
    } else {
      const EdgeHandle e(p.edge);
      for (int k = 0; k < 2; ++k) {
        const auto h = mesh.halfedge_handle(e, k);
        if (!mesh.is_boundary(h)) faces.push_back(mesh.face_handle(h).idx());
      }
    }
    return faces;
  };
  auto edgesOf = [&](const SurfacePoint& p) {
    std::vector<int> edges;
    if (p.vertex >= 0) {
      for (auto e : mesh.ve_range(VertexHandle(p.vertex))) edges.push_back(e.idx());
    } else {
      edges.push_back(p.edge);
    }
    return edges;
  };

  // 1. Curve segments: along a mesh edge, or a chord through one face.
  std::vector<std::vector<double>> splits(mesh.n_edges());
  struct EdgeSegment {
    int edge;
    double t0, t1;
    int curve;
  };
  std::vector<EdgeSegment> edgeSegments;
  std::vector<std::vector<std::pair<SurfacePoint, SurfacePoint>>> chords(mesh.n_faces());
  std::vector<std::vector<int>> chordCurve(mesh.n_faces());  // graph edge of each chord
  for (const auto& curve : curves.curves) {
    for (const auto& p : curve.path)
      if (p.vertex < 0) splits[p.edge].push_back(p.t);
    for (size_t k = 0; k + 1 < curve.path.size(); ++k) {
      const SurfacePoint &p = curve.path[k], &q = curve.path[k + 1];
      if (p.sameAs(q)) continue;
      bool along = false;
      for (int e : edgesOf(p)) {
        double tp, tq;
        if (onEdge(p, EdgeHandle(e), tp) && onEdge(q, EdgeHandle(e), tq)) {
          edgeSegments.push_back({e, std::min(tp, tq), std::max(tp, tq), curve.edge});
          along = true;
          break;
        }
      }
      if (along) continue;
      const auto fp = facesOf(p), fq = facesOf(q);
      int face = -1;
      for (int f : fp)
        if (std::find(fq.begin(), fq.end(), f) != fq.end()) face = f;
      if (face < 0) {
        ++brokenSegments;
        continue;
      }
      chords[face].push_back({p, q});
      chordCurve[face].push_back(curve.edge);
    }
  }
  for (auto& s : splits) {
    std::sort(s.begin(), s.end());
    s.erase(std::unique(s.begin(), s.end(), [](double a, double b) { return std::abs(a - b) < 1e-12; }), s.end());
  }
  auto edgePointId = [&](int e, double t) {
    const auto key = std::make_pair(e, quantize(t));
    auto it = registry.edgePoints.find(key);
    if (it != registry.edgePoints.end()) return it->second;
    SurfacePoint sp{-1, e, t};
    const int id = registry.add(sp.position(mesh));
    registry.edgePoints[key] = id;
    return id;
  };
  auto pointId = [&](const SurfacePoint& p) { return p.vertex >= 0 ? p.vertex : edgePointId(p.edge, p.t); };

  // Layout edges as vertex-id pairs, with the graph edge they belong to.
  struct LayoutPair {
    int a, b, curve;
  };
  std::vector<LayoutPair> layoutPairs;  // in order: a pair given twice keeps its last curve
  auto addLayout = [&](int a, int b, int curve) { layoutPairs.push_back({a, b, curve}); };
  for (const auto& seg : edgeSegments) {
    const auto h = mesh.halfedge_handle(EdgeHandle(seg.edge), 0);
    std::vector<std::pair<double, int>> along{{0.0, mesh.from_vertex_handle(h).idx()}, {1.0, mesh.to_vertex_handle(h).idx()}};
    for (double t : splits[seg.edge]) along.push_back({t, edgePointId(seg.edge, t)});
    std::sort(along.begin(), along.end());
    for (size_t k = 0; k + 1 < along.size(); ++k)
      if (along[k].first >= seg.t0 - 1e-12 && along[k + 1].first <= seg.t1 + 1e-12)
        addLayout(along[k].second, along[k + 1].second, seg.curve);
  }

  // 2. Per face: split the triangle into convex cells along its chords; fan-triangulate the cells.
  std::vector<std::array<int, 3>> triangles;
  std::vector<int> triangleFace;
  std::vector<std::array<std::array<double, 2>, 3>> triangleUV;  // its corners' uv in its face's chart
  for (auto f : mesh.faces()) {
    const auto h0 = f.halfedge();
    if (chords[f.idx()].empty() && splits[h0.edge().idx()].empty() && splits[h0.next().edge().idx()].empty() &&
        splits[h0.prev().edge().idx()].empty()) {
      // Most faces: no curve through them or their edges, the triangle as it is.
      const auto h1 = h0.next(), h2 = h1.next();
      auto cornerUnits = [&](HalfedgeHandle h) {
        return std::array<double, 2>{param.toUnits(param.cornerUV[h.idx()][0]), param.toUnits(param.cornerUV[h.idx()][1])};
      };
      triangles.push_back({h0.from().idx(), h0.to().idx(), h1.to().idx()});
      triangleUV.push_back({cornerUnits(h2), cornerUnits(h0), cornerUnits(h1)});
      triangleFace.push_back(f.idx());
      continue;
    }
    const Vec3 origin = mesh.point(h0.from());
    const Vec3 n = mesh.calc_face_normal(f);
    const Vec3 e1 = (mesh.point(h0.to()) - origin).normalized();
    const Vec3 e2 = cross(n, e1);
    auto to2d = [&](const Vec3& p) { return std::array<double, 2>{dot(p - origin, e1), dot(p - origin, e2)}; };
    // Affine map from the face's plane to its chart.
    std::array<double, 2> c2[3], uv[3];
    HalfedgeHandle hs[3] = {h0, h0.next(), h0.next().next()};
    for (int i = 0; i < 3; ++i) {
      c2[i] = to2d(mesh.point(mesh.to_vertex_handle(hs[i])));
      uv[i] = {param.toUnits(param.cornerUV[hs[i].idx()][0]), param.toUnits(param.cornerUV[hs[i].idx()][1])};
    }
    const double a11 = c2[1][0] - c2[0][0], a12 = c2[2][0] - c2[0][0], a21 = c2[1][1] - c2[0][1], a22 = c2[2][1] - c2[0][1];
    const double det = a11 * a22 - a12 * a21;
    auto uvAt = [&](double x, double y) {
      const double dx = x - c2[0][0], dy = y - c2[0][1];
      const double b1 = (a22 * dx - a12 * dy) / det, b2 = (-a21 * dx + a11 * dy) / det;
      return std::array<double, 2>{uv[0][0] + b1 * (uv[1][0] - uv[0][0]) + b2 * (uv[2][0] - uv[0][0]),
                                   uv[0][1] + b1 * (uv[1][1] - uv[0][1]) + b2 * (uv[2][1] - uv[0][1])};
    };
    auto node = [&](int id) {
      const auto p = to2d(registry.positions[id]);
      return Node{id, p[0], p[1]};
    };
    Polygon boundary;
    for (auto h : f.halfedges()) {
      boundary.nodes.push_back(node(h.from().idx()));
      boundary.label.push_back(-1);
      const auto e = h.edge();
      const bool forward = mesh.halfedge_handle(e, 0) == h;
      std::vector<double> ts = splits[e.idx()];
      if (!forward) std::reverse(ts.begin(), ts.end());
      for (double t : ts) {
        boundary.nodes.push_back(node(edgePointId(e.idx(), t)));
        boundary.label.push_back(-1);
      }
    }
    double scale = 0;
    for (const auto& nd : boundary.nodes) scale = std::max(scale, std::abs(nd.x) + std::abs(nd.y));
    std::vector<Polygon> cells{boundary};
    for (size_t c = 0; c < chords[f.idx()].size(); ++c) {
      const Node A = node(pointId(chords[f.idx()][c].first)), B = node(pointId(chords[f.idx()][c].second));
      // A node is on the chord's line within 1e-12 of the face's size. The side test's cross product
      // is that distance times the chord's length: a chord that cuts a corner a few 1e-9 across (a
      // curve passing a vertex) must still split it off, or the patches leak round the vertex.
      const double tolerance = 1e-12 * scale * std::hypot(B.x - A.x, B.y - A.y);
      std::vector<Polygon> next;
      for (const Polygon& poly : cells) {
        const size_t m = poly.nodes.size();
        std::vector<int> side(m);
        bool pos = false, neg = false;
        for (size_t i = 0; i < m; ++i) {
          const Node& p = poly.nodes[i];
          double s = (B.x - A.x) * (p.y - A.y) - (B.y - A.y) * (p.x - A.x);
          if (p.id == A.id || p.id == B.id) s = 0;
          side[i] = s > tolerance ? 1 : (s < -tolerance ? -1 : 0);
          pos = pos || side[i] > 0;
          neg = neg || side[i] < 0;
        }
        if (!pos || !neg) {
          next.push_back(poly);
          continue;
        }
        Polygon left, right;
        std::vector<int> cut;  // the nodes on the chord line
        auto push = [](Polygon& p, const Node& nd, int label) {
          p.nodes.push_back(nd);
          p.label.push_back(label);
        };
        for (size_t i = 0; i < m; ++i) {
          const Node& p = poly.nodes[i];
          const Node& q = poly.nodes[(i + 1) % m];
          const int lab = poly.label[i];
          if (side[i] >= 0) push(left, p, side[i] == 0 ? int(c) : lab);
          if (side[i] <= 0) push(right, p, side[i] == 0 ? int(c) : lab);
          if (side[i] == 0) {
            // A node on the line: edge labels continue from it on both sides.
            left.label.back() = side[(i + 1) % m] >= 0 ? lab : int(c);
            right.label.back() = side[(i + 1) % m] <= 0 ? lab : int(c);
            cut.push_back(p.id);
          }
          if (side[i] * side[(i + 1) % m] < 0) {
            // The chord crosses this polygon edge: a crossing with chord `lab` (or the boundary).
            const double sp = (B.x - A.x) * (p.y - A.y) - (B.y - A.y) * (p.x - A.x);
            const double sq = (B.x - A.x) * (q.y - A.y) - (B.y - A.y) * (q.x - A.x);
            const double t = sp / (sp - sq);
            const double x = p.x + t * (q.x - p.x), y = p.y + t * (q.y - p.y);
            const std::array<int, 3> key{f.idx(), std::min(lab, int(c)), std::max(lab, int(c))};
            int id;
            auto it = registry.crossings.find(key);
            if (lab >= 0 && it != registry.crossings.end()) id = it->second;
            else {
              id = registry.add(origin + e1 * x + e2 * y);
              if (lab >= 0) registry.crossings[key] = id;
              if (lab >= 0 && chordCurve[f.idx()][lab] == chordCurve[f.idx()][c]) registry.selfCrossings.push_back(id);
            }
            if (lab < 0) ++brokenSegments;  // a chord end that is not a boundary node: inconsistent input
            const Node X{id, x, y};
            cut.push_back(id);
            if (side[i] > 0) {
              push(left, X, int(c));
              push(right, X, lab);
            } else {
              push(right, X, int(c));
              push(left, X, lab);
            }
          }
        }
        if (cut.size() == 2) addLayout(cut[0], cut[1], chordCurve[f.idx()][c]);
        else ++brokenSegments;
        next.push_back(left);
        next.push_back(right);
      }
      cells = std::move(next);
    }
    for (const Polygon& poly : cells) {
      for (size_t i = 0; i < poly.nodes.size(); ++i)
        if (poly.label[i] >= 0)
          addLayout(poly.nodes[i].id, poly.nodes[(i + 1) % poly.nodes.size()].id, chordCurve[f.idx()][poly.label[i]]);
      std::vector<std::array<double, 2>> nodeUV;
      for (const Node& nd : poly.nodes) nodeUV.push_back(uvAt(nd.x, nd.y));
      if (poly.nodes.size() == 3) {
        triangles.push_back({poly.nodes[0].id, poly.nodes[1].id, poly.nodes[2].id});
        triangleUV.push_back({nodeUV[0], nodeUV[1], nodeUV[2]});
        triangleFace.push_back(f.idx());
        continue;
      }
      double cx = 0, cy = 0;
      for (const Node& nd : poly.nodes) {
        cx += nd.x;
        cy += nd.y;
      }
      cx /= double(poly.nodes.size());
      cy /= double(poly.nodes.size());
      const int centre = registry.add(origin + e1 * cx + e2 * cy);
      const std::array<double, 2> centreUV = uvAt(cx, cy);
      for (size_t i = 0; i < poly.nodes.size(); ++i) {
        const size_t j = (i + 1) % poly.nodes.size();
        triangles.push_back({centre, poly.nodes[i].id, poly.nodes[j].id});
        triangleUV.push_back({centreUV, nodeUV[i], nodeUV[j]});
        triangleFace.push_back(f.idx());
      }
    }
  }
  context.checkCancelled();

  // 3. The split mesh.
  // Sized up front (edges by Euler's formula, with room for boundaries and handles): no property
  // array grows while the faces are added.
  layout.mesh.reserve(registry.positions.size(), registry.positions.size() + triangles.size() + 64, triangles.size());
  for (const Vec3& p : registry.positions) layout.mesh.add_vertex(p);
  size_t failedFaces = 0;
  std::vector<int> outFaceTriangle;  // the triangle each face of the split mesh was made from
  const std::vector<char> manifold = manifoldTriangles(triangles, registry.positions.size());
  for (size_t t = 0; t < triangles.size(); ++t) {
    if (!manifold[t]) {
      ++failedFaces;
      continue;
    }
    const auto& tri = triangles[t];
    auto fh = layout.mesh.add_face(VertexHandle(tri[0]), VertexHandle(tri[1]), VertexHandle(tri[2]));
    if (!fh.is_valid()) {
      ++failedFaces;
      continue;
    }
    layout.originalFace.push_back(triangleFace[t]);
    outFaceTriangle.push_back(int(t));
  }
  auto& out = layout.mesh;
  // The curve of each split-mesh edge (-1: none, -2: a boundary edge on no curve), found from the
  // pairs' halfedges rather than a lookup per edge.
  std::vector<int> curveOfEdge(out.n_edges(), -1);
  for (const auto& pair : layoutPairs) {
    const auto h = out.find_halfedge(VertexHandle(pair.a), VertexHandle(pair.b));
    if (h.is_valid()) curveOfEdge[out.edge_handle(h).idx()] = pair.curve;
  }
  layout.isLayoutEdge.assign(out.n_edges(), 0);
  for (auto e : out.edges()) {
    if (curveOfEdge[e.idx()] == -1 && e.is_boundary()) curveOfEdge[e.idx()] = -2;
    layout.isLayoutEdge[e.idx()] = curveOfEdge[e.idx()] != -1;
  }
  layout.cornerUV.assign(out.n_halfedges(), {0.0, 0.0});
  for (auto h : out.halfedges())
    if (!h.is_boundary()) {
      const int t = outFaceTriangle[h.face().idx()];
      const int k = triangles[t][0] == h.to().idx() ? 0 : (triangles[t][1] == h.to().idx() ? 1 : 2);
      layout.cornerUV[h.idx()] = triangleUV[t][k];
    }

  // 4. Patches: faces connected across non-layout edges.
  layout.patchOfFace.assign(out.n_faces(), -1);
  for (auto seed : out.faces()) {
    if (layout.patchOfFace[seed.idx()] >= 0) continue;
    const int id = int(layout.patches++);
    std::vector<int> stack{seed.idx()};
    layout.patchOfFace[seed.idx()] = id;
    while (!stack.empty()) {
      const auto f = FaceHandle(stack.back());
      stack.pop_back();
      for (auto h : out.fh_range(f)) {
        if (layout.isLayoutEdge[out.edge_handle(h).idx()]) continue;
        const int g = out.opposite_face_handle(h).idx();
        if (layout.patchOfFace[g] < 0) {
          layout.patchOfFace[g] = id;
          stack.push_back(g);
        }
      }
    }
  }

  // 5. Validation: disk topology and four corners of about 90 degrees in parameter space, counted on
  // the patch cut open along the layout: a patch may meet itself across a layout edge (a torus cut
  // along two loops), so its vertices are wedges (corner fans between layout edges) and a layout
  // edge counts once per side.
  std::vector<long> patchV(layout.patches, 0), patchE(layout.patches, 0), patchF(layout.patches, 0);
  for (auto f : out.faces()) ++patchF[layout.patchOfFace[f.idx()]];
  for (auto e : out.edges()) {
    const bool cut = layout.isLayoutEdge[e.idx()];
    if (!cut) {
      ++patchE[layout.patchOfFace[e.h0().face().idx()]];
      continue;
    }
    for (auto h : {e.h0(), e.h1()})
      if (!h.is_boundary()) ++patchE[layout.patchOfFace[h.face().idx()]];
  }
  // Corners (incoming halfedges) joined across non-layout edges: each class is one wedge.
  // Each corner links to at most one corner on either side of it around its vertex.
  std::vector<int> wedgeOf(out.n_halfedges(), -1);
  std::vector<int> linkAcross(out.n_halfedges(), -1), linkBack(out.n_halfedges(), -1);
  for (auto h : out.halfedges()) {
    if (h.is_boundary()) continue;
    const auto spoke = h.next();  // leaves to(h), shared with the corner of the face across it
    if (!layout.isLayoutEdge[out.edge_handle(spoke).idx()] && !spoke.opp().is_boundary()) {
      linkAcross[h.idx()] = spoke.opp().idx();
      linkBack[spoke.opp().idx()] = h.idx();
    }
  }
  // A wedge is a patch corner when its two sides belong to different curves (a crossing, a curve
  // ending on another or on the boundary) or when a curve ends at its vertex (a singularity): the
  // combinatorial definition of a quad layout's corners. Its uv angle measures how distorted it is.
  // Also a corner: where a curve crosses itself (a long separatrix winding round a tube meets its own
  // earlier part), which has the same curve on all four sides: inside a face, or at a point its path
  // visits twice.
  std::vector<char> isCurveEnd(out.n_vertices(), 0), isSelfCrossing(out.n_vertices(), 0);
  for (int id : registry.selfCrossings) isSelfCrossing[id] = 1;
  std::vector<int> pathPoints;
  for (const auto& curve : curves.curves)
    if (!curve.path.empty()) {
      if (!curve.closed) {
        isCurveEnd[pointId(curve.path.front())] = 1;
        isCurveEnd[pointId(curve.path.back())] = 1;
      }
      pathPoints.clear();
      for (size_t k = 1; k + 1 < curve.path.size(); ++k) {
        const int id = pointId(curve.path[k]);
        if (pathPoints.empty() || pathPoints.back() != id) pathPoints.push_back(id);  // once per visit
      }
      std::sort(pathPoints.begin(), pathPoints.end());
      for (size_t k = 1; k < pathPoints.size(); ++k)
        if (pathPoints[k] == pathPoints[k - 1]) isSelfCrossing[pathPoints[k]] = 1;
    }
  layout.selfCrossings = size_t(std::count(isSelfCrossing.begin(), isSelfCrossing.end(), 1));
  // Each corner's uv angle (an atan2 per halfedge: the costly part of the wedges, on both cores).
  std::vector<double> cornerAngleUV(out.n_halfedges(), 0.0);
  onTwoThreads([&](int part) {
    const size_t n = out.n_halfedges(), from = part == 0 ? 0 : n / 2, to = part == 0 ? n / 2 : n;
    for (size_t k = from; k < to; ++k) {
      const auto h = OpenMesh::HalfedgeHandle(int(k));
      if (out.is_boundary(h)) continue;
      const auto& p = layout.cornerUV[k];
      const auto& a = layout.cornerUV[out.next_halfedge_handle(h).idx()];
      const auto& b = layout.cornerUV[out.prev_halfedge_handle(h).idx()];
      const double ax = a[0] - p[0], ay = a[1] - p[1], bx = b[0] - p[0], by = b[1] - p[1];
      cornerAngleUV[k] = signedAngle(ax, ay, bx, by);
    }
  });
  std::vector<double> wedgeAngle;
  std::vector<int> wedgePatch;
  std::vector<char> wedgeOnLayout, wedgeIsCorner;
  std::vector<int> stack, sides;
  for (auto seed : out.halfedges()) {
    if (seed.is_boundary() || wedgeOf[seed.idx()] >= 0) continue;
    const int w = int(wedgeAngle.size());
    wedgeAngle.push_back(0.0);
    wedgePatch.push_back(layout.patchOfFace[seed.face().idx()]);
    bool onLayout = false;
    for (auto e : seed.to().edges()) onLayout = onLayout || layout.isLayoutEdge[e.idx()];
    wedgeOnLayout.push_back(onLayout);
    stack.assign(1, seed.idx());
    sides.clear();
    wedgeOf[seed.idx()] = w;
    while (!stack.empty()) {
      const auto h = OpenMesh::HalfedgeHandle(stack.back());
      stack.pop_back();
      for (auto spoke : {out.edge_handle(h), out.edge_handle(out.next_halfedge_handle(h))})
        if (layout.isLayoutEdge[spoke.idx()]) sides.push_back(curveOfEdge[spoke.idx()]);
      wedgeAngle[w] += cornerAngleUV[h.idx()];
      for (int g : {linkAcross[h.idx()], linkBack[h.idx()]})
        if (g >= 0 && wedgeOf[g] < 0) {
          wedgeOf[g] = w;
          stack.push_back(g);
        }
    }
    const bool differentSides = std::any_of(sides.begin(), sides.end(), [&](int c) { return c != sides.front(); });
    wedgeIsCorner.push_back(onLayout &&
                            (differentSides || isCurveEnd[seed.to().idx()] || isSelfCrossing[seed.to().idx()]));
  }
  layout.wedgeOfHalfedge = wedgeOf;
  layout.cornerOfHalfedge.assign(out.n_halfedges(), 0);
  for (auto h : out.halfedges())
    if (!h.is_boundary()) layout.cornerOfHalfedge[h.idx()] = wedgeIsCorner[wedgeOf[h.idx()]];
  std::vector<std::vector<double>> cornerAngleOfPatch(layout.patches);
  std::vector<int> kinks(layout.patches, 0);
  for (size_t w = 0; w < wedgeAngle.size(); ++w) {
    ++patchV[wedgePatch[w]];
    if (wedgeIsCorner[w]) cornerAngleOfPatch[wedgePatch[w]].push_back(wedgeAngle[w]);
    else if (wedgeOnLayout[w] && std::abs(wedgeAngle[w] - M_PI) > M_PI / 4) ++kinks[wedgePatch[w]];
  }
  std::vector<double> cornerAngles;
  std::vector<char> badPatch(layout.patches, 0), flawedPatch(layout.patches, 0);
  for (size_t p = 0; p < layout.patches; ++p) {
    const long euler = patchV[p] - patchE[p] + patchF[p];
    if (euler != 1) ++layout.nonDiskPatches;
    const int corners = int(cornerAngleOfPatch[p].size());
    std::vector<int> distorted;
    for (double angle : cornerAngleOfPatch[p]) {
      cornerAngles.push_back(angle * 180 / M_PI);
      if (!(angle > M_PI / 4 && angle < 3 * M_PI / 4))  // (a collapsed corner, NaN, as 0 degrees)
        distorted.push_back(std::isfinite(angle) ? int(std::lround(angle * 180 / M_PI)) : 0);
    }
    layout.corners += size_t(corners);
    layout.distortedCorners += distorted.size();
    layout.kinks += size_t(kinks[p]);
    if (corners != 4) ++layout.nonQuadPatches;
    if (corners != 4 || euler != 1) {
      badPatch[p] = 1;
      layout.badPatches.push_back({int(p), corners, int(euler), distorted});
    }
    if (!distorted.empty()) flawedPatch[p] = 1;
  }
  for (auto e : out.edges())
    if (curveOfEdge[e.idx()] != -1 && curveOfEdge[e.idx()] != -2)
      for (auto h : {e.h0(), e.h1()})
        if (!h.is_boundary() && (flawedPatch[layout.patchOfFace[h.face().idx()]] || badPatch[layout.patchOfFace[h.face().idx()]]))
          layout.curvesOfFlawedPatches.push_back(curveOfEdge[e.idx()]);
  std::sort(layout.curvesOfFlawedPatches.begin(), layout.curvesOfFlawedPatches.end());
  layout.curvesOfFlawedPatches.erase(std::unique(layout.curvesOfFlawedPatches.begin(), layout.curvesOfFlawedPatches.end()),
                                     layout.curvesOfFlawedPatches.end());
  // A corner collapsed in uv has no angle (NaN; it counts as distorted above): the RSD is of the
  // others. Where none is left, or they are folded to a mean of 0 or less (a patch turned over: a
  // poked right triangle, tests/data/poked_right_triangle.obj), it is NaN (null in the stats), not 0.
  cornerAngles.erase(std::remove_if(cornerAngles.begin(), cornerAngles.end(), [](double a) { return !std::isfinite(a); }),
                     cornerAngles.end());
  if (!cornerAngles.empty()) {
    double mean = 0, var = 0;
    for (double a : cornerAngles) mean += a;
    mean /= double(cornerAngles.size());
    for (double a : cornerAngles) var += (a - mean) * (a - mean);
    var /= double(cornerAngles.size());
    layout.rsdAnglesPercent = mean > 0 ? 100.0 * std::sqrt(var) / mean : std::nan("");
  } else if (layout.corners > 0) {
    layout.rsdAnglesPercent = std::nan("");
  }
  // The graph edges around each bad patch: a combination the matching can be told to avoid.
  if (!layout.badPatches.empty()) {
    std::vector<std::set<int>> around(layout.patches);
    for (auto e : out.edges()) {
      if (curveOfEdge[e.idx()] < 0) continue;
      for (auto h : {e.h0(), e.h1()})
        if (!h.is_boundary() && badPatch[layout.patchOfFace[h.face().idx()]])
          around[layout.patchOfFace[h.face().idx()]].insert(curveOfEdge[e.idx()]);
    }
    for (size_t p = 0; p < layout.patches; ++p)
      if (badPatch[p]) layout.nonQuadBoundaries.emplace_back(around[p].begin(), around[p].end());
  }
  // Valid: a conforming split whose every patch is a disk with four corners. (A rejected separatrix
  // is reported separately: the layout without it can still be a valid quad layout.)
  layout.splitTrianglesLeftOut = failedFaces;
  layout.splitBrokenCuts = brokenSegments;
  layout.valid = failedFaces == 0 && brokenSegments == 0 && layout.nonQuadPatches == 0 && layout.nonDiskPatches == 0 &&
                 layout.patches > 0;
  return layout;
}

void computePatchUVs(const TriMesh& original, const Parameterization& param, PatchLayout& layout) {
  const auto& mesh = layout.mesh;
  layout.patchUV.assign(mesh.n_halfedges(), {0.0, 0.0});
  layout.uvFlipped = 0;
  // Original transition from face f's chart to face g's chart, for adjacent faces.
  auto transitionBetween = [&](int f, int g, Transition& out) {
    for (auto h : original.fh_range(FaceHandle(f)))
      if (!original.is_boundary(original.opposite_halfedge_handle(h)) && original.opposite_face_handle(h).idx() == g) {
        out = param.transition[h.idx()];
        return true;
      }
    return false;
  };
  auto apply = [&](const Transition& t, const std::array<double, 2>& x) {
    std::array<double, 2> r;
    switch (t.rotation) {
      case 0: r = x; break;
      case 1: r = {-x[1], x[0]}; break;
      case 2: r = {-x[0], -x[1]}; break;
      default: r = {x[1], -x[0]}; break;
    }
    return std::array<double, 2>{r[0] + param.toUnits(t.translation[0]), r[1] + param.toUnits(t.translation[1])};
  };
  std::vector<std::vector<int>> faces(layout.patches);
  for (auto f : mesh.faces()) faces[layout.patchOfFace[f.idx()]].push_back(f.idx());
  std::vector<Transition> toPatch(mesh.n_faces());  // chart(original face) -> patch chart
  // Sides (4 per quad patch, in corner order) for the seamless integer sizes.
  std::vector<int> sideOfHalfedge(mesh.n_halfedges(), -1);
  std::vector<double> sideLength(4 * layout.patches, 0.0);
  std::vector<char> seen(mesh.n_faces(), 0);
  // One patch: unfolded into one chart, its sides measured, mapped to the unit square. It touches
  // only its own faces' and halfedges' entries, so the patches are split over the two cores.
  auto developPatch = [&](size_t p) -> size_t {
    if (faces[p].empty()) return 0;
    // Unfold: breadth-first over the patch's faces.
    std::vector<int> queue{faces[p][0]};
    seen[faces[p][0]] = 1;
    toPatch[faces[p][0]] = Transition{};
    bool ok = true;
    for (size_t k = 0; k < queue.size(); ++k) {
      const auto f = FaceHandle(queue[k]);
      for (auto h : mesh.fh_range(f)) {
        if (mesh.is_boundary(mesh.opposite_halfedge_handle(h)) || layout.isLayoutEdge[mesh.edge_handle(h).idx()]) continue;
        const int g = mesh.opposite_face_handle(h).idx();
        if (layout.patchOfFace[g] != int(p) || seen[g]) continue;  // (never another thread's patch)
        Transition t;  // chart(orig f) -> chart(orig g)
        const int of = layout.originalFace[f.idx()], og = layout.originalFace[g];
        if (of != og && !transitionBetween(of, og, t)) ok = false;
        toPatch[g] = toPatch[f.idx()].compose(t.inverse());
        seen[g] = 1;
        queue.push_back(g);
      }
    }
    // Corners in order along the boundary loop, per corner halfedge (not per vertex: a patch can
    // meet itself, e.g. a torus cut along two loops has its four corners at one vertex).
    HalfedgeHandle start;
    for (int f : faces[p])
      for (auto h : mesh.fh_range(FaceHandle(f)))
        if (layout.isLayoutEdge[mesh.edge_handle(h).idx()]) start = h;
    if (!ok || !start.is_valid()) return 0;
    std::vector<std::array<double, 2>> cornerPositions;
    std::vector<HalfedgeHandle> loop;  // boundary corners in order (each: the wedge at to(h))
    HalfedgeHandle h = start;
    for (size_t guard = 0; guard < mesh.n_halfedges(); ++guard) {
      loop.push_back(h);
      // Around to(h) inside the patch up to the next boundary halfedge.
      HalfedgeHandle next = mesh.next_halfedge_handle(h);
      while (!layout.isLayoutEdge[mesh.edge_handle(next).idx()])
        next = mesh.next_halfedge_handle(mesh.opposite_halfedge_handle(next));
      if (layout.cornerOfHalfedge[h.idx()])
        cornerPositions.push_back(apply(toPatch[mesh.face_handle(h).idx()], layout.cornerUV[h.idx()]));
      h = next;
      if (h == start) break;
    }
    if (cornerPositions.size() != 4) return 0;
    {
      size_t first = 0;
      while (!layout.cornerOfHalfedge[loop[first].idx()]) ++first;
      int side = 0;
      for (size_t i = 1; i <= loop.size(); ++i) {
        const HalfedgeHandle g = loop[(first + i) % loop.size()];
        const int id = int(4 * p) + side;
        sideOfHalfedge[g.idx()] = id;
        const auto a = apply(toPatch[mesh.face_handle(g).idx()], layout.cornerUV[mesh.prev_halfedge_handle(g).idx()]);
        const auto b = apply(toPatch[mesh.face_handle(g).idx()], layout.cornerUV[g.idx()]);
        sideLength[id] += std::hypot(b[0] - a[0], b[1] - a[1]);
        if (layout.cornerOfHalfedge[g.idx()]) ++side;
      }
    }
    std::array<std::array<double, 2>, 4> c;
    for (int k = 0; k < 4; ++k) c[k] = cornerPositions[k];
    // The projective map taking the corners to the unit square's: the sides are straight in uv, and
    // a homography keeps lines straight, so no triangle of a convex patch flips (an inverse bilinear
    // map bends lines and can flip large triangles of distorted patches).
    std::array<double, 2> centre{0, 0};
    for (const auto& q : c) centre = {centre[0] + q[0] / 4, centre[1] + q[1] / 4};
    double extent = 0;
    for (const auto& q : c) extent = std::max({extent, std::abs(q[0] - centre[0]), std::abs(q[1] - centre[1])});
    if (!(extent > 0)) return 0;
    Eigen::Matrix<double, 8, 8> A;
    Eigen::Matrix<double, 8, 1> rhs;
    const double square[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (int k = 0; k < 4; ++k) {
      const double x = (c[k][0] - centre[0]) / extent, y = (c[k][1] - centre[1]) / extent;
      const double u = square[k][0], v = square[k][1];
      A.row(2 * k) << x, y, 1, 0, 0, 0, -u * x, -u * y;
      A.row(2 * k + 1) << 0, 0, 0, x, y, 1, -v * x, -v * y;
      rhs(2 * k) = u;
      rhs(2 * k + 1) = v;
    }
    const Eigen::Matrix<double, 8, 1> hcoef = A.fullPivLu().solve(rhs);
    auto toSquare = [&](const std::array<double, 2>& q) {
      const double x = (q[0] - centre[0]) / extent, y = (q[1] - centre[1]) / extent;
      const double w = hcoef(6) * x + hcoef(7) * y + 1.0;
      return std::array<double, 2>{(hcoef(0) * x + hcoef(1) * y + hcoef(2)) / w,
                                   (hcoef(3) * x + hcoef(4) * y + hcoef(5)) / w};
    };
    auto position = [&](HalfedgeHandle g) { return apply(toPatch[mesh.face_handle(g).idx()], layout.cornerUV[g.idx()]); };
    auto flippedFaces = [&]() {
      size_t flipped = 0;
      for (int f : faces[p]) {
        HalfedgeHandle h0 = mesh.halfedge_handle(FaceHandle(f));
        const auto& a = layout.patchUV[h0.idx()];
        const auto& b = layout.patchUV[mesh.next_halfedge_handle(h0).idx()];
        const auto& d = layout.patchUV[mesh.prev_halfedge_handle(h0).idx()];
        // (Not positive, or not a number: a homography of corners that are almost collinear.)
        if (!((b[0] - a[0]) * (d[1] - a[1]) - (b[1] - a[1]) * (d[0] - a[0]) > 0)) ++flipped;
      }
      return flipped;
    };
    for (int f : faces[p])
      for (auto g : mesh.fh_range(FaceHandle(f))) layout.patchUV[g.idx()] = toSquare(position(g));
    const size_t projectiveFlips = flippedFaces();
    // Floater's mean-value embedding with the boundary on the square's sides by arc length: flip-free
    // for its positive weights and the convex square, and it spreads the chart's scale changes where
    // the projective map keeps them (area distortion: Fertility 1.57 -> 1.16, RockerArm 2.26 -> 1.28,
    // angle 1.39 -> 1.26 and 1.72 -> 1.50). The projective map is its start, and is kept when the
    // embedding fails or flips more (numerically, on degenerate charts).
    std::vector<std::array<double, 2>> projective;
    projective.reserve(3 * faces[p].size());
    for (int f : faces[p])
      for (auto g : mesh.fh_range(FaceHandle(f))) projective.push_back(layout.patchUV[g.idx()]);
    embedInSquare(mesh, layout, faces[p], loop, position);
    size_t flipped = flippedFaces();
    if (flipped > projectiveFlips) {
      size_t k = 0;
      for (int f : faces[p])
        for (auto g : mesh.fh_range(FaceHandle(f))) layout.patchUV[g.idx()] = projective[k++];
      flipped = projectiveFlips;
    }
    return flipped;
  };
  std::vector<size_t> flippedInPatch(layout.patches, 0);  // (each thread writes its own patches')
  onTwoThreads([&](int part) {
    for (size_t p = size_t(part); p < layout.patches; p += 2) flippedInPatch[p] = developPatch(p);
  });
  layout.uvFlippedPatches.clear();
  for (size_t p = 0; p < layout.patches; ++p)
    if (flippedInPatch[p] > 0) {
      layout.uvFlipped += flippedInPatch[p];
      layout.uvFlippedPatches.push_back(int(p));
    }

  // Seamless integer sizes (paper section 7): opposite sides of a patch and the two sides of a shared
  // boundary get one length, the rounded mean of their parametric lengths (at least 1).
  std::vector<int> parent(sideLength.size());
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> root = [&](int x) { return parent[x] == x ? x : parent[x] = root(parent[x]); };
  auto unite = [&](int a, int b) { parent[root(a)] = root(b); };
  for (size_t p = 0; p < layout.patches; ++p) {
    unite(int(4 * p), int(4 * p + 2));
    unite(int(4 * p + 1), int(4 * p + 3));
  }
  for (auto h : mesh.halfedges()) {
    const auto o = mesh.opposite_halfedge_handle(h);
    if (sideOfHalfedge[h.idx()] >= 0 && sideOfHalfedge[o.idx()] >= 0) unite(sideOfHalfedge[h.idx()], sideOfHalfedge[o.idx()]);
  }
  std::vector<double> sum(sideLength.size(), 0.0), count(sideLength.size(), 0.0);
  std::vector<char> sideUsed(sideLength.size(), 0);
  for (int id : sideOfHalfedge)
    if (id >= 0) sideUsed[id] = 1;
  for (size_t id = 0; id < sideLength.size(); ++id)
    if (sideUsed[id]) {
      sum[root(int(id))] += sideLength[id];
      count[root(int(id))] += 1;
    }
  layout.sideOfHalfedge = sideOfHalfedge;
  layout.patchSize.assign(layout.patches, {0, 0});
  layout.patchChainLength.assign(layout.patches, {0.0, 0.0});
  for (size_t p = 0; p < layout.patches; ++p) {
    if (!sideUsed[4 * p]) continue;  // not a quad: no UVs
    for (int k = 0; k < 2; ++k) {
      const int r = root(int(4 * p + k));
      layout.patchChainLength[p][k] = sum[r] / std::max(1.0, count[r]);
      layout.patchSize[p][k] = std::max(1, int(std::lround(layout.patchChainLength[p][k])));
    }
  }
  // The per-patch map's distortion against each patch's own rectangle (the means of its opposite
  // sides), and against the seamless integer one, which a chain of patches shares.
  std::vector<std::array<double, 2>> own(layout.patches, {0.0, 0.0}), sized(layout.patches, {0.0, 0.0});
  for (size_t p = 0; p < layout.patches; ++p) {
    if (!sideUsed[4 * p]) continue;
    own[p] = {(sideLength[4 * p] + sideLength[4 * p + 2]) / 2, (sideLength[4 * p + 1] + sideLength[4 * p + 3]) / 2};
    sized[p] = {double(layout.patchSize[p][0]), double(layout.patchSize[p][1])};
  }
  layout.uvDistortion = measureUVDistortion(param, layout, own);
  layout.uvSizedDistortion = measureUVDistortion(param, layout, sized);
}

namespace {
/// Area-weighted mean and 95th percentile of (value, weight) pairs.
std::array<double, 2> weightedMeanAndP95(std::vector<std::pair<double, double>> samples) {
  double total = 0, sum = 0;
  for (const auto& [value, weight] : samples) {
    total += weight;
    sum += value * weight;
  }
  if (!(total > 0)) return {0, 0};
  std::sort(samples.begin(), samples.end());
  double below = 0;
  for (const auto& [value, weight] : samples) {
    below += weight;
    if (below >= 0.95 * total) return {sum / total, value};
  }
  return {sum / total, samples.back().first};
}
}  // namespace

PatchLayout::UVDistortion measureUVDistortion(const Parameterization& param, const PatchLayout& layout,
                                              const std::vector<std::array<double, 2>>& rectangle) {
  const auto& mesh = layout.mesh;
  constexpr double kCollapsedRatio = 1e4;
  std::vector<std::pair<double, double>> angle, area;
  size_t collapsed = 0;
  angle.reserve(mesh.n_faces());
  area.reserve(mesh.n_faces());
  for (auto f : mesh.faces()) {
    const auto& size = rectangle[layout.patchOfFace[f.idx()]];
    if (!(size[0] > 0 && size[1] > 0)) continue;  // not a quad patch: no UVs
    std::array<Vec3, 3> x;
    std::array<std::array<double, 2>, 3> uv;
    int k = 0;
    for (auto h : mesh.fh_range(f)) {
      x[k] = mesh.point(mesh.to_vertex_handle(h)) / param.h;
      uv[k] = {layout.patchUV[h.idx()][0] * size[0], layout.patchUV[h.idx()][1] * size[1]};
      ++k;
    }
    // The triangle in its own plane: e1 along x1 - x0, (a, b) the third corner.
    const Vec3 d1 = x[1] - x[0], d2 = x[2] - x[0];
    const double l1 = d1.norm(), surface = 0.5 * cross(d1, d2).norm();
    if (!(l1 > 0) || !(surface > 1e-12 * l1 * l1)) continue;  // a sliver of the split: no shape
    const double a = dot(d1, d2) / l1, b = 2 * surface / l1;
    // J maps (l1, 0) -> uv1 - uv0 and (a, b) -> uv2 - uv0.
    const double u1 = uv[1][0] - uv[0][0], v1 = uv[1][1] - uv[0][1], u2 = uv[2][0] - uv[0][0], v2 = uv[2][1] - uv[0][1];
    const double j00 = u1 / l1, j10 = v1 / l1, j01 = (u2 - a * j00) / b, j11 = (v2 - a * j10) / b;
    const double det = j00 * j11 - j01 * j10, frob = j00 * j00 + j01 * j01 + j10 * j10 + j11 * j11;
    if (!(det > 0)) continue;  // flipped: counted in uvFlipped
    const double root = std::sqrt(std::max(0.0, frob * frob - 4 * det * det));
    const double s1 = std::sqrt((frob + root) / 2), s2 = det / s1;
    const double angleRatio = s1 / s2, areaRatio = std::max(det, 1 / det);
    if (!(angleRatio <= kCollapsedRatio && areaRatio <= kCollapsedRatio)) {
      ++collapsed;
      continue;
    }
    angle.emplace_back(angleRatio, surface);
    area.emplace_back(areaRatio, surface);
  }
  const auto [angleMean, angleP95] = weightedMeanAndP95(std::move(angle));
  const auto [areaMean, areaP95] = weightedMeanAndP95(std::move(area));
  return {angleMean, angleP95, areaMean, areaP95, collapsed};
}

SourcePoint sourcePointIn(const TriMesh& original, const PatchLayout& layout,
                          const std::vector<std::array<int32_t, 3>>& intakeTriangle, int face, const Vec3& point) {
  const FaceHandle of(layout.originalFace[size_t(face)]);
  SourcePoint source;
  int k = 0;
  if (!intakeTriangle.empty()) source.triangleVertices = intakeTriangle[of.idx()];  // (split edges)
  else
    for (auto v : original.fv_range(of)) source.triangleVertices[k++] = v.idx();
  std::array<Vec3, 3> p;
  for (k = 0; k < 3; ++k) p[k] = original.point(OpenMesh::VertexHandle(source.triangleVertices[k]));
  // Barycentric weights by areas in the triangle's plane (split vertices lie on it).
  const Vec3 e1 = p[1] - p[0], e2 = p[2] - p[0];
  const double d11 = dot(e1, e1), d12 = dot(e1, e2), d22 = dot(e2, e2), det = d11 * d22 - d12 * d12;
  const Vec3 x = point - p[0];
  const double a = dot(x, e1), b = dot(x, e2);
  double w1 = det > 0 ? (d22 * a - d12 * b) / det : 0.0, w2 = det > 0 ? (d11 * b - d12 * a) / det : 0.0;
  w1 = std::clamp(w1, 0.0, 1.0);
  w2 = std::clamp(w2, 0.0, 1.0 - w1);
  source.weights = {1.0 - w1 - w2, w1, w2};
  return source;
}

SourceCorners computeSourceCorners(const TriMesh& original, const PatchLayout& layout,
                                   const std::vector<std::array<int32_t, 3>>& intakeTriangle) {
  const auto& mesh = layout.mesh;
  SourceCorners source;
  source.triangleVertices.resize(mesh.n_faces());
  source.weights.resize(mesh.n_faces());
  for (auto f : mesh.faces()) {
    int k = 0;
    for (auto v : mesh.fv_range(f)) {
      const SourcePoint corner = sourcePointIn(original, layout, intakeTriangle, f.idx(), mesh.point(v));
      source.triangleVertices[f.idx()] = corner.triangleVertices;
      source.weights[f.idx()][k++] = corner.weights;
    }
  }
  return source;
}

}  // namespace quadmatch
