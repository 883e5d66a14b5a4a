#include "quadmatch/geometry.h"

#include <Eigen/CholmodSupport>
#include <Eigen/Sparse>
#include <cmath>

#include "quadmatch/cholmod_ordering.h"
#include "quadmatch/errors.h"
#include "quadmatch/serial_openmp.h"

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

double boundingDiagonal(const TriMesh& mesh) {
  if (mesh.n_vertices() == 0) return 0.0;
  Vec3 lo = mesh.point(OpenMesh::VertexHandle(0)), hi = lo;
  for (auto v : mesh.vertices()) {
    lo.minimize(mesh.point(v));
    hi.maximize(mesh.point(v));
  }
  return (hi - lo).norm();
}

TriMesh meanCurvatureFlowCopy(const TriMesh& mesh, double time, int steps) {
  TriMesh smooth = mesh;
  const int nv = int(mesh.n_vertices());
  const double dt = time / std::max(steps, 1);
  // Every step's matrix has the mesh's pattern: one symbolic analysis, a numeric factorization per step.
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> solver;
  useAmdOrdering(solver.cholmod());
  for (int step = 0; step < steps; ++step) {
    // (M + dt L) x = M x0: M lumped (a third of the adjacent areas), L the cotan Laplacian.
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(4 * smooth.n_edges() + nv);
    std::vector<double> mass(nv, 0.0);
    for (auto f : smooth.faces()) {
      const double third = smooth.calc_face_area(f) / 3.0;
      for (auto v : f.vertices()) mass[v.idx()] += third;
    }
    for (auto e : smooth.edges()) {
      double w = 0;
      for (int side = 0; side < 2; ++side) {
        const auto h = e.halfedge(side);
        if (h.is_boundary()) continue;
        const Vec3 c = smooth.point(h.next().to());
        const Vec3 a = smooth.point(h.from()) - c, b = smooth.point(h.to()) - c;
        w += 0.5 * dot(a, b) / std::max(cross(a, b).norm(), 1e-300);
      }
      w = dt * std::max(w, 0.0);  // clamped: keeps the system positive definite on obtuse meshes
      const int i = e.v0().idx(), j = e.v1().idx();
      triplets.emplace_back(std::max(i, j), std::min(i, j), -w);
      triplets.emplace_back(i, i, w);
      triplets.emplace_back(j, j, w);
    }
    double meanMass = 0;
    for (double m : mass) meanMass += m;
    meanMass = std::max(meanMass / std::max(nv, 1), 1e-300);
    Eigen::MatrixXd rhs(nv, 3);
    for (int i = 0; i < nv; ++i) {
      const double m = std::max(mass[i], 1e-9 * meanMass);  // an isolated vertex stays where it is
      triplets.emplace_back(i, i, m);
      const Vec3 p = smooth.point(OpenMesh::VertexHandle(i));
      for (int k = 0; k < 3; ++k) rhs(i, k) = m * p[k];
    }
    Eigen::SparseMatrix<double> A(nv, nv);
    A.setFromTriplets(triplets.begin(), triplets.end());
    {
      const SerialOpenMPRegions serial;
      if (step == 0) solver.analyzePattern(A);
      solver.factorize(A);
    }
    if (solver.info() != Eigen::Success) throw SolverError("mean curvature flow: factorization failed");
    const Eigen::MatrixXd x = solver.solve(rhs);
    for (int i = 0; i < nv; ++i) smooth.set_point(OpenMesh::VertexHandle(i), Vec3(x(i, 0), x(i, 1), x(i, 2)));
  }
  return smooth;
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
