#include "quadmatch/given_parameterization.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "quadmatch/errors.h"
#include "quadmatch/geometry.h"

namespace quadmatch {

namespace {

// Bounds of a given uv (only its gradients are used, so its scale hardly matters): coordinates beyond
// about 1e13 overflow the layout's integer grid (a cube's uv scaled by 1e15: no perfect matching; by
// 1e12, to 1.2e13, still its 6 patches), and below 1e-6 units across the mesh its tolerances see
// nothing (scaled by 1e-9: 20 patches, not valid; by 1e-12: no ports; by 1e-6: 6 patches).
constexpr double kMaxGivenUV = 1e13;
constexpr double kMinUnitsAcross = 1e-6;

/// A 1-based (or negative, relative) OBJ index to 0-based; -1 when out of range.
long objIndex(long index, size_t count) {
  if (index > 0) return index <= long(count) ? index - 1 : -1;
  if (index < 0) return long(count) + index >= 0 ? long(count) + index : -1;
  return -1;
}

CornerUV rotateQuarter(const CornerUV& d, int k) {
  switch (k & 3) {
    case 0: return d;
    case 1: return {-d[1], d[0]};
    case 2: return {-d[0], -d[1]};
    default: return {d[1], -d[0]};
  }
}

double length(const CornerUV& d) { return std::hypot(d[0], d[1]); }

}  // namespace

Complex givenAxis(const FaceFrames& frames, int face, const Vec3& gu, const Vec3& gv) {
  // The map's Jacobian in the face frame (rows: the gradients) and the rotation of its polar
  // decomposition: robust under the shear and stretch a parameterization has near singularities,
  // where grad u alone can turn by more than 45 degrees from face to face.
  const double a = dot(gu, frames.e1[face]), b = dot(gu, frames.e2[face]);
  const double c = dot(gv, frames.e1[face]), d = dot(gv, frames.e2[face]);
  const double phi = std::atan2(c - b, a + d);
  return std::polar(1.0, -phi);
}

std::vector<CornerUV> readCornerUVs(const std::string& path, const MeshArrays& arrays) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open the uv file '" + path + "': no such file or no permission");
  std::vector<CornerUV> texcoords, out;
  out.reserve(arrays.faceIndices.size());
  size_t face = 0, corner = 0, lineNo = 0;
  std::string line;
  auto where = [&] { return "'" + path + "' line " + std::to_string(lineNo); };
  while (std::getline(in, line)) {
    ++lineNo;
    std::istringstream s(line);
    std::string key;
    s >> key;
    if (key == "vt") {
      CornerUV t{};
      if (!(s >> t[0] >> t[1]) || !std::isfinite(t[0]) || !std::isfinite(t[1]))
        throw InputError(where() + ": a 'vt' needs two finite numbers");
      texcoords.push_back(t);
    } else if (key == "f") {
      if (face >= arrays.faceSizes.size())
        throw InputError(where() + ": the uv file has more faces than the mesh (" +
                         std::to_string(arrays.faceSizes.size()) + "): give the mesh's own faces with their uv");
      std::string token;
      int k = 0;
      while (s >> token) {
        const size_t slash = token.find('/');
        if (slash == std::string::npos || slash + 1 >= token.size() || token[slash + 1] == '/')
          throw InputError(where() + ": face corner '" + token + "' has no texture coordinate (write f v/vt ...)");
        const long v = objIndex(std::atol(token.substr(0, slash).c_str()), arrays.vertices.size());
        const long t = objIndex(std::atol(token.substr(slash + 1).c_str()), texcoords.size());
        if (k >= arrays.faceSizes[face] || v != arrays.faceIndices[corner + size_t(k)])
          throw InputError(where() + ": face " + std::to_string(face) +
                           " is not the mesh's face " + std::to_string(face) +
                           " (other vertices or order): the uv file must hold the mesh's faces in the mesh's order");
        if (t < 0) throw InputError(where() + ": texture coordinate index in '" + token + "' is out of range");
        out.push_back(texcoords[size_t(t)]);
        ++k;
      }
      if (k != arrays.faceSizes[face])
        throw InputError(where() + ": face " + std::to_string(face) + " has " + std::to_string(k) +
                         " corners but the mesh's has " + std::to_string(arrays.faceSizes[face]));
      corner += size_t(k);
      ++face;
    }
  }
  if (face != arrays.faceSizes.size())
    throw InputError("'" + path + "' has uv for " + std::to_string(face) + " faces but the mesh has " +
                     std::to_string(arrays.faceSizes.size()) + ": give a uv for every face corner");
  return out;
}

std::vector<CornerUV> cornerUVsOnHalfedges(const SurfaceMesh& surface, const MeshArrays& arrays,
                                           const std::vector<CornerUV>& inputCornerUV) {
  if (inputCornerUV.size() != arrays.faceIndices.size())
    throw InputError("the given uv has " + std::to_string(inputCornerUV.size()) + " face corners but the mesh has " +
                     std::to_string(arrays.faceIndices.size()) + ": give one uv per face corner");
  std::vector<size_t> faceStart(arrays.faceSizes.size() + 1, 0);
  for (size_t f = 0; f < arrays.faceSizes.size(); ++f) faceStart[f + 1] = faceStart[f] + size_t(arrays.faceSizes[f]);
  const TriMesh& mesh = surface.mesh;
  std::vector<CornerUV> uv(mesh.n_halfedges(), CornerUV{0, 0});
  for (auto f : mesh.faces()) {
    const size_t input = size_t(surface.triangleToInputFace[f.idx()]);
    for (auto h : f.halfedges()) {
      for (size_t k = faceStart[input]; k < faceStart[input + 1]; ++k)
        if (surface.inputToVertex[arrays.faceIndices[k]] == h.to().idx()) {
          uv[h.idx()] = inputCornerUV[k];
          break;
        }
    }
  }
  return uv;
}

GivenParameterization analyzeGivenUV(const SurfaceMesh& surface, const FaceFrames& frames,
                                     const std::vector<CornerUV>& uv, double tolerance) {
  const TriMesh& mesh = surface.mesh;
  if (uv.size() != mesh.n_halfedges()) throw InputError("the given uv does not match the mesh's corners");
  GivenParameterization given;
  given.gradients.resize(mesh.n_faces());
  given.power.resize(mesh.n_faces());
  double worldLength = 0.0, uvLength = 0.0;
  size_t turnedOver = 0;
  for (auto f : mesh.faces()) {
    const FaceGradient fg = faceGradient(mesh, frames, f);
    CornerUV c[3];
    for (int k = 0; k < 3; ++k) {
      c[k] = uv[fg.corner[k].idx()];
      if (!std::isfinite(c[k][0]) || !std::isfinite(c[k][1]))
        throw InputError("the given uv of face " + std::to_string(surface.triangleToInputFace[f.idx()]) +
                         " is not finite");
    }
    if (std::max({std::abs(c[0][0]), std::abs(c[0][1]), std::abs(c[1][0]), std::abs(c[1][1]), std::abs(c[2][0]),
                  std::abs(c[2][1])}) > kMaxGivenUV)
      throw InputError("the given uv of face " + std::to_string(surface.triangleToInputFace[f.idx()]) +
                       " is beyond 1e13: the parameterization's integer grid has no room for it; scale the uv down");
    const double area2 = (c[1][0] - c[0][0]) * (c[2][1] - c[0][1]) - (c[1][1] - c[0][1]) * (c[2][0] - c[0][0]);
    if (area2 < 0) ++turnedOver;
    const double scale2 = std::max({length({c[1][0] - c[0][0], c[1][1] - c[0][1]}),
                                    length({c[2][0] - c[1][0], c[2][1] - c[1][1]}),
                                    length({c[0][0] - c[2][0], c[0][1] - c[2][1]})});
    if (!(std::abs(area2) > 1e-12 * scale2 * scale2))
      throw InputError("the given uv maps face " + std::to_string(surface.triangleToInputFace[f.idx()]) +
                       " to a degenerate (zero-area) triangle: a parameterization must keep every face a triangle");
    Vec3 gu(0, 0, 0), gv(0, 0, 0);
    for (int k = 0; k < 3; ++k) {
      gu += fg.g[k] * c[k][0];
      gv += fg.g[k] * c[k][1];
    }
    given.gradients[f.idx()] = {gu, gv};
    const Complex u = givenAxis(frames, f.idx(), gu, gv), u2 = u * u;  // unit
    given.power[f.idx()] = u2 * u2;
    for (int k = 0; k < 3; ++k) {
      worldLength += mesh.calc_edge_length(fg.corner[k]);
      uvLength += length({c[k][0] - c[(k + 2) % 3][0], c[k][1] - c[(k + 2) % 3][1]});
    }
  }
  given.unit = uvLength > 0 ? worldLength / uvLength : 1.0;
  // A mirrored map turns every face over, and every vertex became a cone of index 8 (a cube's 384
  // ports with no perfect matching): said as what it is.
  if (2 * turnedOver > mesh.n_faces())
    throw InputError("the given uv is mirrored: " + std::to_string(turnedOver) + " of " +
                     std::to_string(mesh.n_faces()) + " triangles are turned over (clockwise) in uv; negate u or "
                     "swap u and v");
  const double unitsAcross = surface.info.bboxDiagonal / given.unit;
  if (!(unitsAcross >= kMinUnitsAcross))
    throw InputError("the given uv is only " + numberText(unitsAcross) + " units across the mesh's bounding diagonal, "
                     "below the 1e-6 the parameterization resolves; scale the uv up");

  // Index of every vertex: its uv cone angle (signed corner angles, so flips count right) is
  // (4 - index4) quarter turns inside, (2 - index4) on the boundary.
  std::vector<double> coneAngle(mesh.n_vertices(), 0.0);
  for (auto h : mesh.halfedges()) {
    if (h.is_boundary()) continue;  // the corner at to(h) in face(h)
    const CornerUV& c = uv[h.idx()];
    const CornerUV& prev = uv[h.prev().idx()];
    const CornerUV& next = uv[h.next().idx()];
    const double ax = next[0] - c[0], ay = next[1] - c[1], bx = prev[0] - c[0], by = prev[1] - c[1];
    coneAngle[h.to().idx()] += signedAngle(ax, ay, bx, by);
  }
  given.index4.assign(mesh.n_vertices(), 0);
  for (auto v : mesh.vertices())
    if (v.halfedge().is_valid())
      given.index4[v.idx()] = (v.is_boundary() ? 2 : 4) - int(std::lround(coneAngle[v.idx()] / (M_PI / 2)));

  // Across every interior edge: the uv edge seen from both faces must agree up to a quarter turn.
  given.rotation.assign(mesh.n_halfedges(), 0);
  for (auto e : mesh.edges()) {
    if (e.is_boundary()) continue;
    const auto h = e.h0(), o = e.h1();
    const CornerUV& aF = uv[h.prev().idx()];
    const CornerUV& bF = uv[h.idx()];
    const CornerUV& aG = uv[o.idx()];
    const CornerUV& bG = uv[o.prev().idx()];
    const CornerUV dF{bF[0] - aF[0], bF[1] - aF[1]}, dG{bG[0] - aG[0], bG[1] - aG[1]};
    double best = 1e300;
    for (int k = 0; k < 4; ++k) {
      const CornerUV r = rotateQuarter(dF, k);
      const double misfit = length({r[0] - dG[0], r[1] - dG[1]});
      if (misfit < best) {
        best = misfit;
        given.rotation[h.idx()] = k;
        given.rotation[o.idx()] = (4 - k) % 4;
      }
    }
    const double residual = best / std::max({length(dF), length(dG), 1e-300});
    given.maxTransitionResidual = std::max(given.maxTransitionResidual, residual);
    if (residual > tolerance) {
      const double turn = (std::atan2(dG[1], dG[0]) - std::atan2(dF[1], dF[0])) * 180.0 / M_PI;
      std::ostringstream msg;
      msg.precision(4);
      msg << "the given uv is not a periodic parameterization: across the edge between vertices "
          << surface.vertexToInput[e.v0().idx()] << " and " << surface.vertexToInput[e.v1().idx()] << " (faces "
          << surface.triangleToInputFace[h.face().idx()] << " and " << surface.triangleToInputFace[o.face().idx()]
          << ") the two sides' uv differ by a turn of " << std::remainder(turn, 360.0) << " degrees and a scale of "
          << length(dG) / std::max(length(dF), 1e-300)
          << ", not by a multiple of 90 degrees and a translation (an ordinary UV unwrap with freely placed "
             "islands is not one); give a field-aligned parameterization or leave the uv out to compute one";
      throw InputError(msg.str());
    }
  }
  return given;
}

}  // namespace quadmatch
