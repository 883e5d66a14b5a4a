#include "quadmatch/features.h"

#include <cmath>

#include "quadmatch/errors.h"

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

Features detectFeatures(const TriMesh& mesh, const std::vector<int>& userSharpEdges, const FeatureOptions& options) {
  Features features;
  const size_t ne = mesh.n_edges();
  features.isFeatureEdge.assign(ne, 0);
  features.isSharpEdge.assign(ne, 0);
  for (int e : userSharpEdges) {
    if (e < 0 || size_t(e) >= ne) throw InputError("sharp edge index " + std::to_string(e) + " is out of range");
    if (mesh.is_boundary(OpenMesh::EdgeHandle(e))) continue;  // boundary edges are constraints anyway
    if (!features.isSharpEdge[e]) ++features.userSharp;
    features.isSharpEdge[e] = 1;
  }
  if (options.sharpAngleDeg < 0 || options.sharpAngleDeg >= 180)
    throw InputError("sharp angle must be in [0, 180) degrees (0 = off), got " + std::to_string(options.sharpAngleDeg));
  const double threshold = options.sharpAngleDeg * M_PI / 180.0;
  for (auto e : mesh.edges()) {
    if (e.is_boundary()) {
      features.isFeatureEdge[e.idx()] = 1;
      ++features.boundary;
      continue;
    }
    if (threshold > 0 && !features.isSharpEdge[e.idx()] && std::abs(dihedralAngle(mesh, e)) > threshold) {
      features.isSharpEdge[e.idx()] = 1;
      ++features.angleSharp;
    }
    if (features.isSharpEdge[e.idx()]) features.isFeatureEdge[e.idx()] = 1;
  }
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
