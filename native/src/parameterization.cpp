#include "quadmatch/parameterization.h"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <Eigen/CholmodSupport>
#include <limits>
#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <map>
#include <numeric>
#include <optional>
#include <unordered_map>

#include "quadmatch/cholmod_ordering.h"
#include "quadmatch/serial_openmp.h"
#include "quadmatch/errors.h"
#include "quadmatch/geometry.h"
#include "quadmatch/given_parameterization.h"

namespace quadmatch {

// ---------------------------------------------------------------------------------------------
// Exact grid arithmetic
// ---------------------------------------------------------------------------------------------

Transition Transition::inverse() const {
  Transition inv;
  inv.rotation = (4 - rotation) % 4;
  GridUV t = rotateQuarter(translation, inv.rotation);
  inv.translation = {-t[0], -t[1]};
  return inv;
}

Transition Transition::compose(const Transition& other) const {
  Transition c;
  c.rotation = (rotation + other.rotation) % 4;
  GridUV t = rotateQuarter(other.translation, rotation);
  c.translation = {t[0] + translation[0], t[1] + translation[1]};
  return c;
}


namespace {

using OpenMesh::EdgeHandle;
using OpenMesh::FaceHandle;
using OpenMesh::HalfedgeHandle;
using OpenMesh::VertexHandle;

/// The uv angle round an interior vertex: the signed angles of its corners (a flipped one counts
/// negative), each from its face's next vertex to its previous one. `edgeUV(c, h)` is the uv of the
/// edge from the corner at c to the corner at h, in c's face.
template <class EdgeUV>
double ringAngleSum(const TriMesh& mesh, VertexHandle v, EdgeUV&& edgeUV) {
  double total = 0.0;
  for (auto c : mesh.vih_range(v)) {
    const std::array<double, 2> a = edgeUV(c, mesh.next_halfedge_handle(c)), b = edgeUV(c, mesh.prev_halfedge_handle(c));
    total += signedAngle(a[0], a[1], b[0], b[1]);
  }
  return total;
}

// Hessian entries the Poisson solve may assemble (16 bytes each as triplets: 2.4 GB at most). The
// corpus needs 2e4 to 1e8 (Block with its 30 degree edges sharp).
constexpr double kHessianTermBudget = 1.5e8;

// 2x2 integer matrices (quarter turns with signs, and sums of them).
using Mat2 = std::array<long long, 4>;  // row-major
Mat2 identity2() { return {1, 0, 0, 1}; }
Mat2 rotation2(int k) {
  switch (((k % 4) + 4) % 4) {
    case 0: return {1, 0, 0, 1};
    case 1: return {0, -1, 1, 0};
    case 2: return {-1, 0, 0, -1};
    default: return {0, 1, -1, 0};
  }
}
Mat2 mul(const Mat2& a, const Mat2& b) {
  return {a[0] * b[0] + a[1] * b[2], a[0] * b[1] + a[1] * b[3], a[2] * b[0] + a[3] * b[2], a[2] * b[1] + a[3] * b[3]};
}
Mat2 add(const Mat2& a, const Mat2& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]}; }
Mat2 neg(const Mat2& a) { return {-a[0], -a[1], -a[2], -a[3]}; }
bool isZero(const Mat2& a) { return !a[0] && !a[1] && !a[2] && !a[3]; }

/// A corner value in terms of the unknowns: M y_v + sum_a N_a tau_a.
struct CornerExpr {
  int vertex = -1;
  Mat2 m = identity2();
  std::vector<std::pair<int, Mat2>> taus;  // (arc, N)
};

void addTau(CornerExpr& e, int arc, const Mat2& n) {
  for (auto& [a, m] : e.taus)
    if (a == arc) {
      m = add(m, n);
      return;
    }
  e.taus.emplace_back(arc, n);
}

void leftMultiply(CornerExpr& e, const Mat2& r) {
  e.m = mul(r, e.m);
  for (auto& [a, m] : e.taus) m = mul(r, m);
}

// Scalar linear rows over scalar unknowns: y_v -> 2v, 2v+1; tau_a -> 2V + 2a, 2V + 2a + 1.
using Row = std::vector<std::pair<int, long long>>;

void normalize(Row& row) {
  std::sort(row.begin(), row.end());
  Row out;
  for (const auto& [var, c] : row) {
    if (!out.empty() && out.back().first == var) out.back().second += c;
    else out.emplace_back(var, c);
  }
  out.erase(std::remove_if(out.begin(), out.end(), [](const auto& t) { return t.second == 0; }), out.end());
  row = std::move(out);
}

Row componentRow(const CornerExpr& e, int component, int nVertices) {
  Row row;
  for (int j = 0; j < 2; ++j)
    if (e.m[2 * component + j]) row.emplace_back(2 * e.vertex + j, e.m[2 * component + j]);
  for (const auto& [a, n] : e.taus)
    for (int j = 0; j < 2; ++j)
      if (n[2 * component + j]) row.emplace_back(2 * nVertices + 2 * a + j, n[2 * component + j]);
  normalize(row);
  return row;
}

/// Exact Gaussian elimination with dyadic coefficients (multiples of 1/scale), so every
/// eliminated unknown is an exact combination of the free ones: snapping the free unknowns to
/// multiples of `scale` grid steps then satisfies every row bit for bit. Unit pivots are preferred;
/// a pivot of 2 or 4 is needed where a rotation centre is forced (det(R^k - I) = 2 or 4).
class DyadicElimination {
 public:
  /// The first scale tried; kFineScale when that leaves a row without an exact pivot or an
  /// expansion off the grid (chains of pivots 2 or 4: Joint at 60 degrees with its vertices and
  /// faces in another order needed 1/32).
  static constexpr long long kScale = 16;
  static constexpr long long kFineScale = 1024;

  DyadicElimination(int nVars, long long scale) : scale_(scale), expr_(size_t(nVars)), isPivot_(size_t(nVars), 0) {}

  long long scale() const { return scale_; }

  /// Reduces the integer row by the earlier pivots and eliminates one unknown. `preference` ranks
  /// candidate unknowns (lower is better; < 0 means never). Returns false when the row is not empty
  /// and no exact pivot exists (the constraint then is not enforced).
  template <class Preference>
  bool add(Row row, Preference preference) {
    for (auto& [var, c] : row) c *= scale_;
    if (!reduce(row)) return false;
    if (row.empty()) return true;  // redundant
    int best = bestPivot(row, preference);
    if (best < 0) {
      // Every row is homogeneous, so it may be divided by its content: a reduced row of halves
      // only (Fandisk at 30 degrees mirrored: fourteen unknowns, each 1/2) has unit pivots then.
      long long content = 0;
      for (const auto& [var, c] : row) content = std::gcd(content, std::abs(c));
      if (content == scale_) return false;
      for (auto& [var, c] : row) c = c / content * scale_;
      best = bestPivot(row, preference);
      if (best < 0) return false;
    }
    long long pivot = 0;
    Row rest;
    for (const auto& [var, c] : row) {
      if (var == best) pivot = c;
      else rest.emplace_back(var, c);
    }
    // p x_p + sum c_i x_i = 0  =>  x_p = sum (-c_i / p) x_i   (scaled: -c_i * scale / p)
    for (auto& [var, c] : rest) c = -c * scale_ / pivot;
    expr_[best] = std::move(rest);
    isPivot_[best] = 1;
    order_.push_back(best);
    return true;
  }

  bool isPivot(int var) const { return isPivot_[var]; }
  size_t pivots() const { return order_.size(); }

  /// Every unknown as a combination of free unknowns (coefficients scaled by scale()). Empty, with the
  /// unknown in `inexact`, when a product leaves the dyadic grid: chains of pivots 2 or 4 (rotation
  /// centres forced through feature rows), on CAD meshes with thousands of sharp edges.
  /// `termBudget` bounds the total length of the expansions: when the rows couple the unknowns
  /// densely (a chain of features round a handle feeding every closure), the expansion fills in
  /// quadratically; it then stops and returns empty with `inexact` = -1.
  std::vector<Row> expansions(int& inexact, size_t termBudget) const {
    inexact = -1;
    size_t terms = 0;
    std::vector<Row> full(expr_.size());
    for (size_t v = 0; v < expr_.size(); ++v)
      if (!isPivot_[v]) full[v] = {{int(v), scale_}};
    // A pivot's expression only holds unknowns that were not pivots yet: expand in reverse order.
    for (auto it = order_.rbegin(); it != order_.rend(); ++it) {
      Row out;
      for (const auto& [var, c] : expr_[*it])
        for (const auto& [free, d] : full[var]) {
          if ((c * d) % scale_ != 0) {
            inexact = *it;
            return {};
          }
          out.emplace_back(free, c * d / scale_);
        }
      normalize(out);
      terms += out.size();
      if (terms > termBudget) return {};
      full[*it] = std::move(out);
    }
    return full;
  }

 private:
  /// Best (rank, |pivot|): a vertex's own position with pivot 2 beats a unit translation, which keeps
  /// the expressions short (translations stay free) and the reduced system sparse. -1: none exact.
  template <class Preference>
  int bestPivot(const Row& row, Preference preference) const {
    int best = -1, bestRank = 1 << 30;
    long long bestMagnitude = 0;
    for (const auto& [var, c] : row) {
      const long long magnitude = std::abs(c);
      if (magnitude != scale_ && magnitude != 2 * scale_ && magnitude != 4 * scale_) continue;
      const int rank = preference(var);
      if (rank < 0 || rank > bestRank || (rank == bestRank && magnitude >= bestMagnitude)) continue;
      bool divisible = true;  // every other coefficient must stay dyadic after the division
      for (const auto& [other, d] : row)
        if (other != var && (d * scale_) % magnitude != 0) divisible = false;
      if (!divisible) continue;
      best = var;
      bestRank = rank;
      bestMagnitude = magnitude;
    }
    return best;
  }

  bool reduce(Row& row) {
    normalize(row);
    for (int guard = 0; guard < 1000000; ++guard) {
      auto it = std::find_if(row.begin(), row.end(), [&](const auto& t) { return isPivot_[t.first]; });
      if (it == row.end()) return true;
      const auto [var, c] = *it;
      row.erase(it);
      for (const auto& [other, d] : expr_[var]) {
        if ((c * d) % scale_ != 0) return false;
        row.emplace_back(other, c * d / scale_);
      }
      normalize(row);
    }
    throw SolverError("parameterization: constraint elimination did not terminate");
  }

  long long scale_;
  std::vector<Row> expr_;
  std::vector<char> isPivot_;
  std::vector<int> order_;
};

struct Arc {
  std::vector<HalfedgeHandle> forward;  ///< consecutive cut halfedges; side A = face(forward[i])
  int rotation = 0;                     ///< x_B = R^rotation x_A + tau
  int start = -1, end = -1;             ///< node vertices
};

/// The quarter turns p of the combed field across halfedge h: combed[opp] = i^p e^{i theta} r
/// combed[f], with theta the field's own turn there (fieldTurnAcross / 4, in (-45, 45] degrees).
/// Read against theta, not rounded from the whole angle: at a tie (the arms 45 degrees apart)
/// rounding picked a side by the last bit, so a dual-tree edge could get a jump and the vertex
/// indices, which sum theta, disagreed with the parameterization's jumps (a cube with holes: the
/// rotation changed along an arc).
int combedJump(const TriMesh& mesh, const FaceFrames& frames, const CrossField& field,
               const std::vector<Complex>& combed, OpenMesh::HalfedgeHandle h) {
  const Complex transported = frames.transport[h.idx()] * combed[mesh.face_handle(h).idx()];
  const Complex ratio = combed[mesh.opposite_face_handle(h).idx()] / transported;
  const double rest = std::arg(ratio) - fieldTurnAcross(mesh, frames, field.power, h) / 4.0;
  return ((int(std::lround(rest / (M_PI / 2))) % 4) + 4) % 4;
}

/// Combs the field along a BFS dual spanning tree and returns the jump per halfedge (combedJump;
/// 0 on tree edges).
void combField(const TriMesh& mesh, const FaceFrames& frames, const CrossField& field, std::vector<Complex>& combed,
               std::vector<char>& inTree, std::vector<int>& mismatch) {
  const size_t nf = mesh.n_faces();
  combed = field.direction;
  inTree.assign(mesh.n_edges(), 0);
  std::vector<char> seen(nf, 0);
  const Complex quarter(0, 1);
  for (size_t root = 0; root < nf; ++root) {
    if (seen[root]) continue;
    seen[root] = 1;
    std::deque<int> queue{int(root)};
    while (!queue.empty()) {
      const int f = queue.front();
      queue.pop_front();
      for (auto h : mesh.fh_range(FaceHandle(f))) {
        if (mesh.is_boundary(mesh.edge_handle(h))) continue;
        const int g = mesh.opposite_face_handle(h).idx();
        if (seen[g]) continue;
        seen[g] = 1;
        inTree[mesh.edge_handle(h).idx()] = 1;
        combed[g] *= std::pow(quarter, (4 - combedJump(mesh, frames, field, combed, h)) % 4);
        queue.push_back(g);
      }
    }
  }
  mismatch.assign(mesh.n_halfedges(), 0);
  for (auto h : mesh.halfedges())
    if (!h.edge().is_boundary() && !inTree[h.edge().idx()])
      mismatch[h.idx()] = combedJump(mesh, frames, field, combed, h);
}

/// Cut edges: interior edges not crossed by the dual tree, then leaves that are neither singular nor
/// on the boundary are retracted. Not a leaf edge across which the combed field jumps: its end is a
/// cone of the combing that the field's index rounding did not see (the tip of a needle 100 times
/// the model's size, its angle sum nearly 0), and retracting the edge left the jump on no arc (the
/// rotation then changed along an arc through its other end: an internal error).
std::vector<char> buildCut(const TriMesh& mesh, const std::vector<char>& inTree, const std::vector<char>& singular,
                           const std::vector<int>& mismatch) {
  std::vector<char> cut(mesh.n_edges(), 0);
  std::vector<int> degree(mesh.n_vertices(), 0);
  for (auto e : mesh.edges())
    if (!e.is_boundary() && !inTree[e.idx()]) {
      cut[e.idx()] = 1;
      ++degree[e.v0().idx()];
      ++degree[e.v1().idx()];
    }
  std::vector<int> queue;
  for (auto v : mesh.vertices())
    if (degree[v.idx()] == 1 && !singular[v.idx()] && !v.is_boundary()) queue.push_back(v.idx());
  while (!queue.empty()) {
    const int v = queue.back();
    queue.pop_back();
    if (degree[v] != 1) continue;
    for (auto e : mesh.ve_range(VertexHandle(v)))
      if (cut[e.idx()]) {
        if (mismatch[e.h0().idx()] != 0) break;
        cut[e.idx()] = 0;
        --degree[v];
        const int w = e.v0().idx() == v ? e.v1().idx() : e.v0().idx();
        if (--degree[w] == 1 && !singular[w] && !mesh.is_boundary(VertexHandle(w))) queue.push_back(w);
        break;
      }
  }
  return cut;
}

std::vector<Arc> splitIntoArcs(const TriMesh& mesh, const std::vector<char>& cut, const std::vector<char>& singular,
                               const std::vector<int>& mismatch, std::vector<int>& arcOfEdge) {
  std::vector<int> degree(mesh.n_vertices(), 0);
  for (auto e : mesh.edges())
    if (cut[e.idx()]) {
      ++degree[e.v0().idx()];
      ++degree[e.v1().idx()];
    }
  auto isNode = [&](int v) { return degree[v] != 2 || singular[v] || mesh.is_boundary(VertexHandle(v)); };
  arcOfEdge.assign(mesh.n_edges(), -1);
  std::vector<Arc> arcs;
  auto trace = [&](int startVertex, HalfedgeHandle first) {
    Arc arc;
    arc.start = startVertex;
    HalfedgeHandle h = first;
    while (true) {
      arcOfEdge[mesh.edge_handle(h).idx()] = int(arcs.size());
      arc.forward.push_back(h);
      const int w = mesh.to_vertex_handle(h).idx();
      if (isNode(w) || w == startVertex) {
        arc.end = w;
        break;
      }
      HalfedgeHandle next;
      for (auto g : mesh.voh_range(VertexHandle(w)))
        if (cut[mesh.edge_handle(g).idx()] && arcOfEdge[mesh.edge_handle(g).idx()] < 0) next = g;
      if (!next.is_valid()) {
        arc.end = w;
        break;
      }
      h = next;
    }
    arc.rotation = (4 - mismatch[arc.forward[0].idx()]) % 4;
    for (auto fh : arc.forward)
      if ((4 - mismatch[fh.idx()]) % 4 != arc.rotation)
        throw SolverError("parameterization: the rotation changes along a cut arc (inconsistent combing)");
    arcs.push_back(std::move(arc));
  };
  for (auto v : mesh.vertices())
    if (isNode(v.idx()))
      for (auto h : mesh.voh_range(v))
        if (cut[mesh.edge_handle(h).idx()] && arcOfEdge[mesh.edge_handle(h).idx()] < 0) trace(v.idx(), h);
  // Cut loops through regular vertices only: start anywhere.
  for (auto e : mesh.edges())
    if (cut[e.idx()] && arcOfEdge[e.idx()] < 0) trace(e.v0().idx(), e.h0());
  return arcs;
}

/// The Poisson energy over the free unknowns, kept for the local solves: its Hessian (both
/// triangles, the global solve's pattern) and its linear term. A local solve reads its region's rows
/// from it, each row first brought up to the faces' current stiffness: for every face of the row's
/// unknown, the stiffness its terms in that row were last added at. On a CAD part a region's unknowns
/// include cut-arc translations that move thousands of faces, whose energies, assembled anew for each
/// solve, summed 150 contributions into each Hessian entry (Sharp sphere at 30 degrees: 7.4e8 per
/// parameterization, 12 s).
class KeptEnergy {
 public:
  /// `lower`: the Hessian's lower triangle at stiffness 1; `columnFaceStart`, `columnFaces`: for every
  /// unknown, the faces whose corners depend on it (a face may be listed more than once).
  KeptEnergy(const Eigen::SparseMatrix<double>& lower, Eigen::VectorXd linear, const std::vector<int>& columnFaceStart,
             const std::vector<int>& columnFaces, int nFaces)
      : linear(std::move(linear)), faceStart_(columnFaceStart.size(), 0) {
    const Eigen::SparseMatrix<double> strictlyLower = lower.triangularView<Eigen::StrictlyLower>();
    const Eigen::SparseMatrix<double> strictlyUpper = strictlyLower.transpose();
    hessian = lower + strictlyUpper;  // sorted rows in every column: what addRow walks
    std::vector<int> listedIn(size_t(nFaces), -1);  // the column a face was last listed in
    for (size_t col = 0; col + 1 < columnFaceStart.size(); ++col) {
      for (int i = columnFaceStart[col]; i < columnFaceStart[col + 1]; ++i)
        if (listedIn[columnFaces[i]] != int(col)) {
          listedIn[columnFaces[i]] = int(col);
          faces_.push_back(columnFaces[i]);
        }
      faceStart_[col + 1] = int(faces_.size());
    }
    appliedStiffness_.assign(faces_.size(), 1.0);
  }
  /// Calls stale(face, entry) for each face of row `col` whose terms there are at another stiffness
  /// than stiffness[face]; `entry` names the pair for appliedStiffness().
  template <class Stale>
  void forStaleFaces(int col, const std::vector<double>& stiffness, Stale&& stale) const {
    for (int i = faceStart_[col]; i < faceStart_[col + 1]; ++i)
      if (appliedStiffness_[i] != stiffness[faces_[i]]) stale(faces_[i], i);
  }
  double& appliedStiffness(int entry) { return appliedStiffness_[entry]; }
  /// Adds value(term) for each term of `terms` (ascending columns, all in the pattern) to the
  /// Hessian's row (= column) a.
  template <class Terms, class Value>
  void addRow(int a, const Terms& terms, Value&& value) {
    const int* inner = hessian.innerIndexPtr();
    double* values = hessian.valuePtr();
    const int* end = inner + hessian.outerIndexPtr()[a + 1];
    const int* p = inner + hessian.outerIndexPtr()[a];
    for (const auto& term : terms) {
      // The terms ascend and are most of the column's nearby entries: a galloping search forward.
      size_t step = 1;
      while (p + step < end && p[step] <= term.column) step *= 2;
      p = std::lower_bound(p, std::min(p + step, end), term.column);
      if (p == end || *p != term.column) throw SolverError("parameterization: a face's term is outside the Hessian's pattern");
      values[p - inner] += value(term);
    }
  }
  Eigen::SparseMatrix<double> hessian;
  Eigen::VectorXd linear;

 private:
  std::vector<int> faceStart_, faces_;  // per unknown, its faces once each
  std::vector<double> appliedStiffness_;
};

}  // namespace

Parameterization computeParameterization(const TriMesh& mesh, const FaceFrames& frames, const Features& features,
                                         const CrossField& field, const ParameterizationOptions& options,
                                         const Context& context) {
  if (!(options.sizing > 0 && options.sizing <= 1)) throw InputError("sizing must be in (0, 1]");
  const int nV = int(mesh.n_vertices());
  Parameterization param;
  param.h = options.sizing * boundingDiagonal(mesh);
  const bool given = !options.givenGradients.empty();
  if (given) {
    if (options.givenGradients.size() != mesh.n_faces() || !(options.givenUnit > 0))
      throw InputError("the given parameterization does not match the mesh");
    param.h = options.givenUnit;
    param.given = true;
  }
  StepTimer steps(param.stepSeconds);

  std::vector<char> singular(mesh.n_vertices(), 0);
  for (const auto& s : field.singularities)
    if (!s.boundary) singular[s.vertex] = 1;
  // Singularities, and boundary vertices whose index is not 0 (corners of the boundary).
  auto special = [&](VertexHandle v) { return singular[v.idx()] || (field.index4[v.idx()] != 0 && mesh.is_boundary(v)); };

  // 1. Combing, cut graph, arcs.
  std::vector<char> inTree;
  std::vector<int> mismatch;
  combField(mesh, frames, field, param.combed, inTree, mismatch);
  // A given map: its combed chart in face f is its own turned by r_f quarter turns (combed = axis x
  // i^r_f), so the period jump across h is r_g - r_f - k_h, exactly (combing by the field's angles
  // could pick other arms where the map is strongly sheared).
  std::vector<int> givenTurn;
  if (given) {
    // Re-comb along the same tree with r_g = r_f + k_h, so the jump is 0 on tree edges.
    givenTurn.assign(mesh.n_faces(), -1);
    for (auto root : mesh.faces()) {
      if (givenTurn[root.idx()] >= 0) continue;
      givenTurn[root.idx()] = 0;
      std::deque<int> queue{root.idx()};
      while (!queue.empty()) {
        const int f = queue.front();
        queue.pop_front();
        for (auto h : mesh.fh_range(FaceHandle(f))) {
          if (!inTree[mesh.edge_handle(h).idx()]) continue;
          const int g = mesh.opposite_face_handle(h).idx();
          if (givenTurn[g] >= 0) continue;
          givenTurn[g] = (givenTurn[f] + options.givenRotation[h.idx()]) & 3;
          queue.push_back(g);
        }
      }
    }
    for (auto f : mesh.faces()) {
      const auto& [gu, gv] = options.givenGradients[f.idx()];
      param.combed[f.idx()] = givenAxis(frames, f.idx(), gu, gv) * std::pow(Complex(0, 1), givenTurn[f.idx()]);
    }
    for (auto h : mesh.halfedges())
      if (!h.edge().is_boundary())
        mismatch[h.idx()] =
            ((givenTurn[h.opp().face().idx()] - givenTurn[h.face().idx()] - options.givenRotation[h.idx()]) % 4 + 4) % 4;
  }
  param.isCutEdge = buildCut(mesh, inTree, singular, mismatch);
  std::vector<int> arcOfEdge;
  const std::vector<Arc> arcs = splitIntoArcs(mesh, param.isCutEdge, singular, mismatch, arcOfEdge);
  param.arcs = arcs.size();
  param.cutEdges = size_t(std::count(param.isCutEdge.begin(), param.isCutEdge.end(), 1));
  const int nA = int(arcs.size());
  const int nVars = 2 * nV + 2 * nA;
  std::vector<signed char> arcSide(mesh.n_halfedges(), 0);  // +1: side A -> B crossing, -1: B -> A
  for (const Arc& arc : arcs)
    for (auto h : arc.forward) {
      arcSide[h.idx()] = 1;
      arcSide[mesh.opposite_halfedge_handle(h).idx()] = -1;
    }
  context.checkCancelled();

  steps.end("cut");
  // 2. Corner expressions by walking CCW around every vertex; closure rows where the walk returns.
  std::vector<CornerExpr> corner(mesh.n_halfedges());
  std::vector<Row> closureRows;
  std::vector<int> closureVertex;
  auto crossCCW = [&](CornerExpr e, HalfedgeHandle h) {
    // Crossing edge(h) from face(h) to face(opp h).
    const int a = arcOfEdge[mesh.edge_handle(h).idx()];
    if (a < 0) return e;
    const Arc& arc = arcs[a];
    if (arcSide[h.idx()] > 0) {
      leftMultiply(e, rotation2(arc.rotation));
      addTau(e, a, identity2());
    } else {
      const Mat2 back = rotation2(-arc.rotation);
      leftMultiply(e, back);
      addTau(e, a, neg(back));
    }
    return e;
  };
  for (auto v : mesh.vertices()) {
    if (!v.halfedge().is_valid()) continue;
    HalfedgeHandle start;
    if (v.is_boundary()) {
      // First corner of the fan: walk clockwise from the last one until the boundary.
      HalfedgeHandle h = mesh.opposite_halfedge_handle(mesh.halfedge_handle(v));
      while (!mesh.is_boundary(mesh.opposite_halfedge_handle(mesh.next_halfedge_handle(h))))
        h = mesh.opposite_halfedge_handle(mesh.next_halfedge_handle(h));
      start = h;
    } else {
      start = mesh.opposite_halfedge_handle(mesh.halfedge_handle(v));
    }
    CornerExpr e;
    e.vertex = v.idx();
    HalfedgeHandle h = start;
    while (true) {
      corner[h.idx()] = e;
      const HalfedgeHandle opp = mesh.opposite_halfedge_handle(h);
      if (mesh.is_boundary(opp)) break;
      e = crossCCW(e, h);
      h = mesh.prev_halfedge_handle(opp);
      if (h == start) {
        // Closure: C(y_v) - y_v = 0.
        CornerExpr closure = e;
        closure.m = add(closure.m, neg(identity2()));
        const bool trivial = isZero(closure.m) && std::all_of(closure.taus.begin(), closure.taus.end(),
                                                              [](const auto& t) { return isZero(t.second); });
        if (!trivial)
          for (int c = 0; c < 2; ++c) {
            Row row = componentRow(closure, c, nV);
            if (!row.empty()) {
              closureRows.push_back(row);
              closureVertex.push_back(v.idx());
            }
          }
        break;
      }
    }
  }

  // 3. Feature edges are isolines of the coordinate most perpendicular to them.
  param.isolineCoordinate.assign(mesh.n_edges(), -1);
  std::vector<Row> isolineRows;
  for (auto e : mesh.edges()) {
    if (!features.isFeatureEdge[e.idx()]) continue;
    const HalfedgeHandle h = e.h0().is_boundary() ? e.h1() : e.h0();
    const int f = mesh.face_handle(h).idx();
    const Complex d = frames.coordinate(f, mesh.point(mesh.to_vertex_handle(h)) - mesh.point(mesh.from_vertex_handle(h)));
    const Complex rel = d / param.combed[f];
    const int c = std::abs(rel.real()) >= std::abs(rel.imag()) ? 1 : 0;  // along u => v constant
    param.isolineCoordinate[e.idx()] = c;
    Row row = componentRow(corner[mesh.prev_halfedge_handle(h).idx()], c, nV);
    Row other = componentRow(corner[h.idx()], c, nV);
    for (auto& [var, coef] : other) row.emplace_back(var, -coef);
    normalize(row);
    if (!row.empty()) isolineRows.push_back(row);
  }

  // 4. Elimination, exact with dyadic pivots: isolines first (pivot on vertex unknowns), then every
  // closure: a singular vertex's row is solved for its own position (the rotation centre, pivots 1
  // and 2), a non-singular branch node's for the translation of its arc towards the parent. The
  // translations stay free, so expressions stay short and the reduced system sparse. Last, one gauge
  // vertex (a regular one) per connected component.
  const std::vector<int> component = vertexComponents(mesh);
  std::vector<std::vector<int>> nodeArcs(mesh.n_vertices());
  for (int a = 0; a < nA; ++a) {
    nodeArcs[arcs[a].start].push_back(a);
    nodeArcs[arcs[a].end].push_back(a);
  }
  std::vector<int> parentArc(mesh.n_vertices(), -1), depth(mesh.n_vertices(), -1);
  {
    std::deque<int> queue;
    auto grow = [&] {
      while (!queue.empty()) {
        const int n = queue.front();
        queue.pop_front();
        for (int b : nodeArcs[n]) {
          const int m = arcs[b].start == n ? arcs[b].end : arcs[b].start;
          if (depth[m] >= 0) continue;
          depth[m] = depth[n] + 1;
          parentArc[m] = b;
          queue.push_back(m);
        }
      }
    };
    for (int a = 0; a < nA; ++a)
      for (int n : {arcs[a].start, arcs[a].end})
        if (mesh.is_boundary(VertexHandle(n)) && depth[n] < 0) {
          depth[n] = 0;
          queue.push_back(n);
        }
    grow();
    for (int a = 0; a < nA; ++a)
      for (int n : {arcs[a].start, arcs[a].end})
        if (depth[n] < 0) {
          depth[n] = 0;
          queue.push_back(n);
          grow();
        }
  }
  auto isTau = [&](int var) { return var >= 2 * nV; };
  // Typical meshes need a few terms per unknown; 64 per unknown (and 4M at least) is ample.
  const size_t termBudget = std::max<size_t>(64 * size_t(nVars), size_t(1) << 22);
  std::vector<size_t> closureOrder(closureRows.size());
  for (size_t i = 0; i < closureOrder.size(); ++i) closureOrder[i] = i;
  std::stable_sort(closureOrder.begin(), closureOrder.end(),
                   [&](size_t a, size_t b) { return depth[closureVertex[a]] > depth[closureVertex[b]]; });
  // Every row eliminated on one grid, with what could not be kept exactly.
  struct Eliminated {
    DyadicElimination rows;
    std::vector<Row> expansion;
    int inexact = -1;  ///< the unknown whose expansion left the grid, or -1
    size_t nonExact = 0, aligned = 0;
    std::pair<bool, size_t> rank() const { return {inexact >= 0, nonExact}; }
  };
  auto eliminate = [&](long long scale) {
    Eliminated e{DyadicElimination(nVars, scale), {}};
    DyadicElimination& elimination = e.rows;
    for (const Row& row : isolineRows)
      if (!elimination.add(row, [&](int var) { return isTau(var) ? 10 : (singular[var / 2] ? 1 : 0); })) ++e.nonExact;
    for (size_t i : closureOrder) {
      const int v = closureVertex[i];
      const int parent = parentArc[v];
      auto preference = [&](int var) {
        if (isTau(var)) return (var - 2 * nV) / 2 == parent ? 2 : 3;
        return var / 2 == v ? 0 : 5;
      };
      if (!elimination.add(closureRows[i], preference)) ++e.nonExact;
    }
    for (const auto& [a, c] : options.zeroTranslations) {
      if (a < 0 || a >= nA || c < 0 || c > 1) throw SolverError("parameterization: a held translation names no arc");
      if (elimination.add(Row{{2 * nV + 2 * a + c, 1}}, [&](int var) { return isTau(var) ? 0 : 5; })) ++e.aligned;
      else ++e.nonExact;
    }
    std::vector<char> gauged(mesh.n_vertices(), 0);
    for (auto v : mesh.vertices()) {
      const int c = component[v.idx()];
      if (gauged[c]) continue;
      int gauge = -1;
      for (auto w : mesh.vertices())  // a regular vertex whose position is still free, if any
        if (component[w.idx()] == c && !singular[w.idx()] && !elimination.isPivot(2 * w.idx()) &&
            !elimination.isPivot(2 * w.idx() + 1)) {
          gauge = w.idx();
          break;
        }
      if (gauge < 0) gauge = v.idx();
      for (int k = 0; k < 2; ++k)
        if (!elimination.add(Row{{2 * gauge + k, 1}}, [](int) { return 0; })) ++e.nonExact;
      gauged[c] = 1;
    }
    e.expansion = elimination.expansions(e.inexact, termBudget);
    return e;
  };
  Eliminated eliminated = eliminate(DyadicElimination::kScale);
  if (eliminated.inexact >= 0 || eliminated.nonExact > 0) {  // the same rows on the finer grid, if better
    Eliminated fine = eliminate(DyadicElimination::kFineScale);
    if (fine.rank() < eliminated.rank()) eliminated = std::move(fine);
  }
  const DyadicElimination& elimination = eliminated.rows;
  const std::vector<Row>& expansion = eliminated.expansion;
  const int inexact = eliminated.inexact;
  param.nonExactConstraints = eliminated.nonExact;
  param.alignedPeriods = eliminated.aligned;
  auto tooDenselyCoupled = [&](const std::string& what) {
    return InputError("the sharp edges couple the parameterization's unknowns too densely (" + std::to_string(isolineRows.size()) +
                      " feature edges kept as isolines; " + what + "): mark fewer edges sharp (a larger sharp angle)");
  };
  if (expansion.empty() && inexact < 0 && nVars > 0)
    throw tooDenselyCoupled(std::to_string(elimination.pivots()) + " unknowns eliminated into over " +
                            std::to_string(termBudget) + " terms");
  if (inexact >= 0) {
    const int vertex = inexact < 2 * nV ? inexact / 2 : mesh.to_vertex_handle(arcs[(inexact - 2 * nV) / 2].forward[0]).idx();
    throw InputError("the sharp edges constrain the parameterization more than it can keep exactly (" +
                     std::to_string(isolineRows.size()) + " feature edges kept as isolines; near vertex " + std::to_string(vertex) +
                     ", where feature curves and singularities meet): mark fewer edges sharp (a larger sharp angle)");
  }
  param.exactGridDenominator = int(elimination.scale());
  std::vector<int> freeIndex(static_cast<size_t>(nVars), -1);
  int nFree = 0;
  for (int var = 0; var < nVars; ++var)
    if (!elimination.isPivot(var)) freeIndex[var] = nFree++;
  context.checkCancelled();

  steps.end("constraints");
  // 5. Corner components (2 per halfedge) as combinations of the free unknowns (coefficients in
  // units of 1/elimination.scale()), and for every free unknown the faces whose corners depend on it.
  const int nRows = 2 * int(mesh.n_halfedges());
  const int nF = int(mesh.n_faces());
  std::vector<Row> cornerFree(static_cast<size_t>(nRows));
  std::vector<int> columnFaceCount(static_cast<size_t>(nFree) + 1, 0);
  for (auto h : mesh.halfedges()) {
    if (mesh.is_boundary(h)) continue;
    for (int c = 0; c < 2; ++c) {
      Row row;
      for (const auto& [var, coef] : componentRow(corner[h.idx()], c, nV))
        for (const auto& [free, d] : expansion[var]) row.emplace_back(freeIndex[free], coef * d);
      normalize(row);
      for (const auto& term : row) ++columnFaceCount[term.first + 1];
      cornerFree[2 * h.idx() + c] = std::move(row);
    }
  }
  std::partial_sum(columnFaceCount.begin(), columnFaceCount.end(), columnFaceCount.begin());
  std::vector<int> columnFaces(static_cast<size_t>(columnFaceCount.back()));
  {
    std::vector<int> fill(columnFaceCount.begin(), columnFaceCount.end() - 1);
    for (auto h : mesh.halfedges())
      if (!mesh.is_boundary(h))
        for (int c = 0; c < 2; ++c)
          for (const auto& term : cornerFree[2 * h.idx() + c]) columnFaces[fill[term.first]++] = mesh.face_handle(h).idx();
  }
  const double invScale = 1.0 / double(elimination.scale());
  // The energy's Hessian has, per face and component, (terms of its three corners)^2 entries: where
  // the eliminated unknowns depend on hundreds of free ones (Wheel with its 30 degree edges split:
  // 2.3e9, 36 GB), the assembly would exhaust memory; it is refused while it is cheap to count.
  double hessianTerms = 0;
  size_t longestCorner = 0;
  for (auto f : mesh.faces())
    for (int c = 0; c < 2; ++c) {
      size_t n = 0;
      for (auto h : mesh.fh_range(f)) {
        n += cornerFree[2 * h.idx() + c].size();
        longestCorner = std::max(longestCorner, cornerFree[2 * h.idx() + c].size());
      }
      hessianTerms += double(n) * double(n);
    }
  if (hessianTerms > kHessianTermBudget)
    throw tooDenselyCoupled("a corner depends on up to " + std::to_string(longestCorner) + " unknowns; the energy would need " +
                            std::to_string(int64_t(hessianTerms)) + " terms");
  context.checkCancelled();

  steps.end("corner_rows");
  // 6. Poisson energy sum_f w_f |grad uv - field / h|^2: one global solve; then, while triangles next
  // to singularities are flipped, MIQ-style stiffening re-solves of small regions around the flips
  // (the rest held fixed), so the one sparse factorization is paid once.
  std::vector<FaceGradient> gradients(mesh.n_faces());
  std::vector<std::array<Vec3, 2>> targets(mesh.n_faces());
  // A given map's gradients turned into the combed chart: (u, v) -> the quarter turn r that takes
  // grad u's direction to the combed arm.
  for (auto f : mesh.faces()) {
    gradients[f.idx()] = faceGradient(mesh, frames, f);
    if (given) {
      const auto& [gu, gv] = options.givenGradients[f.idx()];
      const int r = givenTurn[f.idx()];
      const double c = r == 0 ? 1 : (r == 2 ? -1 : 0), s = r == 1 ? 1 : (r == 3 ? -1 : 0);
      targets[f.idx()] = {gu * c + gv * s, gu * (-s) + gv * c};
      continue;
    }
    const Vec3 xi = frames.vector(f.idx(), param.combed[f.idx()]);
    targets[f.idx()] = {xi / param.h, cross(frames.normal[f.idx()], xi) / param.h};
  }
  std::vector<double> stiffness(mesh.n_faces(), 1.0);
  std::vector<char> nearSingular(mesh.n_faces(), 0);
  for (auto v : mesh.vertices()) {
    if (!special(v)) continue;
    for (auto w : mesh.vv_range(v))
      for (auto f : mesh.vf_range(w)) nearSingular[f.idx()] = 1;
  }
  // Face f's energy at `weight` (its stiffness times its area) as contributions over the free
  // unknowns: quadRow(a, scale, row) adds scale x row to the Hessian's row a (each corner row of a is
  // visited with each of the face's), lin(a, value) to the right-hand side.
  auto faceEnergy = [&](int f, double weight, auto&& quadRow, auto&& lin) {
    const FaceGradient& fg = gradients[f];
    for (int c = 0; c < 2; ++c) {
      const Row* rows[3];
      for (int k = 0; k < 3; ++k) rows[k] = &cornerFree[2 * fg.corner[k].idx() + c];
      for (int j = 0; j < 3; ++j) {
        for (int k = 0; k < 3; ++k) {
          const double kjk = weight * dot(fg.g[j], fg.g[k]) * invScale * invScale;
          for (const auto& [a, ca] : *rows[j]) quadRow(a, kjk * double(ca), *rows[k]);
        }
        const double bj = weight * dot(fg.g[j], targets[f][c]) * invScale;
        for (const auto& [a, ca] : *rows[j]) lin(a, bj * double(ca));
      }
    }
  };
  // The same energy by the gradient's components along the face's two axes e_d: weight x sum over
  // the unknown components c and the axes of (q_cd . z - t_cd)^2, with q_cd = sum_j (g_j . e_d) r_jc
  // (the corners' rows of c merged) and t_cd = target_c . e_d. Its Hessian's row a is
  // weight x sum_d q_cd[a] q_cd: where a face's corners share their terms (along the cut arcs of a CAD
  // part: 80 each), a third of faceEnergy's products.
  struct AxisTerm {
    int column;
    double q[2];  // along e1, e2
  };
  std::array<std::vector<AxisTerm>, 2> axisRows;  // per unknown component, ascending columns
  std::array<std::array<double, 2>, 2> axisTargets;
  auto setAxisRows = [&](int f) {
    const FaceGradient& fg = gradients[f];
    double g[3][2];
    for (int j = 0; j < 3; ++j)
      for (int d = 0; d < 2; ++d) g[j][d] = dot(fg.g[j], d == 0 ? frames.e1[f] : frames.e2[f]) * invScale;
    for (int c = 0; c < 2; ++c) {
      std::vector<AxisTerm>& terms = axisRows[c];
      terms.clear();
      for (int j = 0; j < 3; ++j)
        for (const auto& [a, ca] : cornerFree[2 * fg.corner[j].idx() + c])
          terms.push_back({a, {g[j][0] * double(ca), g[j][1] * double(ca)}});
      std::sort(terms.begin(), terms.end(), [](const AxisTerm& x, const AxisTerm& y) { return x.column < y.column; });
      size_t merged = 0;
      for (size_t i = 0; i < terms.size(); ++i) {
        if (merged > 0 && terms[merged - 1].column == terms[i].column) {
          terms[merged - 1].q[0] += terms[i].q[0];
          terms[merged - 1].q[1] += terms[i].q[1];
        } else {
          terms[merged++] = terms[i];
        }
      }
      terms.resize(merged);
      for (int d = 0; d < 2; ++d) axisTargets[c][d] = dot(targets[f][c], d == 0 ? frames.e1[f] : frames.e2[f]);
    }
  };
  // Fan targets: where stiffening leaves flips next to a singularity, its 1-ring is pulled towards a
  // fan (corner - singularity corner = a target vector in that face's chart) with the cone's exact
  // uv angle split in proportion to the 3D angles, so that every 1-ring triangle has a positive
  // angle. Kept only if it leaves fewer flips.
  struct FanTarget {
    HalfedgeHandle ring, centre;  // corners of the ring vertex and of the singularity, same face
    double d[2];
    double weight;
  };
  std::vector<FanTarget> fanTargets;
  std::vector<char> hasFan(mesh.n_vertices(), 0);
  const double fanWeight = 100.0;  // against the Poisson terms, which are O(1) per face: nearly hard
  auto fanEnergy = [&](const FanTarget& t, auto&& quad, auto&& lin) {
    for (int c = 0; c < 2; ++c) {
      Row r = cornerFree[2 * t.ring.idx() + c];
      for (const auto& [b, cb] : cornerFree[2 * t.centre.idx() + c]) r.emplace_back(b, -cb);
      normalize(r);
      for (const auto& [a, ca] : r) {
        for (const auto& [b, cb] : r) quad(a, b, t.weight * double(ca) * double(cb) * invScale * invScale);
        lin(a, t.weight * t.d[c] * double(ca) * invScale);
      }
    }
  };
  std::vector<int> quarterTurns(mesh.n_halfedges(), 0);  // rotation of each halfedge's chart change
  for (const Arc& arc : arcs)
    for (auto h : arc.forward) {
      quarterTurns[h.idx()] = arc.rotation;
      quarterTurns[mesh.opposite_halfedge_handle(h).idx()] = (4 - arc.rotation) % 4;
    }
  // The corners (halfedges into the singularity, CCW) of an interior singularity's 1-ring that may
  // get a fan; none when the ring has feature edges (their isolines fix it already) or a vertex with
  // a fan of its own (the two would prescribe the shared triangles differently).
  auto fanCorners = [&](VertexHandle centre) {
    std::vector<HalfedgeHandle> corners;
    if (hasFan[centre.idx()] || mesh.is_boundary(centre)) return corners;
    for (auto e : mesh.ve_range(centre))
      if (features.isFeatureEdge[e.idx()]) return corners;
    for (auto v : mesh.vv_range(centre))
      if (hasFan[v.idx()]) return corners;
    HalfedgeHandle h = mesh.opposite_halfedge_handle(mesh.halfedge_handle(centre));
    do {
      corners.push_back(h);
      h = mesh.prev_halfedge_handle(mesh.opposite_halfedge_handle(h));
    } while (h != corners.front() && corners.size() < 1000);
    return corners;
  };
  // The cone's uv angle split in proportion to the weights, each share capped below a half turn (a
  // needle's 170-degree corner at a valence-5 cone would get 212 degrees: a flipped fan); what the
  // capped corners give up goes to the others in the same proportion.
  auto spreadCone = [](const std::vector<double>& weights, double cone) {
    const double cap = 0.9 * M_PI;
    std::vector<double> angle(weights.size());
    std::vector<char> capped(weights.size(), 0);
    for (size_t pass = 0; pass <= weights.size(); ++pass) {
      double freeWeight = 0.0, left = cone;
      for (size_t k = 0; k < weights.size(); ++k) {
        if (capped[k]) left -= cap;
        else freeWeight += weights[k];
      }
      bool newlyCapped = false;
      for (size_t k = 0; k < weights.size(); ++k) {
        angle[k] = capped[k] ? cap : weights[k] * left / std::max(freeWeight, 1e-300);
        if (!capped[k] && angle[k] > cap) capped[k] = newlyCapped = true;
      }
      if (!newlyCapped) break;
    }
    for (size_t k = 0; k < weights.size(); ++k) angle[k] = std::min(angle[k], cap);
    return angle;
  };
  // Fan targets: the first ring edge at angle phi in the first face's chart, then per face k the uv
  // angle angle[k] and the lengths of its two ring edges, carried through the charts' quarter turns.
  auto pushFan = [&](VertexHandle centre, const std::vector<HalfedgeHandle>& corners, double phi,
                     const std::vector<double>& angle, const std::vector<double>& rightLength,
                     const std::vector<double>& leftLength, double weight) {
    hasFan[centre.idx()] = 1;
    ++param.fanRegularizedSingularities;
    int rotation = 0;  // quarter turns from the first face's chart to the current one
    for (size_t k = 0; k < corners.size(); ++k) {
      const HalfedgeHandle c = corners[k];
      const HalfedgeHandle right = mesh.next_halfedge_handle(c), left = mesh.prev_halfedge_handle(c);
      const double base = phi + rotation * M_PI / 2;
      const double lr = rightLength[k], ll = leftLength[k];
      fanTargets.push_back({right, c, {lr * std::cos(base), lr * std::sin(base)}, weight});
      fanTargets.push_back({left, c, {ll * std::cos(base + angle[k]), ll * std::sin(base + angle[k])}, weight});
      phi += angle[k];
      rotation = (rotation + quarterTurns[c.idx()]) % 4;
    }
  };
  // The field-aligned local map: 3D corner angles spread over the cone, 3D lengths, the first edge
  // at its angle to the combed field's u axis.
  auto addFan = [&](VertexHandle centre, double weight) {
    const std::vector<HalfedgeHandle> corners = fanCorners(centre);
    if (corners.empty()) return;
    std::vector<double> angle3d(corners.size()), rightLength(corners.size()), leftLength(corners.size());
    for (size_t k = 0; k < corners.size(); ++k) {
      angle3d[k] = cornerAngle(mesh, corners[k]);
      rightLength[k] = mesh.calc_edge_length(mesh.edge_handle(mesh.next_halfedge_handle(corners[k]))) / param.h;
      leftLength[k] = mesh.calc_edge_length(mesh.edge_handle(corners[k])) / param.h;
    }
    const double cone = (4 - field.index4[centre.idx()]) * M_PI / 2;
    const int f0 = mesh.face_handle(corners[0]).idx();
    const Vec3 e0 = mesh.point(mesh.to_vertex_handle(mesh.next_halfedge_handle(corners[0]))) - mesh.point(centre);
    const double phi = std::arg(frames.coordinate(f0, e0)) - std::arg(param.combed[f0]);
    pushFan(centre, corners, phi, spreadCone(angle3d, cone), rightLength, leftLength, weight);
  };

  // A singularity's fan given up; and the fans as they are, to be put back when a pass is not kept.
  auto dropFan = [&](int centre) {
    fanTargets.erase(std::remove_if(fanTargets.begin(), fanTargets.end(),
                                    [&](const FanTarget& t) { return mesh.to_vertex_handle(t.centre).idx() == centre; }),
                     fanTargets.end());
    if (hasFan[centre]) --param.fanRegularizedSingularities;
    hasFan[centre] = 0;
  };
  struct FanState {
    std::vector<FanTarget> targets;
    std::vector<char> hasFan;
    size_t count;
  };
  auto saveFans = [&]() { return FanState{fanTargets, hasFan, param.fanRegularizedSingularities}; };
  auto restoreFans = [&](const FanState& state) {
    fanTargets = state.targets;
    hasFan = state.hasFan;
    param.fanRegularizedSingularities = state.count;
  };

  steps.end("setup");
  // Global solve. CHOLMOD's supernodal Cholesky (BLAS-3 kernels: 3x faster than Eigen's simplicial
  // LDLT here) of the lower triangle, assembled directly over the free unknowns.
  Eigen::VectorXd z;
  Eigen::SparseMatrix<double> poissonLower;  // the energy's Hessian (lower triangle) at stiffness 1
  Eigen::VectorXd poissonLinear;
  {
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(size_t(nF) * 24);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(nFree);
    auto quadRow = [&](int a, double scale, const Row& row) {
      for (const auto& [b, cb] : row)
        if (a >= b) triplets.emplace_back(a, b, scale * double(cb));
    };
    auto lin = [&](int a, double value) { rhs[a] += value; };
    for (int f = 0; f < nF; ++f) faceEnergy(f, stiffness[f] * frames.area[f], quadRow, lin);
    Eigen::SparseMatrix<double>& H = poissonLower;
    H.resize(nFree, nFree);
    H.setFromTriplets(triplets.begin(), triplets.end());
    param.globalHessianEntries = triplets.size();
    std::vector<Eigen::Triplet<double>>().swap(triplets);  // its memory back before the factorization
    Eigen::VectorXd diagonal(nFree);
    double meanDiagonal = 0, largestDiagonal = 0;
    for (int i = 0; i < nFree; ++i) {
      meanDiagonal += diagonal[i] = H.coeff(i, i);
      largestDiagonal = std::max(largestDiagonal, std::abs(diagonal[i]));
    }
    // An unknown that no face's energy depends on (the creases fix every corner: an icosahedron with
    // all its edges sharp, its two free unknowns' Hessian -3e-16) is zero but for rounding, which can
    // be negative, and the factorization failed. The Hessian is a cotan Laplacian, of order 1 per
    // unknown (UV in units of h): such an unknown gets 1, which keeps it where its right-hand side
    // (rounding too) puts it, near 0; it moves no corner's energy.
    for (int i = 0; i < nFree; ++i)
      if (std::abs(diagonal[i]) <= 1e-9 * std::max(1.0, largestDiagonal)) {
        meanDiagonal += 1.0 - diagonal[i];
        H.coeffRef(i, i) = 1.0;
      }
    meanDiagonal = nFree ? meanDiagonal / nFree : 1.0;
    for (int i = 0; i < nFree; ++i) H.coeffRef(i, i) += 1e-10 * meanDiagonal;
    steps.end("global_hessian");
    if (nFree > 0) {  // (none: the rows fix every unknown, e.g. an icosahedron's creases; all corners at 0)
      CholmodLLT<double> solver;
      if (!solver.compute(H, nullptr)) throw SolverError("parameterization: factorization failed");
      steps.end("global_factorization");
      z = solver.solve(rhs);
      if (!z.allFinite()) throw SolverError("parameterization: the solve produced non-finite values");
    } else {
      z = Eigen::VectorXd::Zero(0);
    }
    for (int i = 0; i < nFree; ++i) H.coeffRef(i, i) = diagonal[i];  // the energy itself, for the local solves
    poissonLinear = std::move(rhs);
  }
  context.checkCancelled();

  steps.end("global_solve");
  // The flip repairs below get a work budget, counted in the Hessian entries their local solves read
  // and the terms that bring those rows up to the faces' stiffness (a solve's cost follows them: 3e7
  // to 7e7 a second here): 40 per entry of the global Hessian, at least 1.5e9 (20 to 50 s here; with
  // the defaults the shared meshes need at most 1.2e8, Wheel; Sharp sphere at 30 degrees 3e8 per
  // parameterization, Wheel at 60 degrees 5e8). On a CAD mesh with thousands of sharp edges every
  // region reaches along cut arcs over most of the mesh (when each solve assembled its faces anew,
  // Wheel at 60 degrees took a minute); past the budget no more local solves start, and the best map
  // so far is kept. Work, not time, so that the same mesh gives the same map on any machine and under
  // any load. (The winding repair gets a quarter of the budget more: a ring off its cone costs the
  // layout its quads.)
  const size_t localWorkBudget = std::max<size_t>(size_t(1.5e9), 40 * param.globalHessianEntries);
  size_t localWorkLimit = localWorkBudget;
  // Flips (float) and MIQ-style distortion of one face under z.
  auto cornerValue = [&](HalfedgeHandle h, int c) {
    double value = 0.0;
    for (const auto& [col, coef] : cornerFree[2 * h.idx() + c]) value += double(coef) * z[col];
    return value * invScale;
  };
  // A fan as close to the current map as positivity allows: its uv angles and lengths, with the
  // folded or too narrow angles widened to a floor and the others narrowed in proportion (the 3D
  // fan imposes a shape of its own, which the rings beyond must then absorb). Falls back to the 3D
  // fan when the current angles do not add up to the cone (a triangle folded by more than a half turn).
  auto addFanFromSolution = [&](VertexHandle centre, double weight) {
    const std::vector<HalfedgeHandle> corners = fanCorners(centre);
    if (corners.empty()) return;
    const size_t n = corners.size();
    const double cone = (4 - field.index4[centre.idx()]) * M_PI / 2;
    std::vector<double> angle(n), rightLength(n), leftLength(n);
    double phi = 0.0, total = 0.0;
    for (size_t k = 0; k < n; ++k) {
      const HalfedgeHandle c = corners[k], right = mesh.next_halfedge_handle(c), left = mesh.prev_halfedge_handle(c);
      const double rx = cornerValue(right, 0) - cornerValue(c, 0), ry = cornerValue(right, 1) - cornerValue(c, 1);
      const double lx = cornerValue(left, 0) - cornerValue(c, 0), ly = cornerValue(left, 1) - cornerValue(c, 1);
      if (k == 0) phi = std::atan2(ry, rx);
      angle[k] = std::remainder(std::atan2(ly, lx) - std::atan2(ry, rx), 2 * M_PI);
      total += angle[k];
      const double minRight = 0.3 * mesh.calc_edge_length(mesh.edge_handle(right)) / param.h;
      const double minLeft = 0.3 * mesh.calc_edge_length(mesh.edge_handle(c)) / param.h;
      rightLength[k] = std::max(std::hypot(rx, ry), minRight);
      leftLength[k] = std::max(std::hypot(lx, ly), minLeft);
    }
    if (std::abs(total - cone) > 1e-6) {
      addFan(centre, weight);
      return;
    }
    const double floor = 0.2 * cone / double(n);
    for (double& a : angle) a = std::max(a, floor);
    pushFan(centre, corners, phi, spreadCone(angle, cone), rightLength, leftLength, weight);
  };
  std::vector<char> flipped(mesh.n_faces(), 0);
  std::vector<double> distortion(mesh.n_faces(), 0.0);
  auto measureFace = [&](int f) {
    const FaceGradient& fg = gradients[f];
    Vec3 grad[2] = {Vec3(0, 0, 0), Vec3(0, 0, 0)};
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 2; ++c) grad[c] += fg.g[k] * cornerValue(fg.corner[k], c);
    // Jacobian in the face's own frame: rows are the gradients of u and v.
    const double a = dot(grad[0], frames.e1[f]), bb = dot(grad[0], frames.e2[f]);
    const double cc = dot(grad[1], frames.e1[f]), d = dot(grad[1], frames.e2[f]);
    const double det = a * d - bb * cc;
    const double frob = a * a + bb * bb + cc * cc + d * d;
    const double disc = std::sqrt(std::max(0.0, frob * frob - 4 * det * det));
    const double s1 = std::sqrt(std::max(0.0, (frob + disc) / 2)), s2 = std::sqrt(std::max(0.0, (frob - disc) / 2));
    const double sign = det > 0 ? 1.0 : -1.0;
    distortion[f] = std::abs(sign * s1 * param.h - 1) + std::abs(sign * s2 * param.h - 1);
    flipped[f] = det <= 0 ? (nearSingular[f] ? 2 : 1) : 0;
  };
  // Flips near singularities count first (the paper needs positive orientation there), others next.
  auto flipScore = [](char flag) { return flag == 2 ? size_t(1) << 32 : size_t(flag); };
  size_t flipCount = 0;  // sum of flipScore
  auto measureAllFaces = [&]() {
    flipCount = 0;
    for (int f = 0; f < nF; ++f) {
      measureFace(f);
      flipCount += flipScore(flipped[f]);
    }
  };
  measureAllFaces();

  // Local rounds: the free unknowns of the region within `rings` rings of the flipped faces (its
  // vertices and the cut arcs through it) are re-solved, every face depending on them enters and the
  // rest stays; the region grows when a round does not help. When the rounds run out or stall, the
  // 1-rings of the singularities next to flips get fan targets, then a few more rounds. The round
  // with the fewest flips is kept.
  std::vector<int> localIndex(static_cast<size_t>(nFree), -1);
  std::vector<int> ringOf(mesh.n_vertices(), -1);
  std::vector<char> inRegion(mesh.n_faces(), 0);
  // The vertices of the flipped faces, sorted, each once.
  auto flippedFaceVertices = [&]() {
    std::vector<int> vertices;
    for (int f = 0; f < nF; ++f)
      if (flipped[f])
        for (auto v : mesh.fv_range(FaceHandle(f))) vertices.push_back(v.idx());
    std::sort(vertices.begin(), vertices.end());
    vertices.erase(std::unique(vertices.begin(), vertices.end()), vertices.end());
    return vertices;
  };
  // Positivity rows: a face's uv area, linearized at the current map, at least a tenth of its 3D area
  // (in units): coef . z >= bound, scaled to length units like the Poisson terms. Only active rows
  // enter the local solves, as a stiff penalty on the bound; a proximal term keeps the step where the
  // linearization holds.
  struct PositivityRow {
    std::vector<std::pair<int, double>> coef;  // over the free unknowns
    double bound;
    bool active;
  };
  std::vector<PositivityRow> positivityRows;
  const double positivityWeight = 1e7;  // against O(1)-O(100) Poisson terms per face: hard in practice
  double proximalWeight = 0.0;
  auto positivityRow = [&](int f) {
    const FaceGradient& fg = gradients[f];
    double p[3][2];
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 2; ++c) p[k][c] = cornerValue(fg.corner[k], c);
    const double a[2] = {p[1][0] - p[0][0], p[1][1] - p[0][1]}, b[2] = {p[2][0] - p[0][0], p[2][1] - p[0][1]};
    const double det = a[0] * b[1] - a[1] * b[0];
    const double expected = 2 * frames.area[f] / (param.h * param.h);
    const double scale = 1.0 / std::sqrt(expected);
    // d det = da_x b_y - da_y b_x + a_x db_y - a_y db_x, with da = dp1 - dp0, db = dp2 - dp0.
    const double partial[3][2] = {{a[1] - b[1], b[0] - a[0]}, {b[1], -b[0]}, {-a[1], a[0]}};
    std::map<int, double> coef;
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 2; ++c)
        for (const auto& [col, cc] : cornerFree[2 * fg.corner[k].idx() + c])
          coef[col] += partial[k][c] * double(cc) * invScale * scale;
    double atZ = 0.0;
    for (const auto& [col, value] : coef) atZ += value * z[col];
    return PositivityRow{{coef.begin(), coef.end()}, (0.1 * expected - det) * scale + atZ, false};
  };
  auto positivityEnergy = [&](const PositivityRow& row, auto&& quad, auto&& lin) {
    if (!row.active) return;
    for (const auto& [a, ca] : row.coef) {
      for (const auto& [b, cb] : row.coef) quad(a, b, positivityWeight * ca * cb);
      lin(a, positivityWeight * row.bound * ca);
    }
  };
  // A local region: the vertices within `rings` rings of the seeds; its unknowns are their free
  // positions and the free translations of the cut arcs through them (singularities move with
  // those: their positions are functions of them); its faces are every face those unknowns move.
  struct Region {
    std::vector<int> columns, faces;
  };
  auto regionOf = [&](std::vector<int> regionVertices, int rings) {
    for (int v : regionVertices) ringOf[v] = 0;
    for (size_t k = 0; k < regionVertices.size(); ++k) {
      const int v = regionVertices[k];
      if (ringOf[v] >= rings) continue;
      for (auto w : mesh.vv_range(VertexHandle(v)))
        if (ringOf[w.idx()] < 0) {
          ringOf[w.idx()] = ringOf[v] + 1;
          regionVertices.push_back(w.idx());
        }
    }
    Region region;
    auto addColumn = [&](int var) {
      const int col = freeIndex[var];
      if (col < 0 || localIndex[col] >= 0) return;
      localIndex[col] = int(region.columns.size());
      region.columns.push_back(col);
      for (int i = columnFaceCount[col]; i < columnFaceCount[col + 1]; ++i)
        if (!inRegion[columnFaces[i]]) {
          inRegion[columnFaces[i]] = 1;
          region.faces.push_back(columnFaces[i]);
        }
    };
    for (int v : regionVertices) {
      ringOf[v] = -1;
      for (int c = 0; c < 2; ++c) addColumn(2 * v + c);
      for (auto e : mesh.ve_range(VertexHandle(v)))
        if (arcOfEdge[e.idx()] >= 0)
          for (int c = 0; c < 2; ++c) addColumn(2 * nV + 2 * arcOfEdge[e.idx()] + c);
    }
    for (int col : region.columns) localIndex[col] = -1;
    for (int f : region.faces) inRegion[f] = 0;
    return region;
  };
  // The energy the local solves read, made at the first of them.
  std::optional<KeptEnergy> kept;
  // The kept energy's rows of `columns`, each first brought up to the current stiffness: every face
  // stale in any of them adds its change there, by its axis rows. (Where corners depend on one unknown
  // each, as on most of an organic mesh, that costs more than assembling the faces: Fertility at 112k
  // triangles, local solves 0.27 s against 0.19 s.)
  struct StaleRow {
    int face, column, entry;
  };
  std::vector<StaleRow> staleRows;
  auto keptRows = [&](const std::vector<int>& columns) -> const KeptEnergy& {
    if (!kept) {
      kept.emplace(poissonLower, std::move(poissonLinear), columnFaceCount, columnFaces, nF);
      poissonLower = Eigen::SparseMatrix<double>();
    }
    staleRows.clear();
    for (int a : columns) kept->forStaleFaces(a, stiffness, [&](int f, int entry) { staleRows.push_back({f, a, entry}); });
    std::stable_sort(staleRows.begin(), staleRows.end(), [](const StaleRow& x, const StaleRow& y) { return x.face < y.face; });
    for (size_t i = 0; i < staleRows.size(); ++i) {
      const int f = staleRows[i].face;
      if (i == 0 || staleRows[i - 1].face != f) setAxisRows(f);
      double& applied = kept->appliedStiffness(staleRows[i].entry);
      const double weight = (stiffness[f] - applied) * frames.area[f];
      applied = stiffness[f];
      const int a = staleRows[i].column;
      for (int c = 0; c < 2; ++c) {
        const std::vector<AxisTerm>& terms = axisRows[c];
        const auto at = std::lower_bound(terms.begin(), terms.end(), a, [](const AxisTerm& t, int col) { return t.column < col; });
        if (at == terms.end() || at->column != a) continue;
        const double scale[2] = {weight * at->q[0], weight * at->q[1]};
        kept->addRow(a, terms, [&](const AxisTerm& t) { return scale[0] * t.q[0] + scale[1] * t.q[1]; });
        kept->linear[a] += scale[0] * axisTargets[c][0] + scale[1] * axisTargets[c][1];
        param.localHessianEntries += terms.size();
      }
    }
    return *kept;
  };
  // One local solve over a region, the rest held at z; stiffened by its distortion first when asked.
  size_t lastLocalTriplets = 0;
  auto solveOn = [&](const Region& region, bool stiffen) {
    if (param.localHessianEntries > localWorkLimit) {
      param.localRoundsOutOfBudget = true;
      return false;  // as a region the solver cannot take: everything stays as it was
    }
    const std::vector<int>& localColumns = region.columns;
    const std::vector<int>& regionFaces = region.faces;
    for (size_t i = 0; i < localColumns.size(); ++i) localIndex[localColumns[i]] = int(i);
    // Stiffen the region by its distortion (smoothed over face neighbours).
    if (stiffen) {
      ++param.stiffeningRounds;
      std::vector<double> added(regionFaces.size());
      for (size_t i = 0; i < regionFaces.size(); ++i) {
        const int f = regionFaces[i];
        double sum = distortion[f];
        int count = 1;
        for (auto g : mesh.ff_range(FaceHandle(f))) {
          sum += distortion[g.idx()];
          ++count;
        }
        added[i] = std::min(sum / count, 5.0);
      }
      for (size_t i = 0; i < regionFaces.size(); ++i) stiffness[regionFaces[i]] += added[i];
    }
    // Local system over the region's columns, the others held at z: the energy's rows of those
    // columns (the faces they move are all in them), and the fans', positivity rows' and proximal terms.
    const int n = int(localColumns.size());
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(lastLocalTriplets);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
    size_t entries = 0;  // this solve's work
    auto quad = [&](int a, int b, double value) {
      const int la = localIndex[a];
      if (la < 0) return;
      ++entries;
      const int lb = localIndex[b];
      if (lb < 0) rhs[la] -= value * z[b];
      else if (la >= lb) triplets.emplace_back(la, lb, value);  // the lower triangle: all the LDLT reads
    };
    auto lin = [&](int a, double value) {
      if (localIndex[a] >= 0) rhs[localIndex[a]] += value;
    };
    const KeptEnergy& energy = keptRows(localColumns);
    for (int a : localColumns) {
      lin(a, energy.linear[a]);
      for (Eigen::SparseMatrix<double>::InnerIterator it(energy.hessian, a); it; ++it) quad(a, int(it.index()), it.value());
    }
    ++param.localSolves;
    if (options.checkLocalSystems) {
      std::vector<Eigen::Triplet<double>> read;
      read.swap(triplets);
      const Eigen::VectorXd readRhs = rhs;
      const size_t readEntries = entries;
      rhs.setZero();
      for (int f : regionFaces)
        faceEnergy(
            f, stiffness[f] * frames.area[f],
            [&](int a, double scale, const Row& row) {
              if (localIndex[a] >= 0)
                for (const auto& [b, cb] : row) quad(a, b, scale * double(cb));
            },
            lin);
      Eigen::SparseMatrix<double> fresh(n, n), fromKept(n, n);
      fresh.setFromTriplets(triplets.begin(), triplets.end());
      fromKept.setFromTriplets(read.begin(), read.end());
      const Eigen::SparseMatrix<double> change = fromKept - fresh;
      auto largest = [](const auto& values) { return values.size() ? values.cwiseAbs().maxCoeff() : 0.0; };
      const double scale = std::max({largest(fresh.coeffs()), largest(rhs), 1e-300});
      const double difference = std::max(largest(change.coeffs()), largest(readRhs - rhs));
      param.localSystemMismatch = std::max(param.localSystemMismatch, difference / scale);
      triplets.swap(read);
      rhs = readRhs;
      entries = readEntries;
    }
    for (const FanTarget& t : fanTargets) fanEnergy(t, quad, lin);
    for (const PositivityRow& row : positivityRows) positivityEnergy(row, quad, lin);
    if (proximalWeight > 0)
      for (int col : localColumns) {
        quad(col, col, proximalWeight);
        lin(col, proximalWeight * z[col]);
      }
    Eigen::SparseMatrix<double> H(n, n);
    H.setFromTriplets(triplets.begin(), triplets.end());
    lastLocalTriplets = triplets.size();  // the next region is much like this one
    param.localHessianEntries += entries;
    for (int i = 0; i < n; ++i) H.coeffRef(i, i) += 1e-10;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> local(H);
    Eigen::VectorXd zLocal;
    if (local.info() == Eigen::Success) zLocal = local.solve(rhs);
    // A region the solver cannot take (e.g. stiff fans against a needle triangle) is left as it was.
    const bool solved = local.info() == Eigen::Success && zLocal.allFinite();
    if (solved)
      for (int i = 0; i < n; ++i) z[localColumns[i]] = zLocal[i];
    for (int col : localColumns) localIndex[col] = -1;
    for (int f : regionFaces) {
      flipCount -= flipScore(flipped[f]);
      measureFace(f);
      flipCount += flipScore(flipped[f]);
    }
    return solved;
  };
  auto solveRegion = [&](std::vector<int> seeds, int rings, bool stiffen) {
    return solveOn(regionOf(std::move(seeds), rings), stiffen);
  };
  // A singularity's 1-ring can end up wrapping a full turn short of its cone, even with every triangle
  // positive (Fandisk at 45 degrees: valence-5 rings at 90 instead of 450 degrees, left so by the
  // rounds that unfolded them); no flip shows it and its ports come out wrong. Mended after the
  // repairs below.
  auto ringTurn = [&](VertexHandle v) {
    return ringAngleSum(mesh, v, [&](HalfedgeHandle c, HalfedgeHandle h) {
      return std::array<double, 2>{cornerValue(h, 0) - cornerValue(c, 0), cornerValue(h, 1) - cornerValue(c, 1)};
    });
  };
  auto ringFlipped = [&](VertexHandle v) {
    for (auto f : mesh.vf_range(v))
      if (flipped[f.idx()]) return true;
    return false;
  };
  auto windingDefectCentres = [&](bool withBranchPoints = false) {
    std::vector<int> centres;
    for (auto v : mesh.vertices())
      if ((singular[v.idx()] || (withBranchPoints && !ringFlipped(v))) && !mesh.is_boundary(v) &&
          std::abs(ringTurn(v) - (4 - field.index4[v.idx()]) * M_PI / 2) > M_PI)
        centres.push_back(v.idx());
    return centres;
  };
  // The flip repairs below, as one step: run once, and again after the winding repair.
  auto repairFlips = [&]() {
    Eigen::VectorXd bestZ = z;
    size_t bestFlipCount = flipCount;
    int maxRounds = 4 * std::max(0, options.stiffeningIterations);
    int rings = 3;
    int stalledRounds = 0;
    bool fansAdded = false;
    for (int round = 0; flipCount > 0 && !given; ++round) {
      bool fanRound = false;
      if (round >= maxRounds || stalledRounds >= 4) {
        if (fansAdded) break;
        fansAdded = true;
        for (int f = 0; f < nF; ++f)
          if (flipped[f] == 2)
            for (auto v : mesh.fv_range(FaceHandle(f))) {
              if (singular[v.idx()]) addFan(v, fanWeight);
              for (auto w : mesh.vv_range(v))
                if (singular[w.idx()]) addFan(w, fanWeight);
            }
        if (fanTargets.empty()) break;
        fanRound = true;  // then a few more stiffening rounds with the fans in place
        stalledRounds = 0;
        maxRounds = round + 4;
      }
      // Region: vertices within `rings` rings of the flipped faces (and of the fans' centres).
      std::vector<int> seeds = flippedFaceVertices();
      for (const FanTarget& t : fanTargets)
        for (auto v : {mesh.to_vertex_handle(t.ring), mesh.to_vertex_handle(t.centre)}) seeds.push_back(v.idx());
      std::sort(seeds.begin(), seeds.end());
      seeds.erase(std::unique(seeds.begin(), seeds.end()), seeds.end());
      if (!solveRegion(std::move(seeds), rings, !fanRound)) break;
      if (flipCount < bestFlipCount) {
        bestFlipCount = flipCount;
        bestZ = z;
        stalledRounds = 0;
      } else {
        rings += 2;  // a round that did not help: look further out next time
        ++stalledRounds;
      }
    }
    z = bestZ;  // the round with the fewest flips near singularities
    // Ring repair: a singularity whose 1-ring is still flipped gets a fan taken from the current map,
    // or else one from the 3D ring (replacing any it had; stiffer each pass), solved over the rings
    // around it, then what it pushed out of place stiffened back; kept when fewer 1-rings are flipped
    // and at most two more triangles elsewhere for each 1-ring flip removed.
    if (!given && flipCount > 0) {
      for (int f = 0; f < nF; ++f) measureFace(f);
      auto atSingularity = [&](int f, VertexHandle* where) {
        for (auto v : mesh.fv_range(FaceHandle(f)))
          if (special(v)) {
            if (where) *where = v;
            return true;
          }
        return false;
      };
      auto ringFlips = [&]() {
        size_t count = 0, all = 0;
        for (int f = 0; f < nF; ++f)
          if (flipped[f]) {
            ++all;
            count += atSingularity(f, nullptr);
          }
        return std::make_pair(count, all);
      };
      // One pass with fans from the current map or from the 3D ring, keeping or replacing the fans of
      // the ring's vertices; false (and everything as it was) when it does not help.
      auto repairPass = [&](int pass, bool fromSolution, bool dropRingFans) {
        const auto [before, allBefore] = ringFlips();
        const Eigen::VectorXd previous = z;
        const FanState previousFans = saveFans();
        const std::vector<double> previousStiffness = stiffness;
        const double weight = fanWeight * std::pow(10.0, pass + 1);
        std::vector<int> seeds;
        for (int f = 0; f < nF; ++f) {
          VertexHandle v;
          if (!flipped[f] || !atSingularity(f, &v)) continue;
          if (std::find(seeds.begin(), seeds.end(), v.idx()) != seeds.end()) continue;
          // Its fan is replaced; with dropRingFans also those of its ring's vertices (they block one here).
          std::vector<int> dropped{v.idx()};
          if (dropRingFans)
            for (auto w : mesh.vv_range(v)) dropped.push_back(w.idx());
          for (int w : dropped) dropFan(w);
          if (fromSolution) addFanFromSolution(v, weight);
          else addFan(v, weight);
          seeds.push_back(v.idx());
        }
        bool solved = solveRegion(seeds, 4 + 2 * pass, false);
        // What the fans pushed out of place, stiffened back (the fans stay).
        for (int settle = 0; solved && settle < 3; ++settle) {
          const auto [ring, all] = ringFlips();
          if (all == ring) break;  // nothing flipped outside the 1-rings
          solved = solveRegion(flippedFaceVertices(), 3, true);
        }
        const auto [after, allAfter] = ringFlips();
        // Positivity around singularities first: each 1-ring flip removed may cost up to two elsewhere.
        if (solved && after < before && allAfter - after <= allBefore - before + 2 * (before - after)) return true;
        z = previous;
        restoreFans(previousFans);
        stiffness = previousStiffness;
        for (int f = 0; f < nF; ++f) measureFace(f);
        return false;
      };
      for (int pass = 0; pass < 4 && ringFlips().first > 0; ++pass)
        if (!repairPass(pass, true, false) && !repairPass(pass, false, false) && !repairPass(pass, true, true) &&
            !repairPass(pass, false, true))
          break;
      // Positivity pass, for the 1-rings still flipped (fans are equality targets, which a ring of
      // needles or two singularities next to each other can make contradictory): the region around
      // these singularities (and the ones next to them) is solved with every face it moves held at a
      // positive area by positivity rows, linearized anew after each solve (sequential quadratic
      // programming), each row in or out by an active set. A step that leaves more faces folded is
      // taken back and its proximal term made stiffer (a trust region); one that helps relaxes it. Kept
      // when it leaves fewer 1-rings flipped, by the same rule as the repair passes.
      int solveBudget = 400;  // local solves over all passes (a badly folded map would take many more)
      auto positivityPass = [&](bool dropFans, bool anywhere = false) {
        const auto [before, allBefore] = ringFlips();
        const Eigen::VectorXd previous = z;
        std::vector<int> centres;
        for (int f = 0; f < nF; ++f)
          if (flipped[f])
            for (auto v : mesh.fv_range(FaceHandle(f)))
              if (anywhere || special(v)) centres.push_back(v.idx());
        for (size_t i = 0, n = centres.size(); i < n; ++i)  // their rings share triangles
          for (auto w : mesh.vv_range(VertexHandle(centres[i])))
            if (special(w)) centres.push_back(w.idx());
        std::sort(centres.begin(), centres.end());
        centres.erase(std::unique(centres.begin(), centres.end()), centres.end());
        // With dropFans their fans give way (pins that may be what holds a ring folded).
        const FanState previousFans = saveFans();
        if (dropFans)
          for (int v : centres) dropFan(v);
        // The region's faces are every face its unknowns move (along the whole of each cut arc through it).
        const Region region = regionOf(centres, 4);
        const std::vector<int>& faces = region.faces;
        auto foldedFaces = [&]() {
          size_t folded = 0;
          for (int f : faces) folded += flipped[f] != 0;
          return folded;
        };
        // Violated rows join, rows the solution would meet on its own leave; true when any changed.
        auto updateActiveSet = [&]() {
          bool changed = false;
          for (PositivityRow& row : positivityRows) {
            double value = 0.0;
            for (const auto& [a, c] : row.coef) value += c * z[a];
            const bool join = !row.active && value < row.bound;
            const bool leave = row.active && value > row.bound + 1e-9 * std::abs(row.bound);
            if (join || leave) {
              row.active = join;
              changed = true;
            }
          }
          return changed;
        };
        size_t bestFolded = foldedFaces();
        Eigen::VectorXd best = z;
        bool solved = true;
        proximalWeight = 16.0;
        for (int iteration = 0; solved && bestFolded > 0 && iteration < 20 && solveBudget > 0; ++iteration) {
          context.checkCancelled();
          positivityRows.clear();
          for (int f : faces) positivityRows.push_back(positivityRow(f));
          updateActiveSet();
          solved = solveOn(region, false);
          --solveBudget;
          for (int step = 0; solved && step < 30 && solveBudget > 0 && updateActiveSet(); ++step) {
            solved = solveOn(region, false);
            --solveBudget;
          }
          const size_t folded = foldedFaces();
          if (folded < bestFolded) {
            bestFolded = folded;
            best = z;
            proximalWeight = std::max(0.25, proximalWeight / 2);
          } else {
            z = best;
            for (int f : faces) measureFace(f);
            proximalWeight *= 4;
          }
        }
        positivityRows.clear();
        proximalWeight = 0.0;
        z = best;
        for (int f : faces) measureFace(f);
        const auto [after, allAfter] = ringFlips();
        if (anywhere ? (after <= before && allAfter < allBefore)
                     : (after < before && allAfter - after <= allBefore - before + 2 * (before - after))) {
          ++param.positivityPasses;
          return true;
        }
        z = previous;
        restoreFans(previousFans);
        for (int f : faces) measureFace(f);
        return false;
      };
      for (int pass = 0; pass < 3 && solveBudget > 0 && ringFlips().first > 0; ++pass)
        if (!positivityPass(false) && !positivityPass(true)) break;
      // With unfoldAnywhere (runLayout's remedy for a layout that is not valid), then the flips left
      // anywhere (beside a singularity, not in its 1-ring, where the rounds and the repairs above
      // stop): the same pass round every vertex of a flipped triangle, kept when it leaves fewer
      // flipped triangles and no more flipped 1-rings. Fandisk 7k at 45 degrees in 14 other vertex
      // orders: 30-57 flipped triangles beside its valence-5 singularities in 4 of them, 5- and
      // 8-corner patches; Part in another order: 4, a strip whose two sides cross. A ring it leaves a
      // turn short of its cone is the winding repair's, below: refusing such passes left 8 of those 14
      // layouts not valid instead of 2.
      for (int pass = 0; options.unfoldAnywhere && pass < 3 && solveBudget > 0 && ringFlips().second > 0; ++pass)
        if (!positivityPass(false, true)) break;
    }
  };
  repairFlips();
  // Winding repair: each singularity whose ring still misses its cone gets the 3D fan with the exact
  // cone (replacing any fan it had), the rings around it are re-solved and the flip repairs run again.
  // Kept when fewer rings miss their cone, no more 1-rings are flipped, and at most 4 more triangles
  // are flipped for each ring mended (a wrong cone costs the layout its quads; a flip away from the
  // singularities does not). Applied before the rounds instead, to every ring that misses its cone
  // right after the global solve (41 of the 73 shared meshes have one, mostly rings with flips that
  // the rounds mend anyway), it changed most of the corpus and broke Wheel's layout.
  if (!given) {
    measureAllFaces();
    auto flippedOneRings = [&]() {
      size_t count = 0;
      for (auto v : mesh.vertices())
        if (special(v)) count += ringFlipped(v);
      return count;
    };
    auto allFlips = [&]() { return (flipCount >> 32) + (flipCount & 0xffffffffu); };
    // One try with fans at `centres`; false (and the map, fans and counters as they were) when not kept.
    auto windingRepair = [&](const std::vector<int>& centres, size_t defectsBefore) {
      localWorkLimit = std::max(localWorkLimit, param.localHessianEntries + localWorkBudget / 4);
      const Eigen::VectorXd previous = z;
      const FanState previousFans = saveFans();
      const std::vector<double> previousStiffness = stiffness;
      const int previousStiffeningRounds = param.stiffeningRounds;
      const size_t previousPositivityPasses = param.positivityPasses;
      const size_t ringsBefore = flippedOneRings(), flipsBefore = allFlips();
      for (int v : centres) {
        dropFan(v);
        addFan(VertexHandle(v), fanWeight);
      }
      const bool solved = solveRegion(centres, 3, false);
      if (solved) repairFlips();
      measureAllFaces();  // the repairs end on their best map, not on the last one measured
      const size_t left = windingDefectCentres().size();
      const size_t mended = defectsBefore - std::min(defectsBefore, left);
      if (solved && left < defectsBefore && flippedOneRings() <= ringsBefore && allFlips() <= flipsBefore + 4 * mended) {
        param.windingRepairs = mended;
        return true;
      }
      z = previous;  // and the counters: the stats describe the map that is kept
      restoreFans(previousFans);
      stiffness = previousStiffness;
      param.stiffeningRounds = previousStiffeningRounds;
      param.positivityPasses = previousPositivityPasses;
      measureAllFaces();
      return false;
    };
    // The rings alone first. When that is not kept, again with the branch points fanned too: regular
    // vertices whose unflipped ring winds twice round them. A singular ring a turn short has its turn
    // there, next to it (Fandisk 7k at 45 degrees in other vertex orders: two valence-5 rings at 90
    // degrees, each beside a regular one at 720; their fans alone unwound them with 44 flips, with
    // the branch points' fans 5).
    const std::vector<int> defects = windingDefectCentres();
    if (!defects.empty() && !windingRepair(defects, defects.size())) {
      const std::vector<int> withBranchPoints = windingDefectCentres(true);
      if (withBranchPoints.size() > defects.size()) windingRepair(withBranchPoints, defects.size());
    }
  }
  steps.end("local_rounds");

  // 7. Snap the free unknowns to the grid; everything else follows exactly in integers.
  double maxAbs = 1.0;
  for (int i = 0; i < nFree; ++i) maxAbs = std::max(maxAbs, std::abs(z[i]));
  param.gridBits = std::clamp(37 - int(std::ceil(std::log2(maxAbs + 1.0))), 8, 32);
  const double gridScale = std::ldexp(1.0, param.gridBits);
  std::vector<int64_t> q(static_cast<size_t>(nFree));
  // Free unknowns on multiples of `scale` grid steps, so the dyadic coefficients give integers.
  const long long scale = elimination.scale();
  for (int i = 0; i < nFree; ++i) q[i] = scale * std::llround(z[i] * gridScale / double(scale));
  auto evaluate = [&](const Row& row) {
    int64_t value = 0;
    for (const auto& [col, coef] : row) value += coef * (q[col] / scale);
    return value;
  };
  param.cornerUV.assign(mesh.n_halfedges(), GridUV{0, 0});
  for (auto h : mesh.halfedges())
    if (!mesh.is_boundary(h))
      param.cornerUV[h.idx()] = {evaluate(cornerFree[2 * h.idx()]), evaluate(cornerFree[2 * h.idx() + 1])};
  // Exact arc translations.
  std::vector<GridUV> tau(static_cast<size_t>(nA));
  for (int a = 0; a < nA; ++a)
    for (int c = 0; c < 2; ++c) {
      int64_t value = 0;
      for (const auto& [free, d] : expansion[2 * nV + 2 * a + c]) value += d * (q[freeIndex[free]] / scale);
      tau[a][c] = value;
    }
  param.transition.assign(mesh.n_halfedges(), Transition{});
  param.arcHalfedge.resize(static_cast<size_t>(nA));
  for (int a = 0; a < nA; ++a) param.arcHalfedge[a] = arcs[a].forward[0].idx();
  for (int a = 0; a < nA; ++a)
    for (auto h : arcs[a].forward) {
      Transition t;
      t.rotation = arcs[a].rotation;
      t.translation = tau[a];
      param.transition[h.idx()] = t;
      param.transition[mesh.opposite_halfedge_handle(h).idx()] = t.inverse();
    }

  steps.end("snap");
  // 8. Checks: transitions against the corners, isolines, flips.
  for (auto e : mesh.edges()) {
    if (e.is_boundary()) continue;
    const auto h = e.h0(), o = e.h1();
    const Transition& t = param.transition[h.idx()];
    const GridUV a = t.apply(param.cornerUV[h.idx()]), b = t.apply(param.cornerUV[h.prev().idx()]);
    const GridUV& a2 = param.cornerUV[o.prev().idx()];
    const GridUV& b2 = param.cornerUV[o.idx()];
    for (int c = 0; c < 2; ++c) {
      param.maxTransitionError = std::max(param.maxTransitionError, std::abs(param.toUnits(a[c] - a2[c])));
      param.maxTransitionError = std::max(param.maxTransitionError, std::abs(param.toUnits(b[c] - b2[c])));
    }
  }
  for (auto e : mesh.edges()) {
    const int c = param.isolineCoordinate[e.idx()];
    if (c < 0) continue;
    const HalfedgeHandle h = e.h0().is_boundary() ? e.h1() : e.h0();
    const double d = param.toUnits(param.cornerUV[h.idx()][c] - param.cornerUV[mesh.prev_halfedge_handle(h).idx()][c]);
    param.isolineConstraintError = std::max(param.isolineConstraintError, std::abs(d));
  }
  if (given)  // every uv edge against the given map's (turned into the combed chart)
    for (auto f : mesh.faces())
      for (auto h : f.halfedges()) {
        const Vec3 e = mesh.point(h.to()) - mesh.point(h.from());
        for (int c = 0; c < 2; ++c) {
          const double expected = dot(targets[f.idx()][c], e);
          const double actual = param.toUnits(param.cornerUV[h.idx()][c] - param.cornerUV[h.prev().idx()][c]);
          param.givenDeviation = std::max(param.givenDeviation, std::abs(actual - expected));
        }
      }
  for (auto f : mesh.faces()) {
    const auto h0 = f.halfedge(), h1 = h0.next(), h2 = h1.next();
    if (orient2d(param.cornerUV[h0.idx()], param.cornerUV[h1.idx()], param.cornerUV[h2.idx()]) <= 0) {
      ++param.flippedTriangles;
      if (nearSingular[f.idx()]) ++param.flippedNearSingularities;
      for (auto h : {h0, h1, h2}) {
        const VertexHandle v = mesh.to_vertex_handle(h);
        if (special(v)) {
          ++param.flippedAtSingularities;
          break;
        }
      }
    }
  }
  for (auto v : mesh.vertices()) {
    if (!special(v) || mesh.is_boundary(v)) continue;
    const double total = ringAngleSum(mesh, v, [&](HalfedgeHandle c, HalfedgeHandle h) {
      const GridUV &from = param.cornerUV[c.idx()], &to = param.cornerUV[h.idx()];
      return std::array<double, 2>{double(to[0] - from[0]), double(to[1] - from[1])};
    });
    if (std::abs(total - (4 - field.index4[v.idx()]) * M_PI / 2) > M_PI) ++param.windingDefects;
  }
  steps.end("checks");
  return param;
}

std::vector<std::array<int, 2>> axisAlignedPeriods(const TriMesh& mesh, const CrossField& field, const Features& features,
                                                   const Parameterization& param, double maxOffAxis) {
  int components = 0;
  const std::vector<int> component = vertexComponents(mesh, &components);
  // Eligible: closed, no singularity, and no feature edges but closed creases without junctions
  // (a faceted torus, its rings of sharp edges: isolines across the other direction, whose period
  // along them is free). A boundary edge or a junction of creases rules the component out.
  std::vector<char> eligible(static_cast<size_t>(components), 1);
  for (const auto& s : field.singularities) eligible[component[s.vertex]] = 0;
  std::vector<int> featureDegree(mesh.n_vertices(), 0);
  for (auto e : mesh.edges())
    if (features.isFeatureEdge[e.idx()]) {
      if (e.is_boundary()) eligible[component[e.v0().idx()]] = 0;
      ++featureDegree[e.v0().idx()];
      ++featureDegree[e.v1().idx()];
    }
  for (auto v : mesh.vertices())
    if (featureDegree[v.idx()] != 0 && featureDegree[v.idx()] != 2) eligible[component[v.idx()]] = 0;
  std::vector<std::array<int, 2>> held;
  for (size_t c = 0; c < eligible.size(); ++c) {
    if (!eligible[c]) continue;
    std::vector<int> arcs;
    for (size_t a = 0; a < param.arcHalfedge.size(); ++a) {
      const int h = param.arcHalfedge[a];
      if (component[mesh.to_vertex_handle(HalfedgeHandle(h)).idx()] == int(c) && param.transition[h].rotation == 0)
        arcs.push_back(int(a));
    }
    // |t_other| / |t| of arc a for coordinate `along`: 0 when the translation is along that axis.
    auto offAxis = [&](int a, int along) {
      const GridUV& t = param.transition[param.arcHalfedge[a]].translation;
      const double norm = std::hypot(double(t[0]), double(t[1]));
      return norm > 0 ? std::abs(double(t[1 - along])) / norm : 2.0;
    };
    auto mostAligned = [&](int along, int besides) {
      int best = -1;
      for (int a : arcs)
        if (a != besides && offAxis(a, along) < maxOffAxis && (best < 0 || offAxis(a, along) < offAxis(best, along))) best = a;
      return best;
    };
    const int alongU = mostAligned(0, -1);
    const int alongV = alongU < 0 ? -1 : mostAligned(1, alongU);
    if (alongU < 0 || alongV < 0) continue;
    const GridUV& tu = param.transition[param.arcHalfedge[alongU]].translation;
    const GridUV& tv = param.transition[param.arcHalfedge[alongV]].translation;
    if (__int128(tu[0]) * tv[1] - __int128(tu[1]) * tv[0] == 0) continue;  // not a basis of the periods
    if (tu[1] == 0 && tv[0] == 0) continue;                               // aligned already
    held.push_back({alongU, 1});
    held.push_back({alongV, 0});
  }
  return held;
}

}  // namespace quadmatch
