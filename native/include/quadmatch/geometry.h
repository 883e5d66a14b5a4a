// Per-face tangent frames and the discrete Levi-Civita transport between adjacent faces.
// Face frame: e1 along the face's first halfedge, e2 = n x e1. A tangent vector w has the complex
// coordinate <w,e1> + i <w,e2> in that face.
#pragma once
#include <complex>
#include <vector>

#include "quadmatch/mesh.h"

namespace quadmatch {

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

/// Interior angle of the face of halfedge h at the vertex h points to.
double cornerAngle(const TriMesh& mesh, OpenMesh::HalfedgeHandle h);

}  // namespace quadmatch
