#include "quadmatch/geometry.h"

#include <dlfcn.h>

#include <Eigen/CholmodSupport>
#include <Eigen/Sparse>
#include <algorithm>
#include <array>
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

std::vector<OpenMesh::HalfedgeHandle> cornersCCW(const TriMesh& mesh, OpenMesh::VertexHandle v) {
  std::vector<OpenMesh::HalfedgeHandle> corners;
  OpenMesh::HalfedgeHandle start = mesh.opposite_halfedge_handle(mesh.halfedge_handle(v));
  if (mesh.is_boundary(v))
    while (!mesh.is_boundary(mesh.opposite_halfedge_handle(mesh.next_halfedge_handle(start))))
      start = mesh.opposite_halfedge_handle(mesh.next_halfedge_handle(start));
  OpenMesh::HalfedgeHandle h = start;
  do {
    corners.push_back(h);
    const OpenMesh::HalfedgeHandle opp = mesh.opposite_halfedge_handle(h);
    if (mesh.is_boundary(opp)) break;
    h = mesh.prev_halfedge_handle(opp);
  } while (h != start);
  return corners;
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

std::vector<int> vertexComponents(const TriMesh& mesh, int* count) {
  std::vector<int> component(mesh.n_vertices(), -1);
  int components = 0;
  std::vector<int> stack;
  for (auto seed : mesh.vertices()) {
    if (component[seed.idx()] >= 0) continue;
    component[seed.idx()] = components;
    stack.assign(1, seed.idx());
    while (!stack.empty()) {
      const OpenMesh::VertexHandle v(stack.back());
      stack.pop_back();
      for (auto w : mesh.vv_range(v))
        if (component[w.idx()] < 0) {
          component[w.idx()] = components;
          stack.push_back(w.idx());
        }
    }
    ++components;
  }
  if (count) *count = components;
  return component;
}

std::vector<double> componentDiagonals(const TriMesh& mesh, const std::vector<int>& componentOf, int count) {
  std::vector<Vec3> lo(static_cast<size_t>(count)), hi(static_cast<size_t>(count));
  std::vector<char> seen(size_t(count), 0);
  for (auto v : mesh.vertices()) {
    const int c = componentOf[v.idx()];
    if (c < 0) continue;
    if (!seen[c]) lo[c] = hi[c] = mesh.point(v);
    seen[c] = 1;
    lo[c].minimize(mesh.point(v));
    hi[c].maximize(mesh.point(v));
  }
  std::vector<double> diagonal(size_t(count), 0.0);
  for (int c = 0; c < count; ++c)
    if (seen[c]) diagonal[c] = (hi[c] - lo[c]).norm();
  return diagonal;
}

namespace {

/// Corners per face (vertex and the edge opposite it).
void faceCorners(const TriMesh& mesh, std::vector<std::array<int, 3>>& faceVertex,
                 std::vector<std::array<int, 3>>& faceEdge) {
  faceVertex.resize(mesh.n_faces());
  faceEdge.resize(mesh.n_faces());
  for (auto f : mesh.faces()) {
    int k = 0;
    for (auto h : f.halfedges()) {
      faceVertex[f.idx()][k] = h.from().idx();
      faceEdge[f.idx()][(k + 2) % 3] = h.edge().idx();  // h runs from corner k to k + 1: opposite k + 2
      ++k;
    }
  }
}

/// Lumped mass (a third of the adjacent areas, at least 1e-9 of the mean: an isolated vertex keeps
/// a positive diagonal) per vertex and cotan weight (unclamped) per edge of the surface with vertex
/// positions x.
void massAndCotanWeights(const std::vector<std::array<int, 3>>& faceVertex,
                         const std::vector<std::array<int, 3>>& faceEdge, const std::vector<Vec3>& x,
                         std::vector<double>& mass, std::vector<double>& weight) {
  std::fill(mass.begin(), mass.end(), 0.0);
  std::fill(weight.begin(), weight.end(), 0.0);
  for (size_t f = 0; f < faceVertex.size(); ++f) {
    const auto& v = faceVertex[f];
    const double doubleArea = cross(x[v[1]] - x[v[0]], x[v[2]] - x[v[0]]).norm();
    if (!(doubleArea > 0)) continue;  // a collapsed face adds neither mass nor stiffness
    for (int k = 0; k < 3; ++k) {
      mass[v[k]] += doubleArea / 6.0;
      const Vec3 a = x[v[(k + 1) % 3]] - x[v[k]], b = x[v[(k + 2) % 3]] - x[v[k]];
      weight[faceEdge[f][k]] += 0.5 * dot(a, b) / doubleArea;  // cot of the corner at v[k], halved
    }
  }
  double meanMass = 0;
  for (double m : mass) meanMass += m;
  meanMass = std::max(meanMass / double(std::max<size_t>(mass.size(), 1)), 1e-300);
  for (double& m : mass) m = std::max(m, 1e-9 * meanMass);
}

}  // namespace

VertexDiffusion diffuseVertexQuantity(const TriMesh& mesh, const std::vector<double>& amount, double time,
                                      bool uniformWeights, OrderingCache* orderings) {
  const int nv = int(mesh.n_vertices());
  std::vector<std::array<int, 3>> faceVertex, faceEdge;
  faceCorners(mesh, faceVertex, faceEdge);
  std::vector<Vec3> x(nv);
  for (auto v : mesh.vertices()) x[v.idx()] = mesh.point(v);
  std::vector<double> mass(nv), weight(mesh.n_edges());
  massAndCotanWeights(faceVertex, faceEdge, x, mass, weight);
  if (uniformWeights) std::fill(weight.begin(), weight.end(), kUniformDiffusionWeight);
  {
    // A component far smaller than the diffusion's reach (a stray triangle 1e-3 across beside a
    // frame 300 across, diffused for 1e4 squared diagonals by the trivial connection) has masses
    // below rounding against its weights: its block is singular in floating point, and the
    // factorization failed (there below 1e-16 of it). Masses are kept at least 1e-14 of the
    // time-scaled mean weight: for the longest diffusion, the trivial connection's (1e4 squared
    // diagonals), a vertex area below 6e-11 squared diagonals; a surface's vertices have ~1/V.
    double weightSum = 0;
    for (double w : weight) weightSum += std::max(w, 0.0);
    const double floor = 1e-14 * time * weightSum / double(std::max<size_t>(weight.size(), 1));
    for (double& m : mass) m = std::max(m, floor);
  }
  // (M + t L) y = amount (y: the amount per area after the flow), then M y: the total is kept
  // because L's columns sum to zero.
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(3 * mesh.n_edges() + nv);
  for (int i = 0; i < nv; ++i) triplets.emplace_back(i, i, mass[i]);
  for (auto e : mesh.edges()) {
    const double w = time * std::max(weight[e.idx()], 0.0);
    const int i = e.v0().idx(), j = e.v1().idx();
    triplets.emplace_back(i, j, -w);
    triplets.emplace_back(j, i, -w);
    triplets.emplace_back(i, i, w);
    triplets.emplace_back(j, j, w);
  }
  Eigen::SparseMatrix<double> A(nv, nv);
  A.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::VectorXd y;
  if (!solveSymmetricPositive(A, Eigen::Map<const Eigen::VectorXd>(amount.data(), nv), y, orderings))
    throw SolverError("diffusion: factorization failed");
  VertexDiffusion result;
  result.spread.resize(nv);
  for (int i = 0; i < nv; ++i) result.spread[i] = mass[i] * y[i];
  // M y = amount - t L y: what each vertex lost went along its edges, t w_e (y_i - y_j) from i to j.
  result.edgeFlow.resize(mesh.n_edges());
  for (auto e : mesh.edges()) {
    const auto h = mesh.halfedge_handle(e, 0);
    result.edgeFlow[e.idx()] = time * std::max(weight[e.idx()], 0.0) *
                               (y[mesh.from_vertex_handle(h).idx()] - y[mesh.to_vertex_handle(h).idx()]);
  }
  return result;
}

void reserveSolverWorkspace() {
  Eigen::SparseMatrix<double> one(1, 1);
  one.insert(0, 0) = 1.0;
  CholmodLLT<double> solver;
  solver.compute(one, nullptr);
}

namespace {
// OpenBLAS's thread-count calls, when OpenBLAS is the BLAS this process has loaded (it is found, not
// linked: another BLAS leaves both null).
struct OpenBlasThreads {
  int (*get)() = nullptr;
  void (*set)(int) = nullptr;
  OpenBlasThreads() {
    void* library = dlopen("libopenblas.so.0", RTLD_LAZY | RTLD_NOLOAD);
    if (!library) return;
    get = reinterpret_cast<int (*)()>(dlsym(library, "openblas_get_num_threads"));
    set = reinterpret_cast<void (*)(int)>(dlsym(library, "openblas_set_num_threads"));
    if (!get || !set) {
      get = nullptr;
      set = nullptr;
    }
    dlclose(library);  // (it stays loaded: CHOLMOD needs it)
  }
};
const OpenBlasThreads& openBlasThreads() {
  static const OpenBlasThreads threads;
  return threads;
}
}  // namespace

OneBlasThread::OneBlasThread() {
  const OpenBlasThreads& blas = openBlasThreads();
  if (!blas.get) return;
  const int threads = blas.get();
  if (threads <= 1) return;
  previous_ = threads;
  blas.set(1);
}

OneBlasThread::~OneBlasThread() {
  if (previous_ > 1) openBlasThreads().set(previous_);
}

TriMesh meanCurvatureFlowCopy(const TriMesh& mesh, double time, int steps, OrderingCache* orderings) {
  const int nv = int(mesh.n_vertices());
  const double dt = time / std::max(steps, 1);
  std::vector<Vec3> x(nv);
  for (auto v : mesh.vertices()) x[v.idx()] = mesh.point(v);
  // Corners per face (vertex and the edge opposite it), and the matrix's fixed pattern: the lower
  // triangle of M + dt L, each column's diagonal first. Built once, refilled each step.
  std::vector<std::array<int, 3>> faceVertex, faceEdge;
  faceCorners(mesh, faceVertex, faceEdge);
  std::vector<Eigen::Triplet<double>> pattern;
  pattern.reserve(mesh.n_edges() + nv);
  for (int i = 0; i < nv; ++i) pattern.emplace_back(i, i, 1.0);
  for (auto e : mesh.edges()) {
    const int i = e.v0().idx(), j = e.v1().idx();
    pattern.emplace_back(std::max(i, j), std::min(i, j), 1.0);
  }
  Eigen::SparseMatrix<double> A(nv, nv);
  A.setFromTriplets(pattern.begin(), pattern.end());
  // Position of each entry in A's value array: the diagonal per vertex, the off-diagonal per edge.
  std::vector<int> diagonalSlot(nv), edgeSlot(mesh.n_edges());
  auto slot = [&](int row, int col) {
    const int* rows = A.innerIndexPtr();
    const int begin = A.outerIndexPtr()[col], end = A.outerIndexPtr()[col + 1];
    return int(std::lower_bound(rows + begin, rows + end, row) - rows);
  };
  for (int i = 0; i < nv; ++i) diagonalSlot[i] = slot(i, i);
  for (auto e : mesh.edges()) {
    const int i = e.v0().idx(), j = e.v1().idx();
    edgeSlot[e.idx()] = slot(std::max(i, j), std::min(i, j));
  }
  CholmodLLT<double> solver;
  std::vector<double> mass(nv), weight(mesh.n_edges());
  Eigen::MatrixXd rhs(nv, 3);
  for (int step = 0; step < steps; ++step) {
    // (M + dt L) x = M x0: M lumped (a third of the adjacent areas), L the cotan Laplacian with its
    // negative weights clamped to 0 (positive definite on obtuse meshes).
    massAndCotanWeights(faceVertex, faceEdge, x, mass, weight);  // (an isolated vertex stays put)
    double* values = A.valuePtr();
    for (int i = 0; i < nv; ++i) {
      values[diagonalSlot[i]] = mass[i];
      for (int k = 0; k < 3; ++k) rhs(i, k) = mass[i] * x[i][k];
    }
    for (auto e : mesh.edges()) {
      const double w = dt * std::max(weight[e.idx()], 0.0);
      values[edgeSlot[e.idx()]] = -w;
      values[diagonalSlot[e.v0().idx()]] += w;
      values[diagonalSlot[e.v1().idx()]] += w;
    }
    {
      const SerialOpenMPRegions serial;
      if (step == 0) solver.analyzePattern(A, orderings);
      solver.factorize(A);
    }
    // A flow that has collapsed the surface (a spike far larger than the rest: a flat L-shape with
    // one vertex 100 times as far out, pulled into a needle) has nearly flat triangles whose
    // weights can leave the matrix too ill-conditioned to factor (its 4th step there): the flow
    // stops at its last sound step instead (the copy is only guidance).
    if (!A.coeffs().allFinite() || solver.info() != Eigen::Success) break;
    const Eigen::MatrixXd solved = solver.solve(rhs);
    if (!solved.allFinite()) break;
    for (int i = 0; i < nv; ++i) x[i] = Vec3(solved(i, 0), solved(i, 1), solved(i, 2));
  }
  TriMesh smooth = mesh;
  for (auto v : smooth.vertices()) smooth.set_point(v, x[v.idx()]);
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
