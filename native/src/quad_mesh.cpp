#include "quadmatch/quad_mesh.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <sstream>
#include <string>

#include "quadmatch/errors.h"

namespace quadmatch {
namespace {

using OpenMesh::FaceHandle;
using OpenMesh::HalfedgeHandle;

/// Points of one patch's uv square scaled to [0, nu] x [0, nv]: (i + offset, j + offset) for i below
/// `columns` and j below `rows`, at index j columns + i (its grid points: offset 0, nu + 1 columns;
/// its quads' centres: offset 1/2, nu columns). Per point: the best covering triangle's smallest
/// barycentric weight (>= 0 inside it), the point it gives, the triangle's normal and index.
struct PatchGrid {
  int nu = 0, nv = 0, columns = 0, rows = 0;
  double offset = 0;
  std::vector<double> cover;
  std::vector<Vec3> point;
  std::vector<Vec3> normal;
  std::vector<int> face;
};

/// Puts the points that the patch's UV triangles cover on the surface. A point on an edge or a vertex
/// is covered by several triangles, which give the same point up to rounding; the one it lies deepest
/// in is kept. A point that no triangle covers (beside a side that is not straight in uv, where the
/// patch kept its projective map) takes the nearest triangle whose box holds it, its weights clamped
/// to it; points outside every box keep cover -inf and face -1.
void rasterizePatch(const PatchLayout& layout, const std::vector<int>& faces, PatchGrid& grid) {
  const auto& mesh = layout.mesh;
  const size_t width = size_t(grid.columns);
  grid.cover.assign(width * size_t(grid.rows), -std::numeric_limits<double>::infinity());
  grid.point.assign(grid.cover.size(), Vec3(0, 0, 0));
  grid.normal.assign(grid.cover.size(), Vec3(0, 0, 0));
  grid.face.assign(grid.cover.size(), -1);
  constexpr double kMargin = 1.0;  // grid spacings round each triangle's box
  for (int f : faces) {
    std::array<std::array<double, 2>, 3> uv;
    std::array<Vec3, 3> xyz;
    int k = 0;
    for (auto h : mesh.fh_range(FaceHandle(f))) {
      uv[k] = {layout.patchUV[h.idx()][0] * grid.nu - grid.offset, layout.patchUV[h.idx()][1] * grid.nv - grid.offset};
      xyz[k] = mesh.point(mesh.to_vertex_handle(h));
      ++k;
    }
    const double area = (uv[1][0] - uv[0][0]) * (uv[2][1] - uv[0][1]) - (uv[1][1] - uv[0][1]) * (uv[2][0] - uv[0][0]);
    if (!(std::abs(area) > 0)) continue;  // (collapsed in uv: covers nothing)
    const Vec3 normal = OpenMesh::cross(xyz[1] - xyz[0], xyz[2] - xyz[0]).normalize_cond();
    const auto range = [&](int c, int count) {
      const double lo = std::min({uv[0][c], uv[1][c], uv[2][c]}), hi = std::max({uv[0][c], uv[1][c], uv[2][c]});
      return std::array<int, 2>{std::max(0, int(std::ceil(lo - kMargin))),
                                std::min(count - 1, int(std::floor(hi + kMargin)))};
    };
    const auto [i0, i1] = range(0, grid.columns);
    const auto [j0, j1] = range(1, grid.rows);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        std::array<double, 3> b;
        for (int c = 0; c < 3; ++c) {
          const auto& p = uv[(c + 1) % 3];
          const auto& q = uv[(c + 2) % 3];
          b[c] = ((q[0] - p[0]) * (j - p[1]) - (q[1] - p[1]) * (i - p[0])) / area;
        }
        const double cover = std::min({b[0], b[1], b[2]});
        const size_t at = size_t(j) * width + size_t(i);
        if (cover <= grid.cover[at]) continue;
        grid.cover[at] = cover;
        if (cover < 0) {  // outside: the clamped weights, a point of the triangle
          double sum = 0;
          for (double& w : b) sum += (w = std::max(w, 0.0));
          for (double& w : b) w /= sum;
        }
        grid.point[at] = b[0] * xyz[0] + b[1] * xyz[1] + b[2] * xyz[2];
        grid.normal[at] = normal;
        grid.face[at] = f;
      }
  }
}

/// The halfedge after h along its patch's boundary (round to(h) inside the patch).
HalfedgeHandle nextOnBoundary(const PatchLayout& layout, HalfedgeHandle h) {
  const auto& mesh = layout.mesh;
  HalfedgeHandle next = mesh.next_halfedge_handle(h);
  for (size_t guard = 0; guard < mesh.n_halfedges() && !layout.isLayoutEdge[mesh.edge_handle(next).idx()]; ++guard)
    next = mesh.next_halfedge_handle(mesh.opposite_halfedge_handle(next));
  return next;
}

/// A patch side as a polyline: its points from its first corner to its last, and the arc length
/// at each in parametric units (the lengths the per-patch UVs put its points by).
struct SidePolyline {
  std::vector<Vec3> points;
  std::vector<double> arc;
  std::vector<int> faces;                 ///< per segment (points k to k + 1): the face of the patch along it
  int firstVertex = -1, lastVertex = -1;  ///< its corners: vertices of the split mesh
  int across = -1;                        ///< the side id across it (-1: the surface's boundary)
};

/// Per side id (4 p + side, PatchLayout::sideOfHalfedge): its polyline. A side starts after a corner
/// halfedge of its patch's boundary loop and ends with the next (a halfedge's corner is at its
/// to-vertex), as computePatchUVs numbers them.
std::vector<SidePolyline> sidePolylines(const PatchLayout& layout) {
  const auto& mesh = layout.mesh;
  std::vector<SidePolyline> sides(4 * layout.patches);
  for (auto corner : mesh.halfedges()) {
    if (layout.sideOfHalfedge[corner.idx()] < 0 || !layout.cornerOfHalfedge[corner.idx()]) continue;
    HalfedgeHandle h = nextOnBoundary(layout, corner);
    const int id = layout.sideOfHalfedge[h.idx()];
    if (id < 0 || !sides[size_t(id)].points.empty()) continue;
    SidePolyline& side = sides[size_t(id)];
    side.points.push_back(mesh.point(mesh.from_vertex_handle(h)));
    side.arc.push_back(0.0);
    side.firstVertex = mesh.from_vertex_handle(h).idx();
    side.across = layout.sideOfHalfedge[mesh.opposite_halfedge_handle(h).idx()];
    for (size_t guard = 0; guard < mesh.n_halfedges(); ++guard) {
      const auto& a = layout.cornerUV[mesh.prev_halfedge_handle(h).idx()];  // from(h), in h's face's chart
      const auto& b = layout.cornerUV[h.idx()];
      side.points.push_back(mesh.point(mesh.to_vertex_handle(h)));
      side.faces.push_back(mesh.face_handle(h).idx());
      side.arc.push_back(side.arc.back() + std::hypot(b[0] - a[0], b[1] - a[1]));
      side.lastVertex = mesh.to_vertex_handle(h).idx();
      if (layout.cornerOfHalfedge[h.idx()]) break;
      h = nextOnBoundary(layout, h);
    }
  }
  return sides;
}

/// The point at fraction t of a side's arc length, and (`face`) a face of the patch it lies on.
Vec3 pointAlong(const SidePolyline& side, double t, int& face) {
  face = -1;
  if (side.faces.empty()) return side.points.empty() ? Vec3(0, 0, 0) : side.points.front();
  // The segment (points k - 1 to k) holding that arc length: the first or the last at the ends.
  const double s = std::clamp(t, 0.0, 1.0) * side.arc.back();
  const size_t after = size_t(std::upper_bound(side.arc.begin(), side.arc.end(), s) - side.arc.begin());
  const size_t k = std::clamp<size_t>(after, 1, side.faces.size());
  face = side.faces[k - 1];
  if (t <= 0) return side.points.front();
  if (t >= 1) return side.points.back();
  const double span = side.arc[k] - side.arc[k - 1];
  const double w = span > 0 ? std::clamp((s - side.arc[k - 1]) / span, 0.0, 1.0) : 0.0;
  return (1 - w) * side.points[k - 1] + w * side.points[k];
}

}  // namespace

QuadMesh extractQuadMesh(const PatchLayout& layout, const QuadMeshOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (!layout.valid || layout.patchUV.size() != layout.mesh.n_halfedges() ||
      layout.patchChainLength.size() != layout.patches)
    throw InputError("no quad mesh: the layout is not valid (every patch must be a quad with its UVs)");
  if (!(options.quadSize > 0) || !std::isfinite(options.quadSize))
    throw InputError("the quad size must be a positive number of parametric units (1 = the layout's unit)");
  QuadMesh quads;
  quads.gridSize.assign(layout.patches, {0, 0});
  double total = 0;
  for (size_t p = 0; p < layout.patches; ++p) {
    if (layout.patchSize[p][0] <= 0) continue;  // (not a quad: none in a valid layout)
    for (int k = 0; k < 2; ++k)
      quads.gridSize[p][k] = int(std::max(1.0, std::min(1e9, std::round(layout.patchChainLength[p][k] / options.quadSize))));
    total += double(quads.gridSize[p][0]) * quads.gridSize[p][1];
  }
  if (total > double(options.maxQuads)) {
    std::ostringstream size;
    size << options.quadSize;
    throw InputError("a quad size of " + size.str() + " gives " +
                     std::to_string(uint64_t(total)) + " quads, more than " + std::to_string(options.maxQuads) +
                     ": choose a larger quad size");
  }
  std::vector<std::vector<int>> facesOfPatch(layout.patches);
  for (auto f : layout.mesh.faces()) facesOfPatch[size_t(layout.patchOfFace[f.idx()])].push_back(f.idx());

  // Every patch's grid points; those on a patch's sides are one with their neighbours' copies:
  // a corner is its vertex of the split mesh, and the m-th of n points along a side the (n - m)-th
  // along the side across (named by the lower side id of the two, and n: grids of other sizes never
  // meet).
  std::vector<int> firstPoint(layout.patches + 1, 0);
  std::map<std::array<int, 3>, int> onSides;  // {-1, vertex, 0} or {side id, n, m} -> the first point
  for (size_t p = 0; p < layout.patches; ++p) {
    const auto [nu, nv] = quads.gridSize[p];
    firstPoint[p + 1] = firstPoint[p] + (nu > 0 ? (nu + 1) * (nv + 1) : 0);
  }
  quads.points.resize(size_t(firstPoint.back()));
  std::vector<Vec3> surfaceNormal(quads.points.size());
  std::vector<int> faceOfGridPoint(quads.points.size(), -1);
  std::vector<int> representative(quads.points.size());
  std::iota(representative.begin(), representative.end(), 0);
  // Points on a patch's sides are put by arc length along the side itself, as its neighbour across
  // it puts them (the two meet point for point); the others where the patch's UVs put them.
  const std::vector<SidePolyline> sides = sidePolylines(layout);
  std::vector<int> centreFace;  // per patch's quad (j nu + i), in patch order: the face under its centre
  centreFace.reserve(size_t(total));
  for (size_t p = 0; p < layout.patches; ++p) {
    PatchGrid grid;
    grid.nu = quads.gridSize[p][0];
    grid.nv = quads.gridSize[p][1];
    if (grid.nu == 0) continue;
    grid.columns = grid.nu + 1;
    grid.rows = grid.nv + 1;
    rasterizePatch(layout, facesOfPatch[p], grid);
    PatchGrid centres;
    centres.nu = grid.nu;
    centres.nv = grid.nv;
    centres.columns = grid.nu;
    centres.rows = grid.nv;
    centres.offset = 0.5;
    rasterizePatch(layout, facesOfPatch[p], centres);
    centreFace.insert(centreFace.end(), centres.face.begin(), centres.face.end());
    const auto& side = [&](int k) -> const SidePolyline& { return sides[4 * p + size_t(k)]; };
    for (int j = 0; j <= grid.nv; ++j)
      for (int i = 0; i <= grid.nu; ++i) {
        const size_t local = size_t(j) * size_t(grid.nu + 1) + size_t(i);
        const size_t index = size_t(firstPoint[p]) + local;
        surfaceNormal[index] = grid.normal[local];
        // On a side: which (k), how far along it (m of n).
        int k = -1, m = 0, n = 0;
        if (j == 0)
          k = 0, m = i, n = grid.nu;
        else if (i == grid.nu)
          k = 1, m = j, n = grid.nv;
        else if (j == grid.nv)
          k = 2, m = grid.nu - i, n = grid.nu;
        else if (i == 0)
          k = 3, m = grid.nv - j, n = grid.nv;
        if (k < 0) {
          quads.points[index] = grid.point[local];
          faceOfGridPoint[index] = grid.face[local];
          if (!(grid.cover[local] >= -1e-6)) ++quads.pointsNotCovered;
          continue;
        }
        const SidePolyline& along = side(k);
        quads.points[index] = pointAlong(along, double(m) / n, faceOfGridPoint[index]);
        const int id = int(4 * p) + k;
        std::array<int, 3> key{id, n, m};
        if (m == 0 || m == n)
          key = {-1, m == 0 ? along.firstVertex : along.lastVertex, 0};
        else if (along.across >= 0 && along.across < id)
          key = {along.across, n, n - m};
        representative[index] = onSides.emplace(key, int(index)).first->second;
      }
  }

  // The quads, counter-clockwise in uv as the split's faces are, over the welded points (numbered anew).
  std::vector<int> number(quads.points.size(), -1);
  std::vector<Vec3> kept;
  const auto numbered = [&](int index) {
    const int r = representative[size_t(index)];
    if (number[size_t(r)] < 0) {
      number[size_t(r)] = int(kept.size());
      kept.push_back(quads.points[size_t(r)]);
      quads.faceOfPoint.push_back(faceOfGridPoint[size_t(r)]);
    }
    return number[size_t(r)];
  };
  quads.quads.reserve(size_t(total));
  std::vector<double> deviations;
  deviations.reserve(4 * size_t(total));
  quads.minAngleDeg = 180;
  size_t centre = 0;
  for (size_t p = 0; p < layout.patches; ++p) {
    const auto [nu, nv] = quads.gridSize[p];
    const auto at = [&, nu = nu](int i, int j) { return firstPoint[p] + j * (nu + 1) + i; };
    for (int j = 0; j < nv; ++j)
      for (int i = 0; i < nu; ++i, ++centre) {
        const std::array<int, 4> corner{at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)};
        std::array<int, 4> welded;
        for (int k = 0; k < 4; ++k) welded[k] = representative[size_t(corner[k])];
        if (std::set<int>(welded.begin(), welded.end()).size() < 4) {
          ++quads.degenerateQuads;  // (left out: two of its corners are one point)
          continue;
        }
        std::array<Vec3, 4> x;
        Vec3 normal(0, 0, 0);
        for (int k = 0; k < 4; ++k) {
          x[k] = quads.points[size_t(corner[k])];
          normal += surfaceNormal[size_t(corner[k])];
        }
        if (!(OpenMesh::dot(OpenMesh::cross(x[2] - x[0], x[3] - x[1]), normal) > 0)) ++quads.flippedQuads;
        for (int k = 0; k < 4; ++k) {
          const Vec3 a = x[(k + 3) % 4] - x[k], b = x[(k + 1) % 4] - x[k];
          const double angle = std::atan2(OpenMesh::cross(a, b).norm(), OpenMesh::dot(a, b)) * 180 / M_PI;
          deviations.push_back(std::abs(angle - 90));
          quads.minAngleDeg = std::min(quads.minAngleDeg, angle);
        }
        quads.quads.push_back({numbered(corner[0]), numbered(corner[1]), numbered(corner[2]), numbered(corner[3])});
        quads.patchOfQuad.push_back(int(p));
        quads.faceOfQuad.push_back(centreFace[centre]);
        quads.quadUV.push_back(corner);  // (grid point indices: uv is per grid point)
      }
  }
  quads.points = std::move(kept);
  quads.uv.resize(size_t(firstPoint.back()));
  for (size_t p = 0; p < layout.patches; ++p) {
    const auto [nu, nv] = quads.gridSize[p];
    for (int j = 0; j <= nv && nu > 0; ++j)
      for (int i = 0; i <= nu; ++i)
        quads.uv[size_t(firstPoint[p] + j * (nu + 1) + i)] = {double(i) / nu, double(j) / nv};
  }
  if (!deviations.empty()) {
    double sum = 0;
    for (double d : deviations) sum += d;
    quads.angleDeviationMeanDeg = sum / double(deviations.size());
    const size_t rank = std::min(deviations.size() - 1, size_t(0.95 * double(deviations.size())));
    std::nth_element(deviations.begin(), deviations.begin() + long(rank), deviations.end());
    quads.angleDeviationP95Deg = deviations[rank];
  }

  // Checks: each directed edge once, each undirected edge in at most two quads; valences. (A sorted
  // list of the directed edges: a hash map of them took more memory than the quads themselves.)
  const auto key = [](int a, int b) { return (uint64_t(uint32_t(a)) << 32) | uint32_t(b); };
  std::vector<uint64_t> directed;
  directed.reserve(4 * quads.quads.size());
  for (const auto& q : quads.quads)
    for (int k = 0; k < 4; ++k) directed.push_back(key(q[k], q[(k + 1) % 4]));
  std::sort(directed.begin(), directed.end());
  std::vector<int> valence(quads.points.size(), 0);
  std::vector<char> onBoundary(quads.points.size(), 0);
  size_t edges = 0;
  for (size_t at = 0; at < directed.size();) {
    size_t end = at + 1;
    while (end < directed.size() && directed[end] == directed[at]) ++end;
    const int a = int(directed[at] >> 32), b = int(directed[at] & 0xffffffffu);
    if (end - at > 1) ++quads.nonManifoldEdges;
    const bool reverse = std::binary_search(directed.begin(), directed.end(), key(b, a));
    if (!reverse || a < b) {  // (a boundary edge, or an inner one counted once)
      ++edges;
      ++valence[size_t(a)];
      ++valence[size_t(b)];
    }
    if (!reverse) {
      ++quads.boundaryEdges;
      onBoundary[size_t(a)] = onBoundary[size_t(b)] = 1;
    }
    at = end;
  }
  for (size_t v = 0; v < valence.size(); ++v)
    if (!onBoundary[v] && valence[v] != 4) ++quads.irregularVertices;
  quads.eulerCharacteristic = int(quads.points.size()) - int(edges) + int(quads.quads.size());
  quads.timeS = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return quads;
}

nlohmann::json quadMeshStats(const QuadMesh& quads, const QuadMeshOptions& options) {
  return {{"quads", quads.quads.size()},
          {"vertices", quads.points.size()},
          {"irregular_vertices", quads.irregularVertices},
          {"euler_characteristic", quads.eulerCharacteristic},
          {"boundary_edges", quads.boundaryEdges},
          {"points_not_covered", quads.pointsNotCovered},
          {"non_manifold_edges", quads.nonManifoldEdges},
          {"degenerate_quads", quads.degenerateQuads},
          {"flipped_quads", quads.flippedQuads},
          {"angle_deviation_deg", {{"mean", quads.angleDeviationMeanDeg}, {"p95", quads.angleDeviationP95Deg}}},
          {"min_angle_deg", quads.minAngleDeg},
          {"quad_size", options.quadSize},
          {"time_s", quads.timeS}};
}

}  // namespace quadmatch
