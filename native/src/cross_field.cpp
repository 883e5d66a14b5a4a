#include "quadmatch/cross_field.h"

#include <Eigen/CholmodSupport>
#include <Eigen/LU>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>
#include <tuple>

#include "quadmatch/cholmod_ordering.h"
#include "quadmatch/serial_openmp.h"
#include "quadmatch/errors.h"

namespace quadmatch {
namespace {

using SparseC = Eigen::SparseMatrix<Complex>;
using VectorC = Eigen::VectorXcd;

Complex unit(Complex z) {
  double a = std::abs(z);
  return a > 0 ? z / a : Complex(1.0, 0.0);
}

Complex pow4(Complex z) {
  Complex z2 = z * z;
  return z2 * z2;
}

/// Direction of halfedge h's edge in face(h)'s frame, as a unit complex number.
Complex edgeDirection(const TriMesh& mesh, const FaceFrames& frames, OpenMesh::HalfedgeHandle h) {
  const Vec3 e = mesh.point(mesh.to_vertex_handle(h)) - mesh.point(mesh.from_vertex_handle(h));
  return unit(frames.coordinate(mesh.face_handle(h).idx(), e));
}

/// The angle from the nearest arm of face's cross to `direction` (in (-45, 45] degrees).
double armResidual(const FaceFrames& frames, const std::vector<Complex>& power, int face, const Vec3& direction) {
  const double psi = std::arg(frames.coordinate(face, direction)) - std::arg(power[face]) / 4.0;
  return psi - std::round(psi / (M_PI / 2)) * (M_PI / 2);
}

/// Hard constraints: every face with a feature edge gets one cross arm along it. Faces whose feature
/// edges disagree (not a multiple of 90 degrees apart) stay free.
void constrainFeatureFaces(const TriMesh& mesh, const FaceFrames& frames, const Features& features, CrossField& field) {
  const double tolerance = 20.0 * M_PI / 180.0;
  for (auto f : mesh.faces()) {
    Complex best{0, 0}, first{0, 0};
    double bestLength = -1;
    bool any = false, agree = true;
    for (auto h : f.halfedges()) {
      if (!features.isFeatureEdge[h.edge().idx()]) continue;
      Complex z = pow4(edgeDirection(mesh, frames, h));
      double length = mesh.calc_edge_length(h);
      if (!any) first = z;
      else if (std::abs(std::arg(z / first)) > tolerance) agree = false;
      if (length > bestLength) {
        bestLength = length;
        best = z;
      }
      any = true;
    }
    if (!any) continue;
    if (!agree) {
      ++field.conflictingConstraintFaces;
      continue;
    }
    field.constrained[f.idx()] = 1;
    field.power[f.idx()] = best;
  }
}

/// Curvature guidance: the face shape-operator line field l_f = -1/4 sum_e beta_e |E| zhat_e^2,
/// squared into a 4-field, with a reliability weight from the anisotropy |k1 - k2| ~ 2|l_f|/A_f.
void curvatureGuidance(const TriMesh& mesh, const FaceFrames& frames, const CrossFieldOptions& options,
                       double diagonal, std::vector<Complex>& target, std::vector<double>& weight) {
  const size_t nf = mesh.n_faces();
  target.assign(nf, Complex(0, 0));
  weight.assign(nf, 0.0);
  for (auto f : mesh.faces()) {
    Complex line(0, 0);
    for (auto h : f.halfedges()) {
      if (h.edge().is_boundary()) continue;
      const int fi = f.idx(), gi = h.opp().face().idx();
      const Vec3& nf_ = frames.normal[fi];
      const Vec3& ng = frames.normal[gi];
      const Vec3 e = mesh.point(h.to()) - mesh.point(h.from());
      const double len = e.norm();
      const double beta = std::atan2(dot(cross(nf_, ng), e / len), dot(nf_, ng));
      const Complex zh = unit(frames.coordinate(fi, e));
      line += -0.25 * beta * len * zh * zh;
    }
    const double anisotropy = 2.0 * std::abs(line) / std::max(frames.area[f.idx()], 1e-300) * diagonal;
    const double t = std::max(options.reliableAnisotropy, 1e-12);
    weight[f.idx()] = std::clamp(anisotropy / t - 1.0, 0.0, 1.0);
    if (weight[f.idx()] > 0) target[f.idx()] = unit(line * line);
  }
}

/// The field of `copy` (the same connectivity, moved vertices) carried face by face to `mesh` by the
/// affine map between the two triangles, which agrees on their shared edges: both arms mapped, their
/// 4th powers averaged. Zero (no value) where the copy's triangle has collapsed.
std::vector<Complex> carryField(const TriMesh& copy, const FaceFrames& copyFrames, const std::vector<Complex>& power,
                                const TriMesh& mesh, const FaceFrames& frames, size_t& collapsed) {
  std::vector<Complex> carried(mesh.n_faces(), Complex(0, 0));
  collapsed = 0;
  for (auto f : mesh.faces()) {
    const int fi = f.idx();
    const auto h = f.halfedge();
    auto edges = [&](const TriMesh& m, const FaceFrames& fr) {
      const Vec3 p0 = m.point(h.from());
      const Complex a = fr.coordinate(fi, m.point(h.to()) - p0), b = fr.coordinate(fi, m.point(h.next().to()) - p0);
      Eigen::Matrix2d e;
      e << a.real(), b.real(), a.imag(), b.imag();
      return e;
    };
    const Eigen::Matrix2d from = edges(copy, copyFrames), to = edges(mesh, frames);
    if (!(std::abs(from.determinant()) > 1e-8 * std::abs(to.determinant()))) {
      ++collapsed;
      continue;
    }
    const Eigen::Matrix2d map = to * from.inverse();
    const Complex d = std::polar(1.0, std::arg(power[fi]) / 4.0);
    const Eigen::Vector2d a = map * Eigen::Vector2d(d.real(), d.imag());
    const Eigen::Vector2d b = map * Eigen::Vector2d(-d.imag(), d.real());
    const Complex value = unit(pow4(unit(Complex(a.x(), a.y()))) + pow4(unit(Complex(b.x(), b.y()))));
    if (std::isfinite(value.real()) && std::isfinite(value.imag())) carried[fi] = value;
    else ++collapsed;  // a degenerate copy triangle (or its field): no guidance here
  }
  return carried;
}

/// Angle defect (2 pi less the corner angles; pi less them on the boundary) of every vertex.
std::vector<double> angleDefects(const TriMesh& mesh) {
  std::vector<double> defect(mesh.n_vertices());
  for (auto v : mesh.vertices()) {
    double sum = 0;
    for (auto h : mesh.vih_range(v))
      if (!mesh.is_boundary(h)) sum += cornerAngle(mesh, h);
    defect[v.idx()] = (mesh.is_boundary(v) ? M_PI : 2.0 * M_PI) - sum;
  }
  return defect;
}

/// `transport` turned edge by edge so that `amount` (per vertex, an angle) is taken off each vertex's
/// holonomy and spread by heat diffusion for `time`: the curvature the diffusion moves along an edge
/// turns the transport across it. Uniform weights: the flow is then the smallest turn with these
/// holonomies (large turns across single edges would change their matchings and make singularity
/// pairs).
std::vector<Complex> transportWithCurvatureMoved(const TriMesh& mesh, std::vector<Complex> transport,
                                                 const std::vector<double>& amount, double time,
                                                 OrderingCache* orderings = nullptr) {
  const VertexDiffusion diffusion = diffuseVertexQuantity(mesh, amount, time, true, orderings);
  for (auto h : mesh.halfedges()) {
    if (mesh.is_boundary(mesh.edge_handle(h))) continue;
    // h crosses from face(h) into face(opp h); round to_vertex(h) CCW the crossings are the
    // halfedges into it, so the flow into it along h adds to its holonomy.
    const auto e = mesh.edge_handle(h);
    const double flow = diffusion.edgeFlow[e.idx()];
    const double into = h == mesh.halfedge_handle(e, 0) ? flow : -flow;  // the flow runs along halfedge 0
    transport[h.idx()] *= std::polar(1.0, into);
  }
  return transport;
}

/// The surface's transport turned edge by edge for the smoothness energy: each inner vertex's angle
/// defect beyond +-limit (a spike of a coarse or noisy mesh: a vertex that sharp forces a
/// singularity on any field smooth under the surface's own transport) is taken off and spread by
/// heat diffusion for `time`, and the curvature the diffusion moves along an edge turns the
/// transport across it. The holonomy round every inner vertex is then its defect after the spread
/// (a vertex's change is the net flow along its edges; the total is kept). Vertices on features
/// are not taken off (the features fix the field there). `spread` counts the vertices taken off;
/// none: the transport is unchanged. Indices are still taken with the surface's own transport.
std::vector<Complex> transportWithSpikesSpread(const TriMesh& mesh, const FaceFrames& frames,
                                               const std::vector<char>& featureVertex, double limit,
                                               double time, size_t& spread, OrderingCache* orderings) {
  const std::vector<double> defect = angleDefects(mesh);
  std::vector<double> spike(defect.size(), 0.0);
  spread = 0;
  for (auto v : mesh.vertices())
    if (!mesh.is_boundary(v) && !featureVertex[v.idx()] && std::abs(defect[v.idx()]) > limit) {
      spike[v.idx()] = defect[v.idx()] - std::copysign(limit, defect[v.idx()]);
      ++spread;
    }
  if (spread == 0) return frames.transport;
  return transportWithCurvatureMoved(mesh, frames.transport, spike, time, orderings);
}

/// Close pairs of opposite singularities (a dipole: what a bump of a scan or a coarse mesh makes):
/// inner vertices off the features with index4 of opposite signs within `radius` of each other
/// along the edges, paired greedily closest first, each vertex once. Returns (positive, negative).
std::vector<std::pair<int, int>> closeDipoles(const TriMesh& mesh, const std::vector<int>& index4,
                                              const std::vector<char>& featureVertex, double radius) {
  std::vector<int> candidates;
  for (auto v : mesh.vertices())
    if (index4[v.idx()] != 0 && !mesh.is_boundary(v) && !featureVertex[v.idx()]) candidates.push_back(v.idx());
  struct Pair {
    double distance;
    int positive, negative;
  };
  std::vector<Pair> pairs;
  std::vector<double> distance(mesh.n_vertices(), std::numeric_limits<double>::infinity());
  std::vector<int> touched;
  for (int source : candidates) {
    if (index4[source] < 0) continue;  // searched from the positive end
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
    distance[source] = 0;
    touched.push_back(source);
    queue.push({0.0, source});
    while (!queue.empty()) {
      const auto [d, u] = queue.top();
      queue.pop();
      if (d > distance[u]) continue;
      const auto vu = OpenMesh::VertexHandle(u);
      if (index4[u] < 0 && !mesh.is_boundary(vu) && !featureVertex[u]) pairs.push_back({d, source, u});
      for (auto h : mesh.voh_range(vu)) {
        const int w = mesh.to_vertex_handle(h).idx();
        const double dw = d + mesh.calc_edge_length(h);
        if (dw <= radius && dw < distance[w]) {
          if (std::isinf(distance[w])) touched.push_back(w);
          distance[w] = dw;
          queue.push({dw, w});
        }
      }
    }
    for (int u : touched) distance[u] = std::numeric_limits<double>::infinity();
    touched.clear();
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    return std::tie(a.distance, a.positive, a.negative) < std::tie(b.distance, b.positive, b.negative);
  });
  std::vector<char> used(mesh.n_vertices(), 0);
  std::vector<std::pair<int, int>> chosen;
  for (const Pair& p : pairs)
    if (!used[p.positive] && !used[p.negative]) {
      used[p.positive] = used[p.negative] = 1;
      chosen.emplace_back(p.positive, p.negative);
    }
  return chosen;
}

/// The copy's field (its values in the copy's face frames, both frames along the face's first
/// halfedge) turned face by face by phi_f so that it is as smooth under `transport` as it is on the
/// copy under the copy's: phi_g - phi_f = arg(transport / copy transport) across every edge, in the
/// least-squares sense (exact on a sphere; on higher genus the loops' mismatch is spread evenly),
/// leaving out the edges of triangles that collapsed in the copy (no value in `carried`).
std::vector<Complex> copyFieldUnderTransport(const TriMesh& mesh, const std::vector<Complex>& transport,
                                             const FaceFrames& copyFrames, const std::vector<Complex>& copyPower,
                                             const std::vector<Complex>& carried, OrderingCache* orderings) {
  const int nf = int(mesh.n_faces());
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(nf);
  std::vector<double> diagonal(nf, 1e-8);
  for (auto h : mesh.halfedges()) {
    if (mesh.is_boundary(mesh.edge_handle(h))) continue;
    const int f = mesh.face_handle(h).idx(), g = mesh.opposite_face_handle(h).idx();
    if (f > g) continue;  // each edge once
    if (std::abs(carried[f]) == 0 || std::abs(carried[g]) == 0) continue;  // a collapsed copy triangle
    const double a = std::arg(transport[h.idx()] / copyFrames.transport[h.idx()]);
    // (phi_g - phi_f - a)^2
    diagonal[f] += 1;
    diagonal[g] += 1;
    triplets.emplace_back(f, g, -1.0);
    triplets.emplace_back(g, f, -1.0);
    rhs[g] += a;
    rhs[f] -= a;
  }
  for (int f = 0; f < nf; ++f) triplets.emplace_back(f, f, diagonal[f]);
  Eigen::SparseMatrix<double> A(nf, nf);
  A.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::VectorXd phi;
  if (!solveSymmetricPositive(A, rhs, phi, orderings)) throw SolverError("cross field: copy field gauge factorization failed");
  std::vector<Complex> power(nf);
  for (int f = 0; f < nf; ++f) power[f] = copyPower[f] * std::polar(1.0, 4.0 * phi[f]);
  return power;
}

double edgeWeight(const TriMesh& mesh, const FaceFrames& frames, OpenMesh::HalfedgeHandle h, bool harmonic) {
  if (!harmonic) return 1.0;
  const double len2 = mesh.calc_edge_sqr_length(h);
  return 3.0 * len2 / (frames.area[mesh.face_handle(h).idx()] + frames.area[mesh.opposite_face_handle(h).idx()]);
}

/// Solves the field on one connected component (faces listed in `faces`).
void solveComponent(const TriMesh& mesh, const FaceFrames& frames, const CrossFieldOptions& options,
                    const std::vector<int>& faces, const std::vector<Complex>& target,
                    const std::vector<double>& weight, CrossField& field, const Context& context,
                    StepTimer& steps, OrderingCache* orderings, const std::vector<double>* edgeScale = nullptr) {
  std::vector<int> local(mesh.n_faces(), -1);
  int nFree = 0;
  bool anyConstrained = false;
  double guidance = 0.0, meanArea = 0.0;
  for (int f : faces) {
    meanArea += frames.area[f];
    if (field.constrained[f]) anyConstrained = true;
    else local[f] = nFree++;
    guidance += weight[f];
  }
  if (nFree == 0) return;
  meanArea /= double(faces.size());
  const double mu = options.curvatureAlignment / meanArea;
  const bool useGuidance = options.curvatureAlignment > 0 && guidance > 0;

  // The lower triangle only (CHOLMOD reads that half of the Hermitian matrix), the diagonal summed
  // per row.
  std::vector<Eigen::Triplet<Complex>> triplets;
  triplets.reserve(size_t(nFree) * 3);
  std::vector<double> diagonal(static_cast<size_t>(nFree), 0.0);
  VectorC rhs = VectorC::Zero(nFree);
  VectorC mass = VectorC::Zero(nFree);
  double diagonalSum = 0.0;
  for (int f : faces) {
    for (auto h : mesh.fh_range(OpenMesh::FaceHandle(f))) {
      if (mesh.is_boundary(mesh.edge_handle(h))) continue;
      const int g = mesh.opposite_face_handle(h).idx();
      const int lf = local[f], lg = local[g];
      if (lf < 0) continue;  // rows only for free faces
      const double w = edgeWeight(mesh, frames, h, options.harmonicWeights) *
                       (edgeScale ? (*edgeScale)[mesh.edge_handle(h).idx()] : 1.0);
      // Energy term w |z_g - rho z_f|^2 seen from row f: w z_f - w conj(rho) z_g.
      const Complex rho = pow4(frames.transport[h.idx()]);
      diagonal[lf] += w;
      diagonalSum += w;
      if (lg >= 0) {
        if (lf > lg) triplets.emplace_back(lf, lg, -w * std::conj(rho));
      } else {
        rhs[lf] += w * std::conj(rho) * field.power[g];
      }
    }
    if (local[f] >= 0) mass[local[f]] = frames.area[f];
  }
  const double eps = 1e-9 * std::max(diagonalSum / nFree, 1e-300);
  for (int f : faces) {
    const int lf = local[f];
    if (lf < 0) continue;
    double d = eps;
    if (useGuidance) {
      d += mu * weight[f] * frames.area[f];
      rhs[lf] += mu * weight[f] * frames.area[f] * target[f];
    }
    triplets.emplace_back(lf, lf, diagonal[lf] + d);
  }
  SparseC A(nFree, nFree);
  A.setFromTriplets(triplets.begin(), triplets.end());
  steps.end("assembly");
  // CHOLMOD's supernodal Cholesky of the complex Hermitian system (faster than Eigen's simplicial
  // LDLT from ~20k faces on, with an optimised BLAS).
  CholmodLLT<Complex> solver;
  if (!solver.compute(A, orderings)) throw SolverError("cross field: factorization failed");
  steps.end("factorization");
  context.checkCancelled();

  VectorC z;
  if (anyConstrained || useGuidance) {
    z = solver.solve(rhs);
  } else {
    // Nothing to align to: the smoothest field is the smallest eigenvector of (A, M) (inverse iteration).
    z = VectorC(nFree);
    for (int i = 0; i < nFree; ++i) z[i] = Complex(1.0 + 0.3 * std::sin(1.7 * i), 0.2 * std::cos(0.9 * i));
    for (int it = 0; it < 40; ++it) {
      VectorC next = solver.solve(mass.cwiseProduct(z));
      const double norm = std::sqrt(std::abs(next.dot(mass.cwiseProduct(next))));
      z = next / norm;
    }
  }
  // With stiffened spokes: the relaxed field may wind round a fan at almost no cost by shrinking
  // there (a vortex core); iterations on unit values per face make that winding pay for itself (the
  // mass in units of the mean face area, like the other terms: the same for any scale of the mesh).
  const double unitWeight = 1e-2;  // small: it decides only where the relaxed field has shrunk
  if (edgeScale)
    for (int it = 0; it < 20; ++it) {
      VectorC unitField(nFree);
      for (int i = 0; i < nFree; ++i) unitField[i] = unit(z[i]) * (unitWeight * mass[i].real() / meanArea);
      z = solver.solve(unitField + ((anyConstrained || useGuidance) ? rhs : VectorC::Zero(nFree)));
    }
  for (int f : faces)
    if (local[f] >= 0) field.power[f] = unit(z[local[f]]);
  steps.end("solve");
}

/// One corner of a sector: its face, its angle at the vertex and the direction of the spoke it starts
/// from (the face's own frame).
struct FanCorner {
  int face;
  double angle;
  Complex startSpoke;  ///< unit, in the face's frame
};

/// A sector of a vertex on feature curves: its corners, in CCW order, from one feature spoke (or
/// boundary edge) to the next.
struct Sector {
  OpenMesh::VertexHandle vertex;
  std::vector<FanCorner> corners;
  double angle = 0.0;     ///< sum of the corner angles
  int quarterTurns = 0;   ///< the field's corner between its two spokes, in quarter turns
  bool wholeBoundaryFan = false;  ///< a boundary vertex without sharp edges: its fan is one sector
};

/// The sectors of every vertex with a feature edge (a boundary vertex without sharp edges has one,
/// its whole fan), each with the field's quarter turns between its spokes: the sector's angle less
/// the field's rotation across its inner spokes, with both end spokes snapped to their nearest arm (as
/// computeIndices does with boundary edges, so that a boundary vertex's one sector has 2 - index).
std::vector<Sector> featureSectors(const TriMesh& mesh, const FaceFrames& frames, const Features& features,
                                   const std::vector<Complex>& power) {
  std::vector<Sector> sectors;
  auto isFeature = [&](OpenMesh::HalfedgeHandle h) { return features.isFeatureEdge[mesh.edge_handle(h).idx()] != 0; };
  for (auto v : mesh.vertices()) {
    // h: x -> v; its corner runs CCW from the spoke v -> y = to(next(h)) to the spoke v -> x.
    const std::vector<OpenMesh::HalfedgeHandle> ring = cornersCCW(mesh, v);
    if (ring.empty()) continue;
    const size_t n = ring.size();
    size_t first = n;  // a corner whose start spoke is a feature edge
    for (size_t i = 0; i < n && first == n; ++i)
      if (isFeature(mesh.next_halfedge_handle(ring[i]))) first = i;
    if (first == n) continue;
    Sector sector;
    double rotation = 0.0, startResidual = 0.0;
    const Vec3 p = mesh.point(v);
    for (size_t k = 0; k < n; ++k) {
      const auto h = ring[(first + k) % n];
      const int f = mesh.face_handle(h).idx();
      const Vec3 startSpoke = mesh.point(mesh.to_vertex_handle(mesh.next_halfedge_handle(h))) - p;
      if (sector.corners.empty()) {
        sector.vertex = v;
        startResidual = armResidual(frames, power, f, startSpoke);
      }
      sector.corners.push_back({f, cornerAngle(mesh, h), unit(frames.coordinate(f, startSpoke))});
      sector.angle += sector.corners.back().angle;
      const auto across = mesh.opposite_halfedge_handle(h);  // the end spoke v -> x
      if (mesh.is_boundary(across) || isFeature(h)) {
        const double endResidual = armResidual(frames, power, f, mesh.point(mesh.from_vertex_handle(h)) - p);
        sector.quarterTurns =
            int(std::lround((sector.angle - rotation + startResidual - endResidual) / (M_PI / 2)));
        sector.wholeBoundaryFan = sector.corners.size() == n && mesh.is_boundary(v);
        sectors.push_back(std::move(sector));
        sector = Sector();
        rotation = 0.0;
      } else {
        rotation += fieldTurnAcross(mesh, frames, power, h) / 4.0;
      }
    }
  }
  return sectors;
}

/// The repair of one sector: its faces fixed to the field turning evenly from its first spoke's
/// direction by (angle - k quarter turns), k the nearest count but at least one (one triangle: one).
void turnSectorEvenly(const Sector& s, CrossField& field) {
  if (!(s.angle > 0)) return;
  const double quarterTurns = s.corners.size() == 1 ? 1.0 : std::max(1.0, std::round(s.angle / (M_PI / 2)));
  const double turn = (s.angle - quarterTurns * M_PI / 2) / s.angle;  // field rotation per radian of the sector
  double start = 0.0;
  for (const FanCorner& c : s.corners) {
    const double middle = start + c.angle / 2;
    // The field at the corner's middle: turned by turn x middle from the sector's first spoke, which
    // lies at -start from this corner's first spoke.
    field.power[c.face] = pow4(c.startSpoke * std::polar(1.0, turn * middle - start));
    field.constrained[c.face] = 1;
    start += c.angle;
  }
}

/// Corners between feature curves the smoothest field leaves without a quad corner:
/// - a sector sharper than the field's turn (a thin plate's tip, a 30-60-90 triangle's 30 degree
///   corner, a crease leaving another at 30 degrees, like Fandisk's blends) can come out with no
///   quarter turn at all: its two feature curves are then the same isoline, and the triangles between
///   them collapse (on a boundary, index +1/2: a cusp of valence 1 that no quad layout has);
/// - an ear, a boundary vertex with a single triangle, left straight (two quarter turns or more):
///   the triangle's corner is a half turn in the parameterization, so it collapses onto the boundary
///   isoline, and a separatrix along it cuts a sliver off (Beetle).
/// Their faces get the field turning evenly from one spoke's direction to the other's by (angle - k
/// quarter turns), k the nearest count but at least one (one triangle: one), as fixed values; the
/// field is solved again and kept when the sum of their excess went down and no interior vertex of
/// index >= +3/4 came.
void repairFeatureCorners(const TriMesh& mesh, const FaceFrames& frames, const Features& features,
                          const CrossFieldOptions& options, const std::vector<std::vector<int>>& components,
                          const std::vector<Complex>& target, const std::vector<double>& weight, CrossField& field,
                          std::vector<int>& index4, const Context& context, StepTimer& steps,
                          OrderingCache* orderings) {
  if (index4.empty()) index4 = computeIndices(mesh, frames, field.power, &field.maxIndexResidual);
  // Between sharp edges a single triangle with a half turn is left alone: a sliver along a straight
  // crease. Needles between two sharp edges are repaired: Fandisk's blend crease starts with two, of
  // 14 and 19 degrees. (The cost: on Block at 45 degrees, 85 needles of 5-20 degrees between its
  // tessellation's sharp edges, repaired, leave no layout where there was one.)
  auto sectorExcess = [](const Sector& s) {
    if (!s.wholeBoundaryFan) return s.quarterTurns <= 0 ? 1 - s.quarterTurns : 0;
    return s.quarterTurns <= 0 ? 1 - s.quarterTurns : (s.corners.size() == 1 && s.quarterTurns >= 2 ? s.quarterTurns - 1 : 0);
  };
  auto excess = [&](const std::vector<Complex>& power, const std::vector<int>& indices, std::vector<Sector>* bad) {
    int sum = 0;
    for (Sector& s : featureSectors(mesh, frames, features, power))
      if (const int e = sectorExcess(s); e > 0) {
        sum += e;
        if (bad) bad->push_back(std::move(s));
      }
    for (auto v : mesh.vertices())
      if (!mesh.is_boundary(v) && indices[v.idx()] >= 3)
        sum += 1000 * (indices[v.idx()] - 2);  // an interior vertex without a layout is worse than any cusp
    return sum;
  };
  std::vector<Sector> bad;
  int current = excess(field.power, index4, &bad);
  if (bad.empty()) return;
  // Repairs applied to a group of sectors at once, kept when the excess goes down. A group that
  // makes it worse (one repair can give a nearby interior vertex index +3/4: Mech holes shark's hole
  // rims at 45 degrees, where one bad sector of 17 undid the other 16) is split in halves and each
  // half tried on its own, up to a number of solves.
  {
    // Nearby sectors next to each other in the list (a Morton order of their vertices), so that a
    // half holds sectors near each other, which may only work together (two sharp corners a
    // triangle apart; on Mech the outcome is the same in the mesh's order).
    Vec3 lo = mesh.point(bad[0].vertex), hi = lo;
    for (const Sector& s : bad) {
      lo.minimize(mesh.point(s.vertex));
      hi.maximize(mesh.point(s.vertex));
    }
    auto key = [&](const Sector& s) {
      const Vec3 p = mesh.point(s.vertex);
      uint64_t code = 0;
      for (int axis = 0; axis < 3; ++axis) {
        const double extent = std::max(hi[axis] - lo[axis], 1e-300);
        const auto cell = uint64_t(std::clamp((p[axis] - lo[axis]) / extent, 0.0, 1.0) * 1048575.0);
        for (int bit = 0; bit < 20; ++bit) code |= ((cell >> bit) & 1u) << (3 * bit + axis);
      }
      return code;
    };
    std::stable_sort(bad.begin(), bad.end(), [&](const Sector& a, const Sector& b) { return key(a) < key(b); });
  }
  std::vector<char> repaired(mesh.n_vertices(), 0);
  int solves = 0;
  const int maxSolves = 16;
  std::function<void(size_t, size_t)> attempt = [&](size_t begin, size_t end) {
    if (begin >= end || solves >= maxSolves) return;
    const std::vector<Complex> previousPower = field.power;
    const std::vector<char> previousConstrained = field.constrained;
    const double previousResidual = field.maxIndexResidual;
    for (size_t k = begin; k < end; ++k) turnSectorEvenly(bad[k], field);
    for (const auto& faces : components) solveComponent(mesh, frames, options, faces, target, weight, field, context, steps, orderings);
    ++solves;
    std::vector<int> after = computeIndices(mesh, frames, field.power, &field.maxIndexResidual);
    if (const int e = excess(field.power, after, nullptr); e < current) {
      current = e;
      for (size_t k = begin; k < end; ++k) repaired[bad[k].vertex.idx()] = 1;
      index4 = std::move(after);
      return;
    }
    field.power = previousPower;  // index4 is still this field's
    field.constrained = previousConstrained;
    field.maxIndexResidual = previousResidual;
    if (end - begin > 1) {
      const size_t middle = begin + (end - begin) / 2;
      attempt(begin, middle);
      attempt(middle, end);
    }
  };
  attempt(0, bad.size());
  for (auto v : mesh.vertices())
    if (repaired[v.idx()]) ++(mesh.is_boundary(v) ? field.repairedBoundaryCorners : field.repairedSharpCorners);
}

/// A close pair of opposite singularities costs the layout several small patches for little turning
/// of the field. Such pairs (closeDipoles within options.dipoleRadius) are cancelled by solving the
/// field again under the trivial connection of the remaining singularities (Crane et al. 2010): the
/// surface's transport turned by the smallest flow of curvature that leaves every inner vertex off
/// the features a holonomy of its prescribed quarter turns (one fewer at each end of a pair), so the smoothest field
/// winds only round them. The guidance is turned along with it (copyFieldUnderTransport). Rounds
/// repeat while the singularities get fewer; a round that does not lower them is not kept.
void cancelDipoles(const TriMesh& mesh, const FaceFrames& frames, const Features& features,
                   const CrossFieldOptions& solveOptions, const std::vector<std::vector<int>>& components,
                   const FaceFrames& solveFrames, const std::vector<Complex>& target, const std::vector<double>& weight,
                   double diagonal, CrossField& field, std::vector<int>& finalIndex4, const Context& context,
                   StepTimer& steps, OrderingCache* orderings) {
  if (finalIndex4.empty()) finalIndex4 = computeIndices(mesh, frames, field.power, &field.maxIndexResidual);
  const std::vector<char> featureVertex = verticesOnFeatures(mesh, features);
  const auto singular = [](const std::vector<int>& index4) {
    return std::count_if(index4.begin(), index4.end(), [](int k) { return k != 0; });
  };
  FaceFrames kept = solveFrames;  // the transport the field was last solved under
  std::vector<Complex> keptTarget = target;
  for (int round = 0; round < 3; ++round) {
    const auto dipoles = closeDipoles(mesh, finalIndex4, featureVertex, solveOptions.dipoleRadius * diagonal);
    if (dipoles.empty()) break;
    std::vector<int> prescribed = finalIndex4;
    for (auto [positive, negative] : dipoles) {  // a quarter turn each (an index +2 keeps +1): the sum stays
      --prescribed[positive];
      ++prescribed[negative];
    }
    FaceFrames trivial = frames;
    trivial.transport = trivialConnection(mesh, frames, prescribed, featureVertex, diagonal);
    std::vector<Complex> turnedTarget = copyFieldUnderTransport(mesh, trivial.transport, kept, keptTarget, keptTarget, orderings);
    for (size_t f = 0; f < turnedTarget.size(); ++f)
      if (std::abs(keptTarget[f]) == 0) turnedTarget[f] = 0;
    const std::vector<Complex> previousPower = field.power;
    const double previousResidual = field.maxIndexResidual;
    for (const auto& faces : components)
      solveComponent(mesh, trivial, solveOptions, faces, turnedTarget, weight, field, context, steps, orderings);
    std::vector<int> after = computeIndices(mesh, frames, field.power, &field.maxIndexResidual);
    if (singular(after) >= singular(finalIndex4)) {
      field.power = previousPower;
      field.maxIndexResidual = previousResidual;
      break;
    }
    if (field.cancelledDipoles == 0) field.powerBeforeCancelling = previousPower;
    field.cancelledDipoles += dipoles.size();
    finalIndex4 = std::move(after);
    kept = std::move(trivial);
    keptTarget = std::move(turnedTarget);
  }
  steps.end("dipoles");
}

}  // namespace

double fieldTurnAcross(const TriMesh& mesh, const FaceFrames& frames, const std::vector<Complex>& power,
                       OpenMesh::HalfedgeHandle h) {
  const OpenMesh::HalfedgeHandle first = mesh.halfedge_handle(mesh.edge_handle(h), 0);
  const Complex zf = power[mesh.face_handle(first).idx()], zg = power[mesh.opposite_face_handle(first).idx()];
  const double turn = std::arg(zg / (pow4(frames.transport[first.idx()]) * zf));
  return h == first ? turn : -turn;
}

std::vector<int> computeIndices(const TriMesh& mesh, const FaceFrames& frames, const std::vector<Complex>& power,
                                double* maxResidual) {
  // Boundary edges that are not exactly along a cross arm (a face whose two boundary edges disagree)
  // are snapped to the nearest arm. The snap residual enters the two end vertices with opposite signs,
  // so boundary indices stay integers and Poincare-Hopf holds exactly.
  std::vector<double> boundaryShift(mesh.n_vertices(), 0.0);
  for (auto e : mesh.edges()) {
    if (!e.is_boundary()) continue;
    auto h = e.h0().is_boundary() ? e.h1() : e.h0();  // interior side; the face is on its left
    const Vec3 d = mesh.point(h.to()) - mesh.point(h.from());
    const double residual = armResidual(frames, power, h.face().idx(), d);
    boundaryShift[h.from().idx()] += residual;  // first edge of from()'s fan
    boundaryShift[h.to().idx()] -= residual;    // last edge of to()'s fan
  }
  std::vector<int> index4(mesh.n_vertices(), 0);
  double worst = 0.0;
  for (auto v : mesh.vertices()) {
    double angleSum = 0.0, rotation = 0.0;
    for (auto h : v.incoming_halfedges()) {
      if (!h.is_boundary()) angleSum += cornerAngle(mesh, h);
      if (h.edge().is_boundary()) continue;
      // Crossing h from face(h) to face(opp h) turns counter-clockwise about v.
      rotation += fieldTurnAcross(mesh, frames, power, h);
    }
    double x;
    if (v.is_boundary()) {
      // Angle between the two boundary edges in the field's frame: k quarter turns; a straight
      // boundary (k = 2) is regular.
      const double quarterTurns = (angleSum - rotation / 4.0 + boundaryShift[v.idx()]) / (M_PI / 2.0);
      x = 2.0 - quarterTurns;
    } else {
      const double defect = 2.0 * M_PI - angleSum;
      x = (4.0 * defect + rotation) / (2.0 * M_PI);
    }
    index4[v.idx()] = int(std::lround(x));
    worst = std::max(worst, std::abs(x - index4[v.idx()]));
  }
  if (maxResidual) *maxResidual = worst;
  return index4;
}

std::vector<Complex> trivialConnection(const TriMesh& mesh, const FaceFrames& frames, const std::vector<int>& prescribed,
                                       const std::vector<char>& featureVertex, double diagonal) {
  const std::vector<double> defect = angleDefects(mesh);
  std::vector<double> moved(mesh.n_vertices(), 0.0);
  for (auto v : mesh.vertices())
    if (!mesh.is_boundary(v) && !featureVertex[v.idx()]) moved[v.idx()] = defect[v.idx()] - M_PI / 2 * prescribed[v.idx()];
  // Diffused for 1e4 squared diagonals: the flow is the smallest one to within ~1e-6 of a turn.
  return transportWithCurvatureMoved(mesh, frames.transport, moved, 1e4 * diagonal * diagonal);
}

std::vector<Complex> powerFieldFromDirections(const TriMesh& mesh, const FaceFrames& frames,
                                              const std::vector<int32_t>& triangleToInputFace, size_t inputFaces,
                                              const std::vector<std::array<double, 3>>& directions) {
  if (directions.size() != inputFaces)
    throw InputError("the field has " + std::to_string(directions.size()) + " directions but the mesh has " +
                     std::to_string(inputFaces) + " faces: give one direction per face, in the file's face order");
  std::vector<Complex> power(mesh.n_faces());
  for (auto f : mesh.faces()) {
    const int input = triangleToInputFace[f.idx()];
    const auto& d = directions[input];
    // Scaled to its largest component first: 1e200 squared overflowed and read as "zero".
    const double largest = std::max({std::abs(d[0]), std::abs(d[1]), std::abs(d[2])});
    const Vec3 w = largest > 0 ? Vec3(d[0] / largest, d[1] / largest, d[2] / largest) : Vec3(0, 0, 0);
    const Complex z = frames.coordinate(f.idx(), w);
    if (!(std::abs(z) > 1e-9 * std::max(1e-300, w.norm())))
      throw InputError("the field direction of face " + std::to_string(input) +
                       " is zero or normal to the face: give a direction in the face's plane");
    const Complex u = z / std::abs(z), u2 = u * u;
    power[f.idx()] = u2 * u2;
  }
  return power;
}

RimSteps findRimSteps(const TriMesh& mesh, const std::vector<int>& index4) {
  RimSteps steps;
  std::vector<char> walked(mesh.n_halfedges(), 0);
  for (auto start : mesh.halfedges()) {
    if (!start.is_boundary() || walked[start.idx()]) continue;
    std::vector<int> loop;  // index4 of the loop's vertices, in order
    for (auto h = start; !walked[h.idx()]; h = h.next()) {
      walked[h.idx()] = 1;
      loop.push_back(index4[h.to().idx()]);
    }
    // Greedily along the loop (cyclic), each corner in one pair at most.
    const size_t n = loop.size();
    std::vector<char> paired(n, 0);
    size_t pairs = 0, corners = 0;
    for (size_t i = 0; i < n; ++i) {
      if (loop[i] != 0) ++corners;
      if (loop[i] == 0 || paired[i]) continue;
      for (size_t d = 1; d <= 2 && d < n; ++d) {
        const size_t j = (i + d) % n;
        if (!paired[j] && loop[i] * loop[j] < 0) {
          paired[i] = paired[j] = 1;
          ++pairs;
          break;
        }
      }
    }
    if (pairs < 3) continue;  // (a thin sheet's cut end has two, one across each side: Blade)
    ++steps.jaggedLoops;
    steps.corners += corners;
    steps.stepPairs += pairs;
  }
  return steps;
}

void setIndices(const TriMesh& mesh, std::vector<int> index4, CrossField& field) {
  field.index4 = std::move(index4);
  field.singularities.clear();
  field.indexSum4 = 0;
  for (auto v : mesh.vertices()) {
    const int k = field.index4[v.idx()];
    field.indexSum4 += k;
    if (k == 0) continue;
    Singularity s;
    s.vertex = v.idx();
    s.index4 = k;
    s.boundary = v.is_boundary();
    s.valence = (s.boundary ? 3 : 4) - k;
    field.singularities.push_back(s);
  }
}

CrossField computeCrossField(const TriMesh& mesh, const FaceFrames& frames, const Features& features,
                             const CrossFieldOptions& options, const Context& context,
                             const std::vector<Complex>* given, OrderingCache* orderings) {
  OrderingCache ownOrderings;  // shared by the copy's field and the surface's
  if (!orderings) orderings = &ownOrderings;
  const size_t nf = mesh.n_faces();
  if (options.curvatureAlignment < 0) throw InputError("curvature alignment must be >= 0");
  if (!(options.dipoleRadius >= 0)) throw InputError("the singularity pair radius must be >= 0");
  if (!(options.smoothingScale >= 0) || !(options.smoothedAlignment >= 0) || !(options.stableCurvatureDegrees >= 0) ||
      !(options.spikeDefectDegrees > 0))
    throw InputError("field smoothing, its alignment and the stable curvature angle must be >= 0, the spike defect angle > 0");
  CrossField field;
  StepTimer steps(field.stepSeconds);
  std::vector<int> finalIndex4;  // index x 4 of field.power when last computed (empty: not known)
  field.power.assign(nf, Complex(1.0, 0.0));
  field.constrained.assign(nf, 0);
  if (given) {
    if (given->size() != nf)
      throw InputError("the given cross field has " + std::to_string(given->size()) + " values but the mesh has " +
                       std::to_string(nf) + " faces");
    for (size_t f = 0; f < nf; ++f) {
      if (!std::isfinite(std::abs((*given)[f])) || std::abs((*given)[f]) == 0)
        throw InputError("the given cross field is zero or not finite at face " + std::to_string(f));
      field.power[f] = unit((*given)[f]);
    }
  } else {
    constrainFeatureFaces(mesh, frames, features, field);
    const double diagonal = boundingDiagonal(mesh);  // for the scale-free reliability test
    std::vector<Complex> target;
    std::vector<double> weight;
    CrossFieldOptions solveOptions = options;
    FaceFrames turnedFrames;                   // the frames with a turned transport, when there is one
    const FaceFrames* solveFrames = &frames;  // the frames whose transport the smoothness energy uses
    curvatureGuidance(mesh, frames, options, diagonal, target, weight);
    steps.end("guidance");
    if (options.guidance != FieldGuidance::Surface && options.smoothingScale > 0) {
      // Paper 3.1: the field follows "stable principal curvatures". On a scan, the per-face curvature
      // is mostly noise with strong anisotropy, and every bump of the surface turns a field that
      // follows it (Dragon: 600 vertices with angle defects over 45 degrees). So the field is also
      // solved on a copy smoothed by mean curvature flow, and carried back to the surface.
      const double scale = options.smoothingScale * diagonal;
      const TriMesh copy = meanCurvatureFlowCopy(mesh, scale * scale, 4, orderings);  // 64 valid layouts (1 step: 61, 2: 63)
      const FaceFrames copyFrames = computeFaceFrames(copy);
      steps.end("smoothing flow");
      CrossFieldOptions onCopy = options;
      onCopy.guidance = FieldGuidance::Surface;
      const CrossField copyField = computeCrossField(copy, copyFrames, features, onCopy, context, nullptr, orderings);
      field.smoothedCopySingularities = copyField.singularities.size();
      field.smoothedCopyCancelledDipoles = copyField.cancelledDipoles;
      steps.end("copy field");
      std::vector<Complex> carried = carryField(copy, copyFrames, copyField.power, mesh, frames, field.collapsedFaces);
      // How far the surface's own trusted directions are from the copy's (area-weighted mean angle).
      // Measured against the copy's field before its pairs were cancelled (dipoleRadius): a cancelled
      // pair turns the field away from the curvature on purpose, and must not decide the guidance
      // (Casting went over to the copy's, 235 -> 351 patches).
      size_t collapsedAgain = 0;
      const std::vector<Complex> compared =
          copyField.powerBeforeCancelling.empty()
              ? carried
              : carryField(copy, copyFrames, copyField.powerBeforeCancelling, mesh, frames, collapsedAgain);
      double sum = 0, weightSum = 0;
      for (size_t f = 0; f < nf; ++f)
        if (weight[f] > 0 && std::abs(compared[f]) > 0 && !field.constrained[f]) {
          const double w = weight[f] * frames.area[f];
          sum += w * std::abs(std::arg(target[f] / compared[f])) / 4.0;
          weightSum += w;
        }
      field.curvatureDisagreementDeg = weightSum > 0 ? sum / weightSum * 180.0 / M_PI : 0.0;
      steps.end("carry and compare");
      if (options.guidance == FieldGuidance::SmoothedCopy ||
          field.curvatureDisagreementDeg > options.stableCurvatureDegrees) {
        field.followsSmoothedCopy = true;
        target = std::move(carried);
        for (size_t f = 0; f < nf; ++f) weight[f] = std::abs(target[f]) > 0 ? 1.0 : 0.0;
        solveOptions.curvatureAlignment = options.smoothedAlignment;
        // A coarse or noisy mesh has vertices so sharp that any field smooth on it winds round
        // them (Dragon: 600 vertices with defects over 45 degrees, 642 singularities). Their
        // excess curvature is spread for the smoothness energy (a turned transport), and the
        // copy's field, turned to be as smooth under that transport as on the copy, is the target.
        std::vector<Complex> transport = transportWithSpikesSpread(
            mesh, frames, verticesOnFeatures(mesh, features), options.spikeDefectDegrees * M_PI / 180.0, 4.0 * scale * scale,
            field.spreadSpikeVertices, orderings);
        if (field.spreadSpikeVertices > 0) {
          turnedFrames = frames;
          turnedFrames.transport = std::move(transport);
          solveFrames = &turnedFrames;
        }
        steps.end("spread spikes");
        const std::vector<Complex> turned =
            copyFieldUnderTransport(mesh, solveFrames->transport, copyFrames, copyField.power, target, orderings);
        for (size_t f = 0; f < nf; ++f)
          if (std::abs(target[f]) > 0) target[f] = turned[f];  // no value where the copy has collapsed
        steps.end("turn the copy's field");
      }
    }
    // Components are solved one by one (each needs its own anchor or eigenvector).
    std::vector<std::vector<int>> components;
    {
      std::vector<char> seen(nf, 0);
      for (size_t seed = 0; seed < nf; ++seed) {
        if (seen[seed]) continue;
        std::vector<int> faces{int(seed)};
        seen[seed] = 1;
        for (size_t k = 0; k < faces.size(); ++k)
          for (auto g : mesh.ff_range(OpenMesh::FaceHandle(faces[k])))
            if (!seen[g.idx()]) {
              seen[g.idx()] = 1;
              faces.push_back(g.idx());
            }
        std::sort(faces.begin(), faces.end());  // unknowns in face order: one pattern with the other face systems
        components.push_back(std::move(faces));
      }
    }
    for (const auto& faces : components) solveComponent(mesh, *solveFrames, solveOptions, faces, target, weight, field, context, steps, orderings);
    // An interior vertex of index >= +3/4 (valence 1 or 0) has no quad layout around it (valence 2,
    // a crease's tip, has one: two patches meet there at half turns). Curvature guidance puts such
    // vertices where the directions it trusts wind round a point, e.g. a UV sphere's poles, whose
    // thin triangles each have an anisotropic shape operator along the meridians (index +1); the
    // smoothest field splits them into index +1/4 singularities. So the guidance is dropped around
    // them, over a growing radius, and the field solved again; kept only when it lowers the sum over
    // such vertices of index4 - 2. Vertices on feature curves are left alone (the features fix the
    // field there).
    auto onFeature = [&](OpenMesh::VertexHandle v) {
      for (auto e : mesh.ve_range(v))
        if (features.isFeatureEdge[e.idx()]) return true;
      return false;
    };
    // Such vertices (into `centres`) and the sum of their index4 - 2.
    auto excess = [&](std::vector<OpenMesh::VertexHandle>& centres) {
      std::vector<int> index4 = computeIndices(mesh, frames, field.power, &field.maxIndexResidual);
      centres.clear();
      int sum = 0;
      for (auto v : mesh.vertices())
        if (index4[v.idx()] >= 3 && !mesh.is_boundary(v) && !onFeature(v)) {
          sum += index4[v.idx()] - 2;
          centres.push_back(v);
        }
      finalIndex4 = std::move(index4);
      return sum;
    };
    // Zero guidance within `radius` of the centres; the number of faces that had some.
    auto dropGuidance = [&](const std::vector<OpenMesh::VertexHandle>& centres, double radius) {
      size_t dropped = 0;
      for (auto f : mesh.faces()) {
        if (weight[f.idx()] == 0) continue;
        const Vec3 c = mesh.calc_face_centroid(f);
        for (auto v : centres)
          if ((c - mesh.point(v)).norm() < radius) {
            weight[f.idx()] = 0;
            ++dropped;
            break;
          }
      }
      return dropped;
    };
    std::vector<OpenMesh::VertexHandle> centres, next;
    int current = excess(centres);
    for (double radius : {0.1, 0.2, 0.4}) {
      if (centres.empty()) break;
      const std::vector<Complex> previousPower = field.power;
      const std::vector<double> previousWeight = weight;
      const size_t dropped = dropGuidance(centres, radius * diagonal);
      if (dropped == 0) continue;
      for (const auto& faces : components) solveComponent(mesh, *solveFrames, solveOptions, faces, target, weight, field, context, steps, orderings);
      const int after = excess(next);
      if (after < current) {
        field.guidanceDroppedFaces += dropped;
        current = after;
        centres.swap(next);
      } else {
        field.power = previousPower;
        weight = previousWeight;
        finalIndex4.clear();
      }
    }
    // Where that is not enough (a fan of needles round a vertex: the relaxed field, complex values
    // rather than unit ones, winds round it at almost no cost by shrinking there, even when it is the
    // smoothest), the guidance is dropped around them, their spokes are made stiffer, ten times each
    // round, and the solve is repeated on unit values per face, so that the field turns round the
    // fan's rim instead. The round with the lowest sum is kept.
    std::vector<double> edgeScale(mesh.n_edges(), 1.0);
    int best = current;
    std::vector<Complex> bestPower = field.power;
    for (int round = 0; round < 4 && best > 0; ++round) {
      for (auto v : centres)
        for (auto e : mesh.ve_range(v)) edgeScale[e.idx()] *= 10.0;
      dropGuidance(centres, 0.1 * double(1 << round) * diagonal);
      for (const auto& faces : components)
        solveComponent(mesh, *solveFrames, solveOptions, faces, target, weight, field, context, steps, orderings, &edgeScale);
      const int now = excess(centres);
      if (now < best) {
        best = now;
        bestPower = field.power;
        field.stiffenedFans = size_t(round + 1);
      }
    }
    if (field.power != bestPower) {  // the last round solved was not kept: its indices are not these
      field.power = bestPower;
      finalIndex4.clear();
    }
    repairFeatureCorners(mesh, frames, features, solveOptions, components, target, weight, field, finalIndex4, context,
                         steps, orderings);
    if (options.dipoleRadius > 0)
      cancelDipoles(mesh, frames, features, solveOptions, components, *solveFrames, target, weight, diagonal, field,
                    finalIndex4, context, steps, orderings);
  }
  field.direction.resize(nf);
  for (size_t f = 0; f < nf; ++f) field.direction[f] = std::polar(1.0, std::arg(field.power[f]) / 4.0);

  // (The solve's last index computation is of this field unless a later round was not kept.)
  if (finalIndex4.empty()) finalIndex4 = computeIndices(mesh, frames, field.power, &field.maxIndexResidual);
  setIndices(mesh, std::move(finalIndex4), field);
  steps.end("indices");
  return field;
}

}  // namespace quadmatch
