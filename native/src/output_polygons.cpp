#include "quadmatch/output_polygons.h"

#include <algorithm>

namespace quadmatch {

namespace {

/// The input vertex a corner of the split mesh sits on, or -1 (a vertex the split or the feature
/// refinement made): its barycentric weight in the intake triangle is exactly 1 at one vertex.
int32_t inputVertexOfCorner(const SurfaceMesh& surface, const SourceCorners& source, size_t face, int k) {
  const auto& w = source.weights[face][k];
  const int heaviest = int(std::max_element(w.begin(), w.end()) - w.begin());
  if (w[heaviest] != 1.0) return -1;
  return surface.vertexToInput[source.triangleVertices[face][heaviest]];
}

}  // namespace

OutputPolygons computeOutputPolygons(const MeshArrays& input, const SurfaceMesh& surface, const PatchLayout& layout,
                                     const SourceCorners& source) {
  const auto& mesh = layout.mesh;
  const size_t nf = mesh.n_faces(), np = input.numFaces();
  std::vector<size_t> polygonStart(np + 1, 0);
  for (size_t p = 0; p < np; ++p) polygonStart[p + 1] = polygonStart[p] + size_t(input.faceSizes[p]);

  // Per split triangle: its input polygon, its corners' input vertices and halfedges.
  std::vector<int32_t> polygonOf(nf);
  std::vector<std::array<int32_t, 3>> cornerVertex(nf);
  std::vector<std::array<int, 3>> cornerHalfedge(nf);
  for (auto f : mesh.faces()) {
    const size_t i = size_t(f.idx());
    polygonOf[i] = surface.triangleToInputFace[layout.originalFace[i]];
    int k = 0;
    for (auto h : mesh.fh_range(f)) {
      cornerHalfedge[i][k] = h.idx();
      cornerVertex[i][k] = inputVertexOfCorner(surface, source, i, k);
      ++k;
    }
  }
  // A polygon can stay whole when it has exactly its n - 2 triangles, all in one patch and with
  // input vertices only (the split made nothing inside it).
  std::vector<int32_t> count(np, 0), patch(np, -1), firstTriangle(np, -1);
  std::vector<char> whole(np, 1);
  for (size_t i = 0; i < nf; ++i) {
    const int32_t p = polygonOf[i];
    if (count[p]++ == 0) {
      patch[p] = layout.patchOfFace[i];
      firstTriangle[p] = int32_t(i);
    }
    if (layout.patchOfFace[i] != patch[p]) whole[p] = 0;
    for (int k = 0; k < 3; ++k)
      if (cornerVertex[i][k] < 0) whole[p] = 0;
  }
  const bool haveUV = layout.patchUV.size() == mesh.n_halfedges();
  std::vector<std::vector<size_t>> trianglesOf(np);
  for (size_t i = 0; i < nf; ++i)
    if (whole[polygonOf[i]]) trianglesOf[polygonOf[i]].push_back(i);
  // Per whole polygon, the triangle corner at each of its vertices, in its own order.
  std::vector<std::vector<int32_t>> loops(np);
  for (size_t p = 0; p < np; ++p) {
    const int32_t n = input.faceSizes[p];
    if (!haveUV || n <= 3 || count[p] != n - 2 || !whole[p]) {
      whole[p] = 0;
      continue;
    }
    auto& loop = loops[p];
    for (int32_t j = 0; j < n && whole[p]; ++j) {
      const int32_t vertex = input.faceIndices[polygonStart[p] + size_t(j)];
      int32_t found = -1;
      for (size_t i : trianglesOf[p])
        for (int k = 0; k < 3 && found < 0; ++k)
          if (cornerVertex[i][k] == vertex) found = int32_t(3 * i + size_t(k));
      if (found < 0) whole[p] = 0;
      loop.push_back(found);
    }
    for (int32_t j = 0; j < n && whole[p]; ++j) {
      const auto& a = layout.patchUV[cornerHalfedge[loop[j] / 3][loop[j] % 3]];
      const int32_t j1 = loop[(j + 1) % n], j2 = loop[(j + 2) % n];
      const auto& b = layout.patchUV[cornerHalfedge[j1 / 3][j1 % 3]];
      const auto& c = layout.patchUV[cornerHalfedge[j2 / 3][j2 % 3]];
      const double turn = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
      if (!(turn > 1e-12)) whole[p] = 0;
    }
  }
  OutputPolygons out;
  out.corner.reserve(3 * nf);
  for (size_t i = 0; i < nf; ++i) {
    const int32_t p = polygonOf[i];
    if (!whole[p]) {
      for (int k = 0; k < 3; ++k) out.corner.push_back(int32_t(3 * i + size_t(k)));
      out.loopTotal.push_back(3);
      out.triangle.push_back(int32_t(i));
    } else if (firstTriangle[p] == int32_t(i)) {
      out.corner.insert(out.corner.end(), loops[p].begin(), loops[p].end());
      out.loopTotal.push_back(int32_t(loops[p].size()));
      out.triangle.push_back(int32_t(i));
      ++out.wholeInputPolygons;
    }
  }
  return out;
}

}  // namespace quadmatch
