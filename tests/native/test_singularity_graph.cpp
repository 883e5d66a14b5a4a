#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>
#include <set>
#include <tuple>

#include "quadmatch/intake.h"
#include "quadmatch/separatrices.h"
#include "quadmatch/singularity_graph.h"
#include "quadmatch/shapes.h"
#include "test_helpers.h"

using namespace quadmatch;

namespace {

struct GraphRun {
  SurfaceMesh surface;
  Features features;
  CrossField field;
  Parameterization param;
  PortSet ports;
  SingularityGraph graph;
};

GraphRun build(const Shape& shape, bool sharp = true, GraphOptions options = {}, CrossFieldOptions fieldOptions = {}) {
  GraphRun r;
  r.surface = intakeMesh(shape.arrays);
  r.features = detectFeatures(r.surface.mesh, sharp ? sharpEdgesToMeshEdges(r.surface, shape.sharpEdges) : std::vector<int>{}, {});
  const FaceFrames frames = computeFaceFrames(r.surface.mesh);
  r.field = computeCrossField(r.surface.mesh, frames, r.features, fieldOptions, Context{});
  r.param = computeParameterization(r.surface.mesh, frames, r.features, r.field, {}, Context{});
  r.ports = computePorts(r.surface.mesh, r.field, r.param);
  options.diagonal = r.surface.info.bboxDiagonal;
  r.graph = buildSingularityGraph(r.surface.mesh, r.features, r.param, r.ports, options, Context{});
  return r;
}


}  // namespace

TEST(SingularityGraphSuite, CubeHasItsTwelveFixedEdges) {
  GraphRun r = build(makeCube(res(4, true)));
  const auto& g = r.graph.graph;
  ASSERT_EQ(g.edges.size(), 12u);
  EXPECT_EQ(r.graph.fixedEdges, 12u);
  EXPECT_EQ(r.graph.stoppedAtSingularity, 24u);
  const double edgeLength = 1.0 / r.param.h;
  for (const auto& e : g.edges) {
    EXPECT_NEAR(e.lBase, edgeLength, 1e-6);
    EXPECT_EQ(e.lHeight, 0.0);
    EXPECT_NE(g.ports[e.u].vertex, g.ports[e.v].vertex);
  }
  MatchingResult m = solveMatching(g, {}, Context{});
  EXPECT_EQ(m.status, MatchingStatus::Optimal);
  EXPECT_EQ(m.chosen.size(), 12u);
}

TEST(SingularityGraphSuite, FlatSquareIsolinesRunAlongTheBoundary) {
  // A grid-aligned square: every isoline runs exactly along boundary edges and reaches the next
  // corner with exactly the side length.
  GraphRun r = build(makeSquare(res(6, true)));
  ASSERT_EQ(r.graph.graph.edges.size(), 4u);
  for (const auto& trace : r.graph.traces) {
    EXPECT_EQ(trace.stop, IsolineStop::Singularity);
    EXPECT_NEAR(trace.length, 1.0 / r.param.h, 1e-6);
  }
  EXPECT_EQ(r.graph.fixedEdges, 4u);
}

TEST(SingularityGraphSuite, LShapeUsesVirtualPortsForTheConcaveCorner) {
  GraphRun r = build(makeLShape(res(4)));
  EXPECT_EQ(r.graph.virtualPorts, 2u);
  MatchingResult m = solveMatching(r.graph.graph, {}, Context{});
  EXPECT_EQ(m.status, MatchingStatus::Optimal);
  EXPECT_EQ(checkMatching(r.graph.graph, m.chosen), "");
}

// Paper 5: "for singularities lying on boundary curves, we collect only candidates for the ports
// pointing inside the surface". A candidate with a height that ends at a port tangent to the
// boundary runs into the corner obliquely: its straight line splits the corner's quarter turn into
// two wedges (on Beetle a 20 degree one, a 3-corner patch). Only separatrices along the boundary
// (height 0) end at tangent ports.
TEST(SingularityGraphSuite, NoOddCandidateEndsAtAPortTangentToTheBoundary) {
  for (const auto& [name, shape] : std::vector<std::pair<std::string, Shape>>{
           {"lshape", makeLShape(res(4))}, {"triangle", makeFlatTriangle(1.2, 20)}, {"square", makeSquare(res(5, true, 0.2))}}) {
    GraphRun r = build(shape);
    const auto& g = r.graph.graph;
    size_t tangentEnds = 0;
    for (const auto& e : g.edges)
      for (int port : {e.u, e.v}) {
        if (port >= int(r.ports.ports.size()) || r.ports.ports[port].kind != PortKind::BoundaryTangent) continue;
        ++tangentEnds;
        EXPECT_EQ(e.lHeight, 0.0) << name << ": an edge with a height ends at tangent port " << port;
      }
    EXPECT_GT(tangentEnds, 0u) << name;
    MatchingResult m = solveMatching(g, {}, Context{});
    EXPECT_EQ(m.status, MatchingStatus::Optimal) << name << ": " << m.message;
  }
}

TEST(SingularityGraphSuite, EveryPortHasAnEdgeAndMatchingIsFeasible) {
  for (const auto& [name, shape] : std::vector<std::pair<std::string, Shape>>{
           {"sphere", makeSphere(res(8))}, {"frame", makeFrame(res(3))}, {"cube", makeCube(res(3))}}) {
    GraphRun r = build(shape, name != "sphere");
    std::vector<int> degree(r.graph.graph.ports.size(), 0);
    for (const auto& e : r.graph.graph.edges) {
      ++degree[e.u];
      ++degree[e.v];
    }
    for (size_t p = 0; p < r.ports.ports.size(); ++p) EXPECT_GT(degree[p], 0) << name << " port " << p;
    MatchingResult m = solveMatching(r.graph.graph, {}, Context{});
    EXPECT_EQ(m.status, MatchingStatus::Optimal) << name << ": " << m.message;
    EXPECT_EQ(checkMatching(r.graph.graph, m.chosen), "") << name;
  }
}

TEST(SingularityGraphSuite, SpiralRuleStopsIsolinesBeforeLmax) {
  // On a torus the forced vertex's isolines never close for generic translations.
  Shape torus = makeTorus(2.0, 0.7, res(8));
  GraphOptions spiral;
  spiral.rho = 10;
  GraphRun r = build(torus, false, spiral);
  EXPECT_EQ(r.graph.stoppedByLmax, 0u);
  EXPECT_EQ(r.graph.stoppedBySpiral, 4u);
  GraphOptions unlimited;
  unlimited.rho = 0;  // off
  GraphRun s = build(torus, false, unlimited);
  EXPECT_EQ(s.graph.stoppedByLmax, 4u);
  for (const auto& t : s.graph.traces) EXPECT_GE(t.length, 3.0 * s.surface.info.bboxDiagonal / s.param.h - 1.0);
}

// A small separate part beside a model (a bolt, a stray piece): its isolines stop at Lmax of their
// own part, 3 of its diagonals, not of the whole mesh's. With the mesh's, those round a part 1/20 of
// the model across wound round it 20 times as often as they need to, each lap crossing all the
// others (a spot with a tetrahedron a thousandth of it across: 134 million intersections, 10 GB).
TEST(SingularityGraphSuite, IsolinesStopAtLmaxOfTheirOwnComponent) {
  Shape shape = makeTorus(2.0, 0.7, res(8));
  const Shape small = makeTorus(2.0, 0.7, res(8));
  const int offset = int(shape.arrays.vertices.size());
  for (auto p : small.arrays.vertices) shape.arrays.vertices.push_back({p[0] / 20 + 10, p[1] / 20, p[2] / 20});
  for (int32_t size : small.arrays.faceSizes) shape.arrays.faceSizes.push_back(size);
  for (int32_t i : small.arrays.faceIndices) shape.arrays.faceIndices.push_back(i + offset);
  GraphOptions unlimited;
  unlimited.rho = 0;  // off: every isoline to Lmax
  GraphRun r = build(shape, false, unlimited);
  const double bigDiagonal = intakeMesh(small.arrays).info.bboxDiagonal;  // (the same torus, 20 times larger)
  const std::array<double, 2> diagonal{bigDiagonal, bigDiagonal / 20};
  std::array<int, 2> onComponent{0, 0};
  for (const auto& t : r.graph.traces) {
    if (t.stop != IsolineStop::Lmax) continue;
    const int c = r.surface.mesh.point(OpenMesh::VertexHandle(r.ports.ports[t.port].vertex))[0] > 5 ? 1 : 0;
    ++onComponent[c];
    const double lmax = 3.0 * diagonal[c] / r.param.h;
    EXPECT_GE(t.length, lmax - 1.0) << "component " << c;
    EXPECT_LE(t.length, lmax + 1.0) << "component " << c;
  }
  EXPECT_GT(onComponent[0], 0);
  EXPECT_GT(onComponent[1], 0);
}

// The intersections are bounded (GraphOptions::maxIntersections): beyond the bound every isoline
// stops, and the graph is built from what was found.
TEST(SingularityGraphSuite, IntersectionsStopAtTheirBound) {
  Shape torus = makeTorus(2.0, 0.7, res(8));
  GraphOptions unlimited;
  unlimited.rho = 0;
  const GraphRun full = build(torus, false, unlimited);
  ASSERT_GT(full.graph.intersections, 20u);
  GraphOptions bounded = unlimited;
  bounded.maxIntersections = full.graph.intersections / 4;
  const GraphRun r = build(torus, false, bounded);
  EXPECT_LT(r.graph.intersections, full.graph.intersections / 2);
  EXPECT_EQ(r.graph.stoppedByGuard, r.graph.traces.size());
  for (const auto& t : r.graph.traces) EXPECT_LT(t.length, 3.0 * r.surface.info.bboxDiagonal / r.param.h - 1.0);
}

// A huge lmax-factor is no Lmax at all, not an overflow: it had wrapped to a negative Lmax that
// stopped every isoline at its port (a sphere's 24 ports then had no perfect matching).
TEST(SingularityGraphSuite, AHugeLmaxFactorDoesNotOverflow) {
  const Shape sphere = makeSphere(res(6));
  GraphOptions usual;
  const GraphRun reference = build(sphere, false, usual);
  GraphOptions huge = usual;
  huge.lmaxFactor = 1e12;
  const GraphRun r = build(sphere, false, huge);
  EXPECT_EQ(r.graph.stoppedByLmax, 0u);
  ASSERT_EQ(r.graph.traces.size(), reference.graph.traces.size());
  for (size_t i = 0; i < r.graph.traces.size(); ++i) EXPECT_GE(r.graph.traces[i].length, reference.graph.traces[i].length * 0.999);
  EXPECT_GE(r.graph.graph.edges.size(), reference.graph.graph.edges.size());
}

TEST(SingularityGraphSuite, SharedMeshesWhenPresent) {
  const std::string path = sharedMesh("rockerarm_2500.obj");
  if (path.empty()) GTEST_SKIP() << "../shared/meshes not present";
  Shape shape;
  shape.arrays = readMeshFile(path);
  GraphRun r = build(shape);
  std::vector<int> degree(r.graph.graph.ports.size(), 0);
  for (const auto& e : r.graph.graph.edges) {
    ++degree[e.u];
    ++degree[e.v];
  }
  for (size_t p = 0; p < r.ports.ports.size(); ++p) EXPECT_GT(degree[p], 0) << "port " << p;
  MatchingResult m = solveMatching(r.graph.graph, {}, Context{});
  EXPECT_EQ(m.status, MatchingStatus::Optimal) << m.message;
}

// Wheel (a CAD mesh): some isolines stop advancing between faces that are degenerate in uv. They
// are stopped after a run of faces without progress instead of crossing the same faces until the
// step guard while each step scans a growing list (the graph took many minutes; now seconds). With
// the field guided by the surface's own curvature (the smoothed copy's field has no such faces), and
// Wheel's coordinates in single precision, as the reader used to keep them (in double precision its
// field has no such faces either).
TEST(SingularityGraphSuite, IsolinesThatStopAdvancingAreStopped) {
  const std::string path = sharedMesh("wheel.off");
  if (path.empty()) GTEST_SKIP() << "../shared/meshes not present";
  Shape shape;
  shape.arrays = readMeshFile(path);
  for (auto& p : shape.arrays.vertices)
    for (double& c : p) c = double(float(c));
  const auto start = std::chrono::steady_clock::now();
  CrossFieldOptions surfaceGuided;
  surfaceGuided.guidance = FieldGuidance::Surface;
  GraphRun r = build(shape, true, {}, surfaceGuided);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 60.0);
  EXPECT_GT(r.graph.stoppedByGuard, 0u);
  EXPECT_LT(r.graph.stoppedByGuard, r.ports.ports.size() / 100);
  EXPECT_EQ(r.graph.stoppedBySpiral + r.graph.stoppedByLmax + r.graph.stoppedAtBoundary + r.graph.stoppedAtSingularity +
                r.graph.stoppedByGuard,
            r.graph.traces.size());
}

TEST(SingularityGraphSuite, ChosenSeparatricesJoinTheirSingularities) {
  for (const auto& [name, shape] : std::vector<std::pair<std::string, Shape>>{
           {"sphere", makeSphere(res(8))}, {"lshape", makeLShape(res(4))}, {"cube", makeCube(res(3, true))},
           {"frame", makeFrame(res(3))}}) {
    GraphRun r = build(shape, name != "sphere");
    MatchingResult m = solveMatching(r.graph.graph, {}, Context{});
    ASSERT_EQ(m.status, MatchingStatus::Optimal) << name;
    SeparatrixGeometry geometry = traceChosenSeparatrices(r.surface.mesh, r.param, r.ports, r.graph, m.chosen);
    EXPECT_EQ(geometry.curves.size() + geometry.rejected.size(), m.chosen.size()) << name;
    EXPECT_LE(geometry.rejected.size(), m.chosen.size() / 8) << name;
    for (const auto& curve : geometry.curves) {
      const auto& e = r.graph.graph.edges[curve.edge];
      ASSERT_GE(curve.points.size(), 2u);
      const Vec3 a = r.surface.mesh.point(OpenMesh::VertexHandle(r.graph.graph.ports[e.u].vertex));
      EXPECT_LT((curve.points.front() - a).norm(), 1e-12) << name << " edge " << curve.edge;
      if (!r.graph.graph.ports[e.v].isVirtual) {
        const Vec3 b = r.surface.mesh.point(OpenMesh::VertexHandle(r.graph.graph.ports[e.v].vertex));
        EXPECT_LT((curve.points.back() - b).norm(), 1e-12) << name << " edge " << curve.edge;
      }
    }
  }
}

TEST(SingularityGraphSuite, WindowAcceptsOnlySingularityFreeTriangles) {
  // The brief's example on one side: (L0, Lk) = (2,1), (3,2), (4,1), (5,0.5), scaled by 2.
  std::vector<WindowCandidate> left = {{4, 2, true}, {6, 4, true}, {8, 2, true}, {10, 1, true}};
  EXPECT_EQ(singularityFreeWindow(left), (std::vector<char>{1, 0, 1, 1}));
  // Sides are independent, and the 45-degree equal case is accepted once per side.
  std::vector<WindowCandidate> mixed = {{4, 4, false}, {5, 5, false}, {6, 5, true}, {7, 6, true}, {8, 1, false}};
  EXPECT_EQ(singularityFreeWindow(mixed), (std::vector<char>{1, 0, 1, 0, 1}));
}

TEST(SingularityGraphSuite, C1TableEqualsTheHypotenuseRule) {
  std::mt19937 rng(99);
  std::uniform_int_distribution<int> axis(0, 3), turn(0, 1);
  std::uniform_int_distribution<int64_t> length(1, 1000000);
  const GridUV axes[4] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
  int checked = 0;
  for (int k = 0; k < 10000; ++k) {
    const GridUV di = axes[axis(rng)];
    const GridUV dj = rotateQuarter(di, turn(rng) ? 1 : 3);  // intersecting isolines are perpendicular
    const int64_t li = length(rng), lj = length(rng);
    if (li == lj) continue;  // the equal case makes both edges (twins)
    EXPECT_EQ(c1PortOffsets(di, dj, li, lj), hypotenusePortOffsets(di, dj, li, lj))
        << "di " << di[0] << "," << di[1] << " dj " << dj[0] << "," << dj[1] << " li " << li << " lj " << lj;
    ++checked;
  }
  EXPECT_GT(checked, 9900);
}

namespace {
/// The graph as a multiset of (smaller vertex, larger vertex, base, height), independent of port
/// numbering and of charts.
std::multiset<std::tuple<int, int, int64_t, int64_t>> graphSignature(const SingularityGraph& g, const Parameterization& p) {
  std::multiset<std::tuple<int, int, int64_t, int64_t>> out;
  const double unit = std::ldexp(1.0, p.gridBits);
  for (const auto& e : g.graph.edges) {
    const int a = g.graph.ports[e.u].vertex, b = g.graph.ports[e.v].vertex;
    out.insert({std::min(a, b), std::max(a, b), std::llround(e.lBase * unit), std::llround(e.lHeight * unit)});
  }
  return out;
}

/// A random change of chart per face (quarter turn plus integer translation), with the transitions
/// conjugated to match: the same parameterization written in other coordinates.
Parameterization regauge(const TriMesh& mesh, const Parameterization& p, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<Transition> gauge(mesh.n_faces());
  for (auto& g : gauge) {
    g.rotation = int(rng() % 4);
    g.translation = {int64_t(rng() % 2001) - 1000, int64_t(rng() % 2001) - 1000};
    for (auto& c : g.translation) c *= int64_t(1) << p.gridBits;  // whole units keep the grid exact (no shift: c < 0)
  }
  Parameterization q = p;
  for (auto h : mesh.halfedges()) {
    if (mesh.is_boundary(h)) continue;
    const Transition& gf = gauge[mesh.face_handle(h).idx()];
    q.cornerUV[h.idx()] = gf.apply(p.cornerUV[h.idx()]);
    const auto o = mesh.opposite_halfedge_handle(h);
    if (!mesh.is_boundary(o))
      q.transition[h.idx()] = gauge[mesh.face_handle(o).idx()].compose(p.transition[h.idx()]).compose(gf.inverse());
  }
  return q;
}
}  // namespace

// Tracing is chart-invariant (brief section 5.6): writing every face in another chart leaves G
// unchanged, edge for edge (ends and exact leg lengths) - on a solved field and on quad charts.
TEST(SingularityGraphSuite, GraphIsInvariantUnderAChangeOfChartPerFace) {
  for (const bool quads : {false, true}) {
    ShapeOptions o = res(quads ? 4 : 6);
    o.quads = quads;
    GraphRun r = build(quads ? makeCube(o) : makeSphere(o), quads);
    const auto reference = graphSignature(r.graph, r.param);
    ASSERT_FALSE(reference.empty());
    for (unsigned seed : {1u, 2u}) {
      const Parameterization q = regauge(r.surface.mesh, r.param, seed);
      const PortSet ports = computePorts(r.surface.mesh, r.field, q);
      GraphOptions options;
      options.diagonal = r.surface.info.bboxDiagonal;
      const SingularityGraph g = buildSingularityGraph(r.surface.mesh, r.features, q, ports, options, Context{});
      EXPECT_EQ(graphSignature(g, q), reference) << (quads ? "quad cube" : "sphere") << ", seed " << seed;
    }
  }
}

// Reversibility: an isoline from s that reaches t exactly is met by the isoline from t's back port,
// which reaches s with the same length.
TEST(SingularityGraphSuite, ClosedSeparatricesAreTracedTheSameFromBothEnds) {
  ShapeOptions o = res(4);
  o.quads = true;
  GraphRun r = build(makeFrame(o));
  size_t closed = 0;
  for (size_t e = 0; e < r.graph.graph.edges.size(); ++e) {
    if (r.graph.origins[e].kind != EdgeOrigin::Closed) continue;
    const auto& edge = r.graph.graph.edges[e];
    const SeparatrixTrace& a = r.graph.traces[edge.u];
    const SeparatrixTrace& b = r.graph.traces[edge.v];
    EXPECT_EQ(a.stop, IsolineStop::Singularity);
    EXPECT_EQ(b.stop, IsolineStop::Singularity);
    EXPECT_EQ(a.length, b.length);
    EXPECT_EQ(a.length, edge.lBase);
    ++closed;
  }
  EXPECT_GT(closed, 10u);
}
