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

  // Each triangle's intake triangle travels with it through the splits (split_copy copies face
  // properties to the new faces); the kept edges keep their handles.
  OpenMesh::FPropHandleT<std::array<int32_t, 3>> origin;
  mesh.add_property(origin);
  for (auto f : mesh.faces()) {
    std::array<int32_t, 3> vertices{};
    int k = 0;
    for (auto v : mesh.fv_range(f)) vertices[k++] = v.idx();
    mesh.property(origin, f) = surface.intakeTriangle.empty() ? vertices : surface.intakeTriangle[f.idx()];
  }
  std::vector<int32_t> inputFace = surface.triangleToInputFace, component = surface.componentOfFace;
  OpenMesh::FPropHandleT<int32_t> inputFaceOf, componentOf;
  mesh.add_property(inputFaceOf);
  mesh.add_property(componentOf);
  for (auto f : mesh.faces()) {
    mesh.property(inputFaceOf, f) = inputFace[f.idx()];
    mesh.property(componentOf, f) = component[f.idx()];
  }
  for (auto e : toSplit) {
    const Vec3 mid = 0.5 * (mesh.point(e.v0()) + mesh.point(e.v1()));
    mesh.split_copy(e, mesh.add_vertex(mid));
  }
  surface.intakeTriangle.resize(mesh.n_faces());
  surface.triangleToInputFace.resize(mesh.n_faces());
  surface.componentOfFace.resize(mesh.n_faces());
  for (auto f : mesh.faces()) {
    surface.intakeTriangle[f.idx()] = mesh.property(origin, f);
    surface.triangleToInputFace[f.idx()] = mesh.property(inputFaceOf, f);
    surface.componentOfFace[f.idx()] = mesh.property(componentOf, f);
  }
  mesh.remove_property(origin);
  mesh.remove_property(inputFaceOf);
  mesh.remove_property(componentOf);
  surface.vertexToInput.resize(mesh.n_vertices(), -1);
  surface.info.featureSplitEdges += toSplit.size();
  return toSplit.size();
}

}  // namespace quadmatch
