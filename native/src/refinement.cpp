#include "quadmatch/refinement.h"

#include "quadmatch/quad_input.h"

namespace quadmatch {

size_t splitEdgesBetweenFeatures(SurfaceMesh& surface, const std::vector<int>& sharpEdges,
                                 const FeatureOptions& options) {
  if (isPureQuad(surface)) return 0;
  TriMesh& mesh = surface.mesh;
  const Features features = detectFeatures(mesh, sharpEdges, options);
  std::vector<char> onFeature(mesh.n_vertices(), 0);
  for (auto e : mesh.edges())
    if (features.isFeatureEdge[e.idx()]) onFeature[e.v0().idx()] = onFeature[e.v1().idx()] = 1;
  std::vector<OpenMesh::SmartEdgeHandle> toSplit;
  for (auto e : mesh.edges())
    if (!features.isFeatureEdge[e.idx()] && !e.is_boundary() && onFeature[e.v0().idx()] && onFeature[e.v1().idx()])
      toSplit.push_back(e);
  if (toSplit.empty()) return 0;

  // Each triangle remembers the face it was split from (split_copy copies face properties to the
  // new faces; the kept faces and edges keep their handles); the per-triangle maps follow from it.
  OpenMesh::FPropHandleT<int32_t> splitFrom;
  mesh.add_property(splitFrom);
  for (auto f : mesh.faces()) mesh.property(splitFrom, f) = f.idx();
  if (surface.intakeTriangle.empty())
    for (auto f : mesh.faces()) {
      std::array<int32_t, 3> vertices{};
      int k = 0;
      for (auto v : mesh.fv_range(f)) vertices[k++] = v.idx();
      surface.intakeTriangle.push_back(vertices);
    }
  for (auto e : toSplit) {
    const Vec3 mid = 0.5 * (mesh.point(e.v0()) + mesh.point(e.v1()));
    mesh.split_copy(e, mesh.add_vertex(mid));
  }
  for (std::vector<int32_t>* perTriangle : {&surface.triangleToInputFace, &surface.componentOfFace})
    perTriangle->resize(mesh.n_faces());
  surface.intakeTriangle.resize(mesh.n_faces());
  for (auto f : mesh.faces()) {  // new faces come after every face they were split from
    const int from = mesh.property(splitFrom, f);
    if (from == f.idx()) continue;
    surface.intakeTriangle[f.idx()] = surface.intakeTriangle[from];
    surface.triangleToInputFace[f.idx()] = surface.triangleToInputFace[from];
    surface.componentOfFace[f.idx()] = surface.componentOfFace[from];
  }
  mesh.remove_property(splitFrom);
  surface.vertexToInput.resize(mesh.n_vertices(), -1);
  surface.info.featureSplitEdges += toSplit.size();
  return toSplit.size();
}

}  // namespace quadmatch
