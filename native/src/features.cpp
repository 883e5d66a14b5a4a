#include "quadmatch/features.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "quadmatch/errors.h"
#include "quadmatch/geometry.h"

namespace quadmatch {

double dihedralAngle(const TriMesh& mesh, OpenMesh::EdgeHandle edge) {
  auto h = mesh.halfedge_handle(edge, 0);
  auto g = mesh.opposite_halfedge_handle(h);
  if (mesh.is_boundary(h) || mesh.is_boundary(g)) return 0.0;
  const Vec3 nf = mesh.calc_face_normal(mesh.face_handle(h));
  const Vec3 ng = mesh.calc_face_normal(mesh.face_handle(g));
  const Vec3 e = (mesh.point(mesh.to_vertex_handle(h)) - mesh.point(mesh.from_vertex_handle(h))).normalized();
  return std::atan2(dot(cross(nf, ng), e), dot(nf, ng));
}

namespace {

/// Edges marked by the angle alone that are tessellation noise, not creases (the user's own sharp
/// edges are never touched):
/// - A sliver (an angle above 150 degrees) with all three edges sharp lies along a crease; its
///   normal is noise, often folded back (dihedrals of 170-179 degrees on Block). The crease is its
///   long edge; the two short ones are dropped. Left, each sliver is a triangle bounded by creases
///   that the field must turn round.
/// - A chain of at most two such edges hanging from a crease junction: a kink of the tessellation
///   next to a crease (Block: a dozen such spurs at 30 degrees). Longer dangling chains are real
///   (where two drilled holes meet, the crease fades out), and so may be a short chain standing
///   alone: a piece of a crease the angle catches only in part (Screwdriver's blade at 45 degrees;
///   dropping those lost its layout).
/// On Block at 30 degrees (73 of its 728 edges above the angle dropped): 150 -> 104 singularities,
/// 130 -> 2 flipped triangles, 57 -> 0 singularities with the wrong number of ports.
void dropAngleNoise(const TriMesh& mesh, const std::vector<char>& markedByAngle, Features& features) {
  auto byAngle = [&](OpenMesh::EdgeHandle e) { return markedByAngle[e.idx()] && features.isSharpEdge[e.idx()]; };
  auto drop = [&](OpenMesh::EdgeHandle e) {
    if (!byAngle(e)) return;
    features.isSharpEdge[e.idx()] = features.isFeatureEdge[e.idx()] = 0;
    features.isAngleNoise[e.idx()] = 1;
    --features.angleSharp;
    ++features.angleNoise;
  };
  const double sliverAngle = 150.0 * M_PI / 180.0;
  for (auto f : mesh.faces()) {
    std::array<OpenMesh::SmartHalfedgeHandle, 3> h;
    int k = 0;
    for (auto fh : f.halfedges()) h[k++ % 3] = fh;
    if (k != 3 || !byAngle(h[0].edge()) || !byAngle(h[1].edge()) || !byAngle(h[2].edge())) continue;
    int longest = 0;
    double widest = 0.0;
    for (int i = 0; i < 3; ++i) {
      widest = std::max(widest, cornerAngle(mesh, h[i]));
      if (mesh.calc_edge_sqr_length(h[i]) > mesh.calc_edge_sqr_length(h[longest])) longest = i;
    }
    if (widest <= sliverAngle) continue;
    for (int i = 0; i < 3; ++i)
      if (i != longest) drop(h[i].edge());
  }
  // Spurs: walk from each free end along degree-2 vertices.
  std::vector<int> degree(mesh.n_vertices(), 0);
  for (auto e : mesh.edges())
    if (features.isFeatureEdge[e.idx()]) ++degree[e.v0().idx()], ++degree[e.v1().idx()];
  const size_t maxSpurEdges = 2;
  for (auto v : mesh.vertices()) {
    if (degree[v.idx()] != 1) continue;
    std::vector<OpenMesh::SmartEdgeHandle> chain;
    OpenMesh::SmartVertexHandle at = v;
    OpenMesh::SmartEdgeHandle from;
    while (chain.size() <= maxSpurEdges) {
      OpenMesh::SmartEdgeHandle next;
      for (auto e : at.edges())
        if (features.isFeatureEdge[e.idx()] && e != from) next = e;
      if (!next.is_valid()) break;
      chain.push_back(next);
      from = next;
      at = next.v0() == at ? next.v1() : next.v0();
      if (degree[at.idx()] != 2) break;
    }
    if (chain.empty() || chain.size() > maxSpurEdges || degree[at.idx()] <= 2) continue;
    if (!std::all_of(chain.begin(), chain.end(), byAngle)) continue;
    for (auto e : chain) drop(e);
    --degree[v.idx()];
    --degree[at.idx()];
  }
}

}  // namespace

Features detectFeatures(const TriMesh& mesh, const std::vector<int>& userSharpEdges, const FeatureOptions& options,
                        const std::vector<int32_t>* inputFaceOfTriangle) {
  Features features;
  const size_t ne = mesh.n_edges();
  features.isFeatureEdge.assign(ne, 0);
  features.isSharpEdge.assign(ne, 0);
  features.isAngleNoise.assign(ne, 0);
  for (int e : userSharpEdges) {
    if (e < 0 || size_t(e) >= ne) throw InputError("sharp edge index " + std::to_string(e) + " is out of range");
    if (mesh.is_boundary(OpenMesh::EdgeHandle(e))) continue;  // boundary edges are constraints anyway
    if (!features.isSharpEdge[e]) ++features.userSharp;
    features.isSharpEdge[e] = 1;
  }
  if (options.sharpAngleDeg < 0 || options.sharpAngleDeg >= 180)
    throw InputError("sharp angle must be in [0, 180) degrees (0 = off), got " + std::to_string(options.sharpAngleDeg));
  const double threshold = options.sharpAngleDeg * M_PI / 180.0;
  std::vector<char> markedByAngle(threshold > 0 ? ne : 0, 0);
  std::vector<char> letGo(ne, 0);
  for (int e : options.letGo)
    if (e >= 0 && size_t(e) < ne) letGo[size_t(e)] = 1;
  for (auto e : mesh.edges()) {
    if (e.is_boundary()) {
      features.isFeatureEdge[e.idx()] = 1;
      ++features.boundary;
      continue;
    }
    const bool insidePolygon = inputFaceOfTriangle && (*inputFaceOfTriangle)[e.h0().face().idx()] ==
                                                          (*inputFaceOfTriangle)[e.h1().face().idx()];
    if (threshold > 0 && !insidePolygon && !features.isSharpEdge[e.idx()] &&
        std::abs(dihedralAngle(mesh, e)) > threshold) {
      if (letGo[e.idx()]) {
        ++features.letGo;
      } else {
        features.isSharpEdge[e.idx()] = markedByAngle[e.idx()] = 1;
        ++features.angleSharp;
      }
    }
    if (features.isSharpEdge[e.idx()]) features.isFeatureEdge[e.idx()] = 1;
  }
  if (threshold > 0) dropAngleNoise(mesh, markedByAngle, features);
  features.total = features.userSharp + features.angleSharp + features.boundary;
  return features;
}

std::vector<char> verticesOnFeatures(const TriMesh& mesh, const Features& features) {
  std::vector<char> onFeature(mesh.n_vertices(), 0);
  for (auto e : mesh.edges())
    if (features.isFeatureEdge[e.idx()]) onFeature[e.v0().idx()] = onFeature[e.v1().idx()] = 1;
  return onFeature;
}

}  // namespace quadmatch
