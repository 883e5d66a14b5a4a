// Per-face tangent frames and the discrete Levi-Civita transport between adjacent faces.
// Face frame: e1 along the face's first halfedge, e2 = n x e1. A tangent vector w has the complex
// coordinate <w,e1> + i <w,e2> in that face.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <vector>

#include "quadmatch/mesh.h"

namespace quadmatch {

class OrderingCache;  // cholmod_ordering.h

using Complex = std::complex<double>;

struct FaceFrames {
  std::vector<Vec3> e1, e2, normal;  ///< #F
  std::vector<double> area;          ///< #F
  /// #H: r such that a tangent vector with coordinate a in face(h) has coordinate r*a in face(opp(h)).
  /// Unit modulus; undefined (1) on boundary halfedges.
  std::vector<Complex> transport;

  Complex coordinate(int face, const Vec3& w) const { return {dot(w, e1[face]), dot(w, e2[face])}; }
  Vec3 vector(int face, Complex c) const { return e1[face] * c.real() + e2[face] * c.imag(); }
};

FaceFrames computeFaceFrames(const TriMesh& mesh);

/// Per-face gradient operator: the gradient of the linear function with values X_k at the corners
/// of halfedges h_k (k = 0, 1, 2 from face.halfedge(), the corner at to_vertex(h_k)) is sum_k X_k g_k.
struct FaceGradient {
  std::array<Vec3, 3> g;
  std::array<OpenMesh::HalfedgeHandle, 3> corner;
};
FaceGradient faceGradient(const TriMesh& mesh, const FaceFrames& frames, OpenMesh::FaceHandle f);

/// A point on the surface: a vertex, or a point inside an edge at parameter t from the start of the
/// edge's first halfedge (0 < t < 1).
struct SurfacePoint {
  int vertex = -1;
  int edge = -1;
  double t = 0.0;

  static SurfacePoint atVertex(int v) { return {v, -1, 0.0}; }
  /// The point at fraction t from from(h) to to(h); snaps to a vertex at t = 0 or 1.
  static SurfacePoint onHalfedge(const TriMesh& mesh, OpenMesh::HalfedgeHandle h, double t);
  Vec3 position(const TriMesh& mesh) const;
  bool sameAs(const SurfacePoint& o) const {
    return vertex >= 0 ? vertex == o.vertex : (edge == o.edge && std::abs(t - o.t) < 1e-12);
  }
};

/// Signed angle from the plane vector a to b, in (-pi, pi] (counterclockwise positive).
inline double signedAngle(double ax, double ay, double bx, double by) {
  return std::atan2(ax * by - ay * bx, ax * bx + ay * by);
}

/// Interior angle of the face of halfedge h at the vertex h points to.
double cornerAngle(const TriMesh& mesh, OpenMesh::HalfedgeHandle h);

/// Corners (incoming halfedges) around v in CCW order; for a boundary vertex from the first face
/// (after the outgoing boundary edge) to the last.
std::vector<OpenMesh::HalfedgeHandle> cornersCCW(const TriMesh& mesh, OpenMesh::VertexHandle v);

/// Diagonal of the mesh's bounding box.
double boundingDiagonal(const TriMesh& mesh);

/// #V: the connected component of every vertex (0, 1, ... in the order of their first vertex);
/// `count` gets the number of components when given.
std::vector<int> vertexComponents(const TriMesh& mesh, int* count = nullptr);

/// The bounding-box diagonal of each of `count` components (`componentOf`: one per vertex, -1 for
/// none); 0 for a component without vertices.
std::vector<double> componentDiagonals(const TriMesh& mesh, const std::vector<int>& componentOf, int count);

/// A copy of the mesh (same connectivity) smoothed by implicit mean curvature flow for `time` (a
/// squared length), in `steps` backward-Euler steps with the cotan Laplacian (negative weights
/// clamped to 0) and lumped mass of each step's surface.
TriMesh meanCurvatureFlowCopy(const TriMesh& mesh, double time, int steps, OrderingCache* orderings = nullptr);

/// Makes the BLAS behind CHOLMOD reserve its work buffer now, with a factorization of a 1 x 1 matrix.
/// OpenBLAS reserves about 128 MB at its first factorization and, when that allocation fails, retries
/// forever: under a tight address-space limit (ulimit -v) a run hung where it should have run out of
/// memory. Reserved first, while the address space is free, a later shortage is a plain bad_alloc.
void reserveSolverWorkspace();

/// OpenBLAS (behind CHOLMOD) on one thread while this lives, as the CLI runs it (it sets
/// OPENBLAS_NUM_THREADS=1 before OpenBLAS starts): between the small dense blocks of a sparse
/// factorization its idle workers spin, so a second one is no faster and keeps another core busy (in
/// Blender, the one the interface has). The count it found is put back. Nothing without OpenBLAS.
class OneBlasThread {
 public:
  OneBlasThread();
  ~OneBlasThread();
  OneBlasThread(const OneBlasThread&) = delete;
  OneBlasThread& operator=(const OneBlasThread&) = delete;

 private:
  int previous_ = 0;  ///< 0: nothing was changed
};

struct VertexDiffusion {
  std::vector<double> spread;    ///< #V: the amount after the diffusion (the same total)
  std::vector<double> edgeFlow;  ///< #E: the amount that went along the edge, along its halfedge 0
};

/// Edge weight of the uniform Laplacian in diffuseVertexQuantity: the cotan weight of an edge
/// between two equilateral triangles, so that both diffuse alike on a regular mesh.
constexpr double kUniformDiffusionWeight = 0.57735026918962576;

/// A per-vertex amount (e.g. angle defects) spread by one backward-Euler step of heat diffusion for
/// `time` (a squared length), lumped mass, with the cotan Laplacian (negative weights clamped) or
/// the uniform one. Each vertex's change is exactly the net flow along its edges; with uniform
/// weights that flow is also the smallest (least squares) one that makes those changes.
VertexDiffusion diffuseVertexQuantity(const TriMesh& mesh, const std::vector<double>& amount, double time,
                                      bool uniformWeights = false, OrderingCache* orderings = nullptr);

}  // namespace quadmatch
