#include "quadmatch/debug_output.h"

#include <charconv>
#include <cstdio>
#include <fstream>
#include <numeric>
#include <string>

#include "quadmatch/errors.h"

namespace quadmatch {
namespace {

/// Text built in memory with std::to_chars (the shortest digits that read back as the same double)
/// and written at once: the layout OBJ at 100k triangles in a tenth of the stream's time.
class TextBuffer {
 public:
  TextBuffer& operator<<(const char* text) {
    text_ += text;
    return *this;
  }
  TextBuffer& operator<<(const std::string& text) {
    text_ += text;
    return *this;
  }
  template <typename Number>
  TextBuffer& operator<<(Number value) {
    char digits[32];
    const auto end = std::to_chars(digits, digits + sizeof(digits), value).ptr;
    text_.append(digits, end);
    return *this;
  }
  void write(const std::string& path) const {
    FILE* file = std::fopen(path.c_str(), "wb");
    if (!file) throw InputError("cannot write '" + path + "'");
    const bool complete = std::fwrite(text_.data(), 1, text_.size(), file) == text_.size();
    if (std::fclose(file) != 0 || !complete) throw InputError("could not write all of '" + path + "' (disk full?)");
  }

 private:
  std::string text_;
};

}  // namespace

void closeWritten(std::ofstream& out, const std::string& path) {
  out.close();
  if (!out) throw InputError("could not write all of '" + path + "' (disk full?)");
}

void writeFieldObj(const TriMesh& mesh, const CrossField& field, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw InputError("cannot write '" + path + "'");
  const FaceFrames frames = computeFaceFrames(mesh);
  double meanEdge = 0;
  for (auto e : mesh.edges()) meanEdge += mesh.calc_edge_length(e);
  meanEdge /= double(std::max<size_t>(1, mesh.n_edges()));
  const double arm = 0.35 * meanEdge;
  out << "# QuadMatch cross field: 2 segments per face; singular vertices as points\n";
  size_t next = 1;
  for (auto f : mesh.faces()) {
    const Vec3 c = mesh.calc_face_centroid(f);
    const Vec3 a = frames.vector(f.idx(), field.direction[f.idx()]) * arm;
    const Vec3 b = frames.vector(f.idx(), field.direction[f.idx()] * Complex(0, 1)) * arm;
    for (const Vec3& p : {c - a, c + a, c - b, c + b}) out << "v " << p[0] << " " << p[1] << " " << p[2] << "\n";
    out << "l " << next << " " << next + 1 << "\nl " << next + 2 << " " << next + 3 << "\n";
    next += 4;
  }
  for (const auto& s : field.singularities) {
    const Vec3 p = mesh.point(OpenMesh::VertexHandle(s.vertex));
    out << "v " << p[0] << " " << p[1] << " " << p[2] << "\np " << next++ << "\n";
  }
  closeWritten(out, path);
}

void writeParameterizationObj(const TriMesh& mesh, const Parameterization& param, const std::string& path,
                              double scale) {
  std::ofstream out(path);
  if (!out) throw InputError("cannot write '" + path + "'");
  out.precision(12);
  out << "# QuadMatch parameterization: vt = uv x " << scale << " (one unit = " << param.h << " world units)\n";
  for (auto v : mesh.vertices()) {
    const Vec3 p = mesh.point(v);
    out << "v " << p[0] << " " << p[1] << " " << p[2] << "\n";
  }
  std::vector<int> vtIndex(mesh.n_halfedges(), 0);
  int next = 1;
  for (auto h : mesh.halfedges()) {
    if (h.is_boundary()) continue;
    out << "vt " << param.toUnits(param.cornerUV[h.idx()][0]) * scale << " "
        << param.toUnits(param.cornerUV[h.idx()][1]) * scale << "\n";
    vtIndex[h.idx()] = next++;
  }
  for (auto f : mesh.faces()) {
    out << "f";
    for (auto h : f.halfedges()) out << " " << h.to().idx() + 1 << "/" << vtIndex[h.idx()];
    out << "\n";
  }
  closeWritten(out, path);
}

namespace {
/// Named polylines as OBJ objects, one "l" per segment (some readers, Blender's, take two indices only).
void writePolylines(const std::string& path, const std::string& header,
                    const std::vector<std::pair<std::string, const std::vector<Vec3>*>>& lines) {
  std::ofstream out(path);
  if (!out) throw InputError("cannot write '" + path + "'");
  out << "# " << header << "\n";
  size_t next = 1;
  for (const auto& [name, points] : lines) {
    if (points->size() < 2) continue;
    out << "o " << name << "\n";
    for (const Vec3& p : *points) out << "v " << p[0] << " " << p[1] << " " << p[2] << "\n";
    for (size_t k = 0; k + 1 < points->size(); ++k) out << "l " << next + k << " " << next + k + 1 << "\n";
    next += points->size();
  }
  closeWritten(out, path);
}
}  // namespace

void writeSeparatricesObj(const SingularityGraph& graph, const std::string& path) {
  std::vector<std::pair<std::string, const std::vector<Vec3>*>> lines;
  for (const auto& trace : graph.traces) lines.emplace_back("port_" + std::to_string(trace.port), &trace.polyline);
  writePolylines(path, "QuadMatch open separatrices: one polyline per port", lines);
}

void writeCurvesObj(const SeparatrixGeometry& geometry, const std::string& path) {
  std::vector<std::pair<std::string, const std::vector<Vec3>*>> lines;
  for (const auto& curve : geometry.curves)
    lines.emplace_back(curve.closed ? "feature_loop_" + std::to_string(kFeatureLoopCurve - curve.edge)
                                    : "separatrix_" + std::to_string(curve.edge),
                       &curve.points);
  writePolylines(path, "QuadMatch layout curves: the chosen separatrices", lines);
}

void writeLayoutObj(const PatchLayout& layout, const std::string& path, const OutputPolygons* polygons) {
  TextBuffer out;
  out << "# QuadMatch layout: " << layout.patches << " patches" << (layout.valid ? "" : " (NOT a valid quad layout)")
      << "\n";
  for (auto v : layout.mesh.vertices()) {
    const Vec3 p = layout.mesh.point(v);
    out << "v " << p[0] << " " << p[1] << " " << p[2] << "\n";
  }
  const bool uv = layout.patchUV.size() == layout.mesh.n_halfedges();
  std::vector<int> vt(layout.mesh.n_halfedges(), 0);
  if (uv) {
    int next = 1;
    for (auto h : layout.mesh.halfedges()) {
      if (h.is_boundary()) continue;
      out << "vt " << layout.patchUV[h.idx()][0] << " " << layout.patchUV[h.idx()][1] << "\n";
      vt[h.idx()] = next++;
    }
  }
  // The faces to write: the given polygons (corners 3 f + k of the split triangles), else the triangles.
  std::vector<int> halfedgeOfCorner(3 * layout.mesh.n_faces());
  for (auto f : layout.mesh.faces()) {
    int k = 0;
    for (auto h : layout.mesh.fh_range(f)) halfedgeOfCorner[3 * size_t(f.idx()) + size_t(k++)] = h.idx();
  }
  OutputPolygons triangles;
  if (!polygons) {
    triangles.corner.resize(halfedgeOfCorner.size());
    std::iota(triangles.corner.begin(), triangles.corner.end(), 0);
    triangles.loopTotal.assign(layout.mesh.n_faces(), 3);
    triangles.triangle.resize(layout.mesh.n_faces());
    std::iota(triangles.triangle.begin(), triangles.triangle.end(), 0);
    polygons = &triangles;
  }
  const auto& [corner, loopTotal, triangle, whole] = *polygons;
  std::vector<size_t> loopStart(loopTotal.size() + 1, 0);
  for (size_t q = 0; q < loopTotal.size(); ++q) loopStart[q + 1] = loopStart[q] + size_t(loopTotal[q]);
  std::vector<std::vector<size_t>> byPatch(layout.patches);
  for (size_t q = 0; q < triangle.size(); ++q) byPatch[layout.patchOfFace[triangle[q]]].push_back(q);
  for (size_t p = 0; p < byPatch.size(); ++p) {
    out << "g patch_" << p << "\n";
    for (size_t q : byPatch[p]) {
      out << "f";
      for (size_t l = loopStart[q]; l < loopStart[q + 1]; ++l) {
        const int h = halfedgeOfCorner[size_t(corner[l])];
        out << " " << layout.mesh.to_vertex_handle(OpenMesh::HalfedgeHandle(h)).idx() + 1;
        if (uv) out << "/" << vt[h];
      }
      out << "\n";
    }
  }
  out.write(path);
}

void writeQuadMeshObj(const QuadMesh& quads, const std::string& path) {
  TextBuffer out;
  out << "# QuadMatch quad mesh: " << quads.quads.size() << " quads in " << quads.gridSize.size() << " patches\n";
  for (const Vec3& p : quads.points) out << "v " << p[0] << " " << p[1] << " " << p[2] << "\n";
  for (const auto& uv : quads.uv) out << "vt " << uv[0] << " " << uv[1] << "\n";
  int patch = -1;
  for (size_t q = 0; q < quads.quads.size(); ++q) {
    if (quads.patchOfQuad[q] != patch) out << "g patch_" << (patch = quads.patchOfQuad[q]) << "\n";
    out << "f";
    for (size_t k = 0; k < 4; ++k) out << " " << quads.quads[q][k] + 1 << "/" << quads.quadUV[q][k] + 1;
    out << "\n";
  }
  out.write(path);
}

void writeShape(const Shape& shape, const std::string& objPath, const std::string& sharpPath) {
  std::ofstream out(objPath);
  if (!out) throw InputError("cannot write '" + objPath + "'");
  out.precision(17);
  for (const auto& p : shape.arrays.vertices) out << "v " << p[0] << " " << p[1] << " " << p[2] << "\n";
  size_t k = 0;
  for (int32_t n : shape.arrays.faceSizes) {
    out << "f";
    for (int32_t i = 0; i < n; ++i) out << " " << shape.arrays.faceIndices[k++] + 1;
    out << "\n";
  }
  closeWritten(out, objPath);
  if (sharpPath.empty()) return;
  std::ofstream sharp(sharpPath);
  if (!sharp) throw InputError("cannot write '" + sharpPath + "'");
  sharp << "# sharp edges: two 0-based vertex indices per line\n";
  for (const auto& e : shape.sharpEdges) sharp << e[0] << " " << e[1] << "\n";
  closeWritten(sharp, sharpPath);
}

}  // namespace quadmatch
