#include "quadmatch/geometry.h"

#include <cmath>

namespace quadmatch {

FaceFrames computeFaceFrames(const TriMesh& mesh) {
  FaceFrames frames;
  const size_t nf = mesh.n_faces();
  frames.e1.resize(nf);
  frames.e2.resize(nf);
  frames.normal.resize(nf);
  frames.area.resize(nf);
  for (auto f : mesh.faces()) {
    auto h = f.halfedge();
    const Vec3 p0 = mesh.point(h.from()), p1 = mesh.point(h.to()), p2 = mesh.point(h.next().to());
    Vec3 n = cross(p1 - p0, p2 - p0);
    frames.area[f.idx()] = 0.5 * n.norm();
    n.normalize();
    Vec3 e1 = (p1 - p0).normalized();
    frames.normal[f.idx()] = n;
    frames.e1[f.idx()] = e1;
    frames.e2[f.idx()] = cross(n, e1);
  }
  frames.transport.assign(mesh.n_halfedges(), Complex(1.0, 0.0));
  for (auto h : mesh.halfedges()) {
    if (h.is_boundary() || h.opp().is_boundary()) continue;
    const Vec3 edge = mesh.point(h.to()) - mesh.point(h.from());
    const Complex inF = frames.coordinate(h.face().idx(), edge);
    const Complex inG = frames.coordinate(h.opp().face().idx(), edge);
    Complex r = inG / inF;
    frames.transport[h.idx()] = r / std::abs(r);
  }
  return frames;
}

SurfacePoint SurfacePoint::onHalfedge(const TriMesh& mesh, OpenMesh::HalfedgeHandle h, double t) {
  // Points within 1e-6 (of the edge length) of an end are that vertex: the arrangement must not create slivers there.
  if (t <= 1e-6) return atVertex(mesh.from_vertex_handle(h).idx());
  if (t >= 1.0 - 1e-6) return atVertex(mesh.to_vertex_handle(h).idx());
  const auto e = mesh.edge_handle(h);
  const bool forward = mesh.halfedge_handle(e, 0) == h;
  return {-1, e.idx(), forward ? t : 1.0 - t};
}

Vec3 SurfacePoint::position(const TriMesh& mesh) const {
  if (vertex >= 0) return mesh.point(OpenMesh::VertexHandle(vertex));
  const auto h = mesh.halfedge_handle(OpenMesh::EdgeHandle(edge), 0);
  const Vec3 a = mesh.point(mesh.from_vertex_handle(h)), b = mesh.point(mesh.to_vertex_handle(h));
  return a + (b - a) * t;
}

double cornerAngle(const TriMesh& mesh, OpenMesh::HalfedgeHandle h) {
  const Vec3 p = mesh.point(mesh.to_vertex_handle(h));
  const Vec3 a = mesh.point(mesh.from_vertex_handle(h)) - p;
  const Vec3 b = mesh.point(mesh.to_vertex_handle(mesh.next_halfedge_handle(h))) - p;
  return std::atan2(cross(a, b).norm(), dot(a, b));
}

FaceGradient faceGradient(const TriMesh& mesh, const FaceFrames& frames, OpenMesh::FaceHandle f) {
  FaceGradient fg;
  OpenMesh::HalfedgeHandle h = mesh.halfedge_handle(f);
  std::array<Vec3, 3> q;
  for (int k = 0; k < 3; ++k) {
    fg.corner[k] = h;
    q[k] = mesh.point(mesh.to_vertex_handle(h));
    h = mesh.next_halfedge_handle(h);
  }
  const Vec3& n = frames.normal[f.idx()];
  const double twiceArea = 2.0 * std::max(frames.area[f.idx()], 1e-300);
  for (int k = 0; k < 3; ++k) {
    const Vec3 e = q[(k + 2) % 3] - q[(k + 1) % 3];  // edge opposite corner k, CCW
    fg.g[k] = cross(n, e) / twiceArea;
  }
  return fg;
}

}  // namespace quadmatch
