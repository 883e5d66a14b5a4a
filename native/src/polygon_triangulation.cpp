#include "quadmatch/polygon_triangulation.h"

#include <algorithm>
#include <cmath>

namespace quadmatch {

namespace {
Point3 sub(const Point3& a, const Point3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Point3 cross(const Point3& a, const Point3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Point3& a, const Point3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const Point3& a) { return std::sqrt(dot(a, a)); }

using Point2 = std::array<double, 2>;
double cross2(const Point2& o, const Point2& a, const Point2& b) {
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}
}  // namespace

std::vector<std::array<int32_t, 3>> triangulatePolygon(const std::vector<Point3>& points, const int32_t* corners,
                                                       int n, double minArea,
                                                       const std::function<bool(int32_t, int32_t)>& isKnownEdge,
                                                       const std::function<void(int32_t, int32_t)>& addEdge) {
  std::vector<std::array<int32_t, 3>> triangles;
  triangles.reserve(size_t(std::max(n - 2, 0)));
  // The polygon's plane: its Newell normal (the sum of its edges' cross products, which is also right
  // for a concave or slightly non-planar polygon), and a basis of that plane.
  Point3 normal{0, 0, 0};
  for (int k = 0; k < n; ++k) {
    const Point3& a = points[size_t(corners[k])];
    const Point3& b = points[size_t(corners[(k + 1) % n])];
    normal = {normal[0] + (a[1] - b[1]) * (a[2] + b[2]), normal[1] + (a[2] - b[2]) * (a[0] + b[0]),
              normal[2] + (a[0] - b[0]) * (a[1] + b[1])};
  }
  std::vector<int> ring(static_cast<size_t>(n));  // the corners left, as positions in `corners`
  for (int k = 0; k < n; ++k) ring[size_t(k)] = k;
  auto fanTheRest = [&] {
    for (size_t k = 1; k + 1 < ring.size(); ++k) {
      const int32_t a = corners[ring[0]], b = corners[ring[k]], c = corners[ring[k + 1]];
      triangles.push_back({a, b, c});
      if (k + 2 < ring.size()) addEdge(a, c);
    }
    return triangles;
  };
  const double normalLength = norm(normal);
  if (n == 3 || !(normalLength > 0)) return fanTheRest();  // (no plane: the intake names the face)
  const Point3 unitNormal{normal[0] / normalLength, normal[1] / normalLength, normal[2] / normalLength};
  const Point3 helper = std::abs(unitNormal[0]) < 0.6 ? Point3{1, 0, 0} : Point3{0, 1, 0};
  Point3 u = cross(helper, unitNormal);
  const double uLength = norm(u);
  u = {u[0] / uLength, u[1] / uLength, u[2] / uLength};
  const Point3 v = cross(unitNormal, u);  // (u, v, normal) right-handed: the polygon runs counter-clockwise
  std::vector<Point2> flat(static_cast<size_t>(n));
  double extent = 0;
  for (int k = 0; k < n; ++k) {
    const Point3 d = sub(points[size_t(corners[k])], points[size_t(corners[0])]);
    flat[size_t(k)] = {dot(d, u), dot(d, v)};
    extent = std::max({extent, std::abs(flat[size_t(k)][0]), std::abs(flat[size_t(k)][1])});
  }
  const double eps = 1e-12 * extent * extent;  // below this a turn or a side test counts as straight

  // The corners left that are reflex or straight (by position in `corners`), kept as ears are clipped.
  std::vector<char> isNotConvex(static_cast<size_t>(n), 0);
  std::vector<int> notConvex;
  auto classify = [&](size_t j) {  // ring position j
    const size_t m = ring.size();
    const int r = ring[j];
    const bool was = isNotConvex[size_t(r)];
    isNotConvex[size_t(r)] = cross2(flat[size_t(ring[(j + m - 1) % m])], flat[size_t(r)], flat[size_t(ring[(j + 1) % m])]) <= eps;
    if (isNotConvex[size_t(r)] && !was) notConvex.push_back(r);
  };
  for (size_t j = 0; j < ring.size(); ++j) classify(j);

  enum class Rule { Clean, WithArea };
  auto isEar = [&](size_t j, Rule rule) {
    const size_t m = ring.size();
    const int p = ring[(j + m - 1) % m], i = ring[j], q = ring[(j + 1) % m];
    const Point2 &a = flat[size_t(p)], &b = flat[size_t(i)], &c = flat[size_t(q)];
    if (cross2(a, b, c) <= eps) return false;  // reflex or straight
    const Point3 &pa = points[size_t(corners[p])], &pb = points[size_t(corners[i])], &pc = points[size_t(corners[q])];
    if (0.5 * norm(cross(sub(pb, pa), sub(pc, pa))) <= minArea) return false;
    if (rule == Rule::WithArea) return true;
    if (isKnownEdge(corners[p], corners[q])) return false;
    // No other corner inside the ear or on its sides. Only corners that are not strictly convex need
    // the test: in a simple polygon, where any corner lies in an ear, a reflex one does.
    for (const int r : notConvex) {
      if (!isNotConvex[size_t(r)] || r == p || r == i || r == q || corners[r] == corners[p] ||
          corners[r] == corners[i] || corners[r] == corners[q])
        continue;
      const Point2& x = flat[size_t(r)];
      if (cross2(a, b, x) >= -eps && cross2(b, c, x) >= -eps && cross2(c, a, x) >= -eps) return false;
    }
    return true;
  };
  // (From corner 1 each time, not on from the last ear: that cut the quad-dominant double torus's
  // slightly non-convex n-gons further from their fans, and its layout went from RSD 1.8 to 18 %.)
  while (ring.size() > 3) {
    size_t ear = ring.size();
    for (Rule rule : {Rule::Clean, Rule::WithArea}) {
      for (size_t step = 1; step <= ring.size() && ear == ring.size(); ++step)
        if (isEar(step % ring.size(), rule)) ear = step % ring.size();
      if (ear < ring.size()) break;
    }
    if (ear == ring.size()) return fanTheRest();
    const size_t m = ring.size();
    const int32_t a = corners[ring[(ear + m - 1) % m]], b = corners[ring[ear]], c = corners[ring[(ear + 1) % m]];
    triangles.push_back({a, b, c});
    addEdge(a, c);
    isNotConvex[size_t(ring[ear])] = 0;
    ring.erase(ring.begin() + long(ear));
    const size_t next = ear % ring.size();
    classify((next + ring.size() - 1) % ring.size());  // its two neighbours' angles changed
    classify(next);
    notConvex.erase(std::remove_if(notConvex.begin(), notConvex.end(), [&](int r) { return !isNotConvex[size_t(r)]; }),
                    notConvex.end());
  }
  triangles.push_back({corners[ring[0]], corners[ring[1]], corners[ring[2]]});
  return triangles;
}

}  // namespace quadmatch
