#include "quadmatch/refinement.h"

#include <cmath>

#include "quadmatch/geometry.h"
#include "quadmatch/quad_input.h"

namespace quadmatch {

namespace {

/// Splits the given edges (none a feature) at their midpoints and the given triangles at their
/// centroids (1 to 3), keeping the surface's maps.
void splitEdgesAndTriangles(SurfaceMesh& surface, const std::vector<OpenMesh::SmartEdgeHandle>& toSplit,
                            const std::vector<OpenMesh::SmartFaceHandle>& facesToSplit = {}) {
  TriMesh& mesh = surface.mesh;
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
  for (auto f : facesToSplit) {
    Vec3 centroid(0, 0, 0);
    for (auto v : mesh.fv_range(f)) centroid += mesh.point(v) / 3.0;
    mesh.split_copy(f, mesh.add_vertex(centroid));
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
}

/// The regions between features (faces joined across edges that are no feature) as region ids per
/// face, and for each region the quarter turns of index its interior must hold and the number of
/// vertices inside it. The index is the discrete Poincare-Hopf sum of a field aligned to the region's
/// sides: 4 chi(R) minus, at every corner of the side (a fan of the region's triangles at a feature
/// vertex, between two features), 2 - k quarter turns, k its angle in quarter turns (a straight side
/// 2: nothing; a right-angled corner 1: one quarter turn).
struct RegionCensus {
  std::vector<int> regionOfFace;
  std::vector<int> neededIndex4, interiorVertices;
};

RegionCensus takeRegionCensus(const TriMesh& mesh, const Features& features, const std::vector<char>& onFeature) {
  RegionCensus census;
  census.regionOfFace.assign(mesh.n_faces(), -1);
  std::vector<int> chi;  // V - E + F of each region cut along the features
  for (auto seed : mesh.faces()) {
    if (census.regionOfFace[seed.idx()] >= 0) continue;
    const int region = int(chi.size());
    chi.push_back(0);
    std::vector<OpenMesh::SmartFaceHandle> stack{seed};
    census.regionOfFace[seed.idx()] = region;
    while (!stack.empty()) {
      const auto f = stack.back();
      stack.pop_back();
      ++chi[region];
      for (auto h : mesh.fh_range(f)) {
        const auto e = h.edge();
        if (features.isFeatureEdge[e.idx()] || e.is_boundary()) {
          chi[region] -= 1;  // a side edge, once for each side
          continue;
        }
        if (h.idx() < h.opp().idx()) chi[region] -= 1;  // an inner edge, once
        const auto g = h.opp().face();
        if (census.regionOfFace[g.idx()] < 0) {
          census.regionOfFace[g.idx()] = region;
          stack.push_back(g);
        }
      }
    }
  }
  census.neededIndex4.assign(chi.size(), 0);
  census.interiorVertices.assign(chi.size(), 0);
  std::vector<int> cornerSum(chi.size(), 0);
  for (auto v : mesh.vertices()) {
    if (!onFeature[v.idx()]) {
      const auto h = v.halfedge();
      if (!h.is_valid()) continue;  // (intake keeps no isolated vertex)
      const int region = census.regionOfFace[(h.is_boundary() ? h.opp() : h).face().idx()];
      ++chi[region];
      ++census.interiorVertices[region];
      continue;
    }
    // The fans round v, each from one side edge to the next (outgoing halfedges counterclockwise).
    for (auto start : mesh.voh_range(v)) {
      const auto startEdge = start.edge();
      if (!(features.isFeatureEdge[startEdge.idx()] || startEdge.is_boundary()) || start.is_boundary()) continue;
      double angle = 0.0;
      auto h = start;
      const int region = census.regionOfFace[h.face().idx()];
      for (size_t guard = 0; guard < 1000; ++guard) {
        angle += cornerAngle(mesh, h.prev());
        h = h.prev().opp();
        if (features.isFeatureEdge[h.edge().idx()] || h.edge().is_boundary() || h.is_boundary()) break;
      }
      ++chi[region];  // the fan's copy of v
      const int quarters = std::max(1, int(std::lround(angle / (M_PI / 2))));
      cornerSum[region] += 2 - quarters;
    }
  }
  for (size_t r = 0; r < chi.size(); ++r) census.neededIndex4[r] = 4 * chi[r] - cornerSum[r];
  return census;
}

}  // namespace

size_t splitEdgesBetweenFeatures(SurfaceMesh& surface, const std::vector<int>& sharpEdges,
                                 const FeatureOptions& options) {
  if (isPureQuad(surface)) return 0;
  TriMesh& mesh = surface.mesh;
  const Features features = detectFeatures(mesh, sharpEdges, options, &surface.triangleToInputFace);
  const std::vector<char> onFeature = verticesOnFeatures(mesh, features);
  std::vector<OpenMesh::SmartEdgeHandle> toSplit;
  for (auto e : mesh.edges())
    if (!features.isFeatureEdge[e.idx()] && !features.isAngleNoise[e.idx()] && !e.is_boundary() &&
        onFeature[e.v0().idx()] && onFeature[e.v1().idx()])
      toSplit.push_back(e);
  if (toSplit.empty()) return 0;
  splitEdgesAndTriangles(surface, toSplit);
  surface.info.featureSplitEdges += toSplit.size();
  return toSplit.size();
}

size_t splitRegionsShortOfVertices(SurfaceMesh& surface, const std::vector<int>& sharpEdges,
                                   const FeatureOptions& options) {
  if (isPureQuad(surface)) return 0;
  TriMesh& mesh = surface.mesh;
  size_t split = 0, splitFaces = 0;
  for (int pass = 0; pass < 3; ++pass) {  // each pass at least doubles a short region's vertices
    const Features features = detectFeatures(mesh, sharpEdges, options, &surface.triangleToInputFace);
    const std::vector<char> onFeature = verticesOnFeatures(mesh, features);
    const RegionCensus census = takeRegionCensus(mesh, features, onFeature);
    std::vector<char> isShort(census.neededIndex4.size(), 0);
    bool anyShort = false;
    for (size_t r = 0; r < isShort.size(); ++r)
      if (census.neededIndex4[r] > census.interiorVertices[r]) {
        isShort[r] = 1;
        anyShort = true;
      }
    if (!anyShort) break;
    // In a short region: the edges at its inner vertices, or all its inner edges when it has none.
    // A lone triangle (a component of one face) has no such edge: it is split at its centroid. Not so
    // a triangle with three sharp sides inside a part: a tiny region that a singularity of its own
    // would crowd (in the CAD sweep such splits made Block at 45 degrees invalid and doubled the
    // patches of Mech holes shark); there the creases are let go as needed.
    std::vector<OpenMesh::SmartEdgeHandle> toSplit;
    std::vector<char> regionHasEdgeToSplit(isShort.size(), 0);
    for (auto e : mesh.edges()) {
      if (features.isFeatureEdge[e.idx()] || features.isAngleNoise[e.idx()] || e.is_boundary()) continue;
      const int region = census.regionOfFace[e.h0().face().idx()];
      if (!isShort[region]) continue;
      if (census.interiorVertices[region] == 0 || !onFeature[e.v0().idx()] || !onFeature[e.v1().idx()]) {
        toSplit.push_back(e);
        regionHasEdgeToSplit[region] = 1;
      }
    }
    // A short region with no edge to split is one triangle whose sides are all features or boundary.
    // Where every region of a component is such a facet (a low-poly model with its edges sharp:
    // Blender's 8-sided open cone at 30 degrees, a tetrahedron, an ico sphere), each is split at its
    // centroid (3 quads round it). Else they are slivers of a CAD part or noise of a scan, left to
    // the creases let go; so too where a component has other regions (the 8-sided cone with a fanned
    // cap: split, its sides gave 16 non-quad patches where the creases let go give a valid layout).
    auto isFacet = [&](int region) { return isShort[region] && !regionHasEdgeToSplit[region]; };
    int components = 0;
    const std::vector<int> componentOfVertex = vertexComponents(mesh, &components);
    auto componentOf = [&](OpenMesh::SmartFaceHandle f) { return componentOfVertex[f.halfedge().to().idx()]; };
    std::vector<char> allFacets(static_cast<size_t>(components), 1);  // every region of the component one
    for (auto f : mesh.faces())
      if (!isFacet(census.regionOfFace[f.idx()])) allFacets[componentOf(f)] = 0;
    // (A lone triangle, a component of one face, is such a component.)
    std::vector<OpenMesh::SmartFaceHandle> facesToSplit;
    for (auto f : mesh.faces())
      if (isFacet(census.regionOfFace[f.idx()]) && allFacets[componentOf(f)]) facesToSplit.push_back(f);
    if (toSplit.empty() && facesToSplit.empty()) break;
    splitEdgesAndTriangles(surface, toSplit, facesToSplit);
    split += toSplit.size();
    splitFaces += facesToSplit.size();
  }
  surface.info.regionSplitEdges += split;
  surface.info.regionSplitFaces += splitFaces;
  return split + splitFaces;
}

}  // namespace quadmatch
