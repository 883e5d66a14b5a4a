#include "quadmatch/intake.h"

#include <OpenMesh/Core/IO/IOManager.hh>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>
#include <OpenMesh/Core/System/omstream.hh>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cstdio>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>
#include <string_view>
#include <tuple>
#include <unordered_map>
#include <unordered_set>

#include "quadmatch/errors.h"
#include "quadmatch/geometry.h"
#include "quadmatch/polygon_triangulation.h"

namespace quadmatch {

const char* faceTypeName(FaceType type) {
  switch (type) {
    case FaceType::Triangle: return "tri";
    case FaceType::Quad: return "quad";
    default: return "mixed";
  }
}

namespace {

using OpenMesh::EdgeHandle;
using OpenMesh::FaceHandle;
using OpenMesh::HalfedgeHandle;
using OpenMesh::VertexHandle;
using OpenMesh::Vec2f;
using OpenMesh::Vec3d;
using OpenMesh::Vec3f;
using OpenMesh::Vec3uc;
using OpenMesh::Vec4f;
using OpenMesh::Vec4uc;

/// An OpenMesh importer that only records what the reader parsed: positions and polygons.
/// The stock importer builds connectivity on the fly and silently duplicates vertices of faces
/// it cannot add, which would hide exactly the defects intake has to report.
class ArrayImporter : public OpenMesh::IO::BaseImporter {
 public:
  explicit ArrayImporter(MeshArrays& out) : out_(out) {}

  VertexHandle add_vertex(const Vec3f& p) override { return add_vertex(Vec3d(p[0], p[1], p[2])); }
  VertexHandle add_vertex(const Vec3d& p) override {
    out_.vertices.push_back({p[0], p[1], p[2]});
    return VertexHandle(static_cast<int>(out_.vertices.size()) - 1);
  }
  VertexHandle add_vertex() override { return add_vertex(Vec3d(0, 0, 0)); }
  HalfedgeHandle add_edge(VertexHandle, VertexHandle) override { return HalfedgeHandle(); }
  FaceHandle add_face(const VHandles& indices) override {
    out_.faceSizes.push_back(static_cast<int32_t>(indices.size()));
    for (auto vh : indices) out_.faceIndices.push_back(vh.idx());
    return FaceHandle(static_cast<int>(out_.faceSizes.size()) - 1);
  }
  FaceHandle add_face(HalfedgeHandle) override { return FaceHandle(); }
  void add_face_texcoords(FaceHandle, VertexHandle, const std::vector<Vec2f>&) override {}
  void add_face_texcoords(FaceHandle, VertexHandle, const std::vector<Vec3f>&) override {}
  void set_face_texindex(FaceHandle, int) override {}
  void set_point(VertexHandle vh, const Vec3f& p) override {
    if (vh.is_valid() && size_t(vh.idx()) < out_.vertices.size()) out_.vertices[vh.idx()] = {p[0], p[1], p[2]};
  }
  void set_halfedge(VertexHandle, HalfedgeHandle) override {}
  void set_normal(VertexHandle, const Vec3f&) override {}
  void set_normal(VertexHandle, const Vec3d&) override {}
  void set_color(VertexHandle, const Vec3uc&) override {}
  void set_color(VertexHandle, const Vec4uc&) override {}
  void set_color(VertexHandle, const Vec3f&) override {}
  void set_color(VertexHandle, const Vec4f&) override {}
  void set_texcoord(VertexHandle, const Vec2f&) override {}
  void set_status(VertexHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_next(HalfedgeHandle, HalfedgeHandle) override {}
  void set_face(HalfedgeHandle, FaceHandle) override {}
  void request_face_texcoords2D() override {}
  void set_texcoord(HalfedgeHandle, const Vec2f&) override {}
  void set_texcoord(VertexHandle, const Vec3f&) override {}
  void set_texcoord(HalfedgeHandle, const Vec3f&) override {}
  void set_status(HalfedgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_color(EdgeHandle, const Vec3uc&) override {}
  void set_color(EdgeHandle, const Vec4uc&) override {}
  void set_color(EdgeHandle, const Vec3f&) override {}
  void set_color(EdgeHandle, const Vec4f&) override {}
  void set_status(EdgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_normal(FaceHandle, const Vec3f&) override {}
  void set_normal(FaceHandle, const Vec3d&) override {}
  void set_color(FaceHandle, const Vec3uc&) override {}
  void set_color(FaceHandle, const Vec4uc&) override {}
  void set_color(FaceHandle, const Vec3f&) override {}
  void set_color(FaceHandle, const Vec4f&) override {}
  void set_status(FaceHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void add_texture_information(int, std::string) override {}
  size_t n_vertices() const override { return out_.vertices.size(); }
  size_t n_faces() const override { return out_.faceSizes.size(); }
  size_t n_edges() const override { return 0; }

 private:
  MeshArrays& out_;
};

std::string lowerExtension(const std::string& path) {
  auto dot = path.find_last_of('.');
  if (dot == std::string::npos) return "";
  std::string ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

using Vec3a = std::array<double, 3>;
Vec3a sub(const Vec3a& a, const Vec3a& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3a cross(const Vec3a& a, const Vec3a& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const Vec3a& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
double dot(const Vec3a& a, const Vec3a& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

uint64_t edgeKey(int32_t a, int32_t b) {
  if (a > b) std::swap(a, b);
  return (uint64_t(uint32_t(a)) << 32) | uint32_t(b);
}

std::string fmt(const Vec3a& p) {
  std::ostringstream s;
  s << "(" << p[0] << ", " << p[1] << ", " << p[2] << ")";
  return s.str();
}

/// Disjoint-set forest for components and vertex fans.
struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(int a, int b) { parent[find(a)] = find(b); }
};

bool isNonFiniteToken(std::string_view token) {
  if (!token.empty() && (token[0] == '-' || token[0] == '+')) token.remove_prefix(1);
  auto startsWith = [&](const char* word) {
    if (token.size() < 3) return false;
    for (int i = 0; i < 3; ++i)
      if (std::tolower(static_cast<unsigned char>(token[i])) != word[i]) return false;
    return true;
  };
  return startsWith("nan") || startsWith("inf");
}

/// What is wrong with a coordinate token, or "" when nothing is: not finite, or finite but beyond
/// single precision, which the readers keep (1e300 made them drop the vertex line, and the error
/// then blamed a malformed file).
std::string coordinateProblem(std::string_view token) {
  if (isNonFiniteToken(token)) return "a non-finite coordinate '" + std::string(token) + "': fix or delete it";
  const double value = std::strtod(std::string(token).c_str(), nullptr);
  if (std::isfinite(value) && std::abs(value) > double(std::numeric_limits<float>::max()))
    return "a coordinate '" + std::string(token) +
           "' beyond single precision (3.4e38, what the reader keeps): scale the model down (or fix the value)";
  return "";
}

/// Whitespace-separated tokens of a text buffer, line by line ('#' starts a comment when asked).
class TokenScanner {
 public:
  TokenScanner(std::string_view text, bool hashComments) : text_(text), hashComments_(hashComments) {}
  /// The next token on the current line, or an empty view at the end of the line. Every white space
  /// but the line's end separates tokens (a form feed or vertical tab was taken for an empty token
  /// that never advanced: a fuzzed PLY hung `info`).
  std::string_view nextOnLine() {
    while (pos_ < text_.size() && text_[pos_] != '\n' && std::isspace(static_cast<unsigned char>(text_[pos_])))
      ++pos_;
    if (pos_ >= text_.size() || text_[pos_] == '\n') return {};
    if (hashComments_ && text_[pos_] == '#') {
      while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
      return {};
    }
    const size_t start = pos_;
    while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
    return text_.substr(start, pos_ - start);
  }
  /// The next token anywhere (empty at the end of the text).
  std::string_view next() {
    while (pos_ < text_.size()) {
      std::string_view token = nextOnLine();
      if (!token.empty()) return token;
      if (pos_ < text_.size() && text_[pos_] == '\n') ++pos_;
    }
    return {};
  }
  /// Moves to the start of the next line; false at the end of the text.
  bool nextLine() {
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    if (pos_ >= text_.size()) return false;
    ++pos_;
    return true;
  }

 private:
  std::string_view text_;
  bool hashComments_;
  size_t pos_ = 0;
};

long toLong(std::string_view token) { return std::atol(std::string(token).c_str()); }

/// What is wrong with the rest of an OBJ face line ("" when nothing is) that makes OpenMesh's reader
/// drop it: fewer than 3 corners, or a vertex used twice (a degenerate face; a closing repeat of the
/// first vertex is tolerated, as the reader does). `vertexLines` resolves negative (relative) indices.
std::string faceLineProblem(TokenScanner& scan, size_t vertexLines) {
  std::vector<long> corners;
  for (std::string_view token = scan.nextOnLine(); !token.empty(); token = scan.nextOnLine()) {
    const long index = toLong(token.substr(0, token.find('/')));
    corners.push_back(index < 0 ? long(vertexLines) + index : index - 1);
  }
  if (corners.size() > 3 && corners.back() == corners.front()) corners.pop_back();
  if (corners.size() < 3)
    return "has " + std::to_string(corners.size()) + " corners: a face needs at least 3 (delete the line)";
  for (size_t i = 0; i < corners.size(); ++i)
    for (size_t j = i + 1; j < corners.size(); ++j)
      if (corners[i] == corners[j])
        return "uses vertex " + std::to_string(corners[i]) +
               " more than once: remove the degenerate face (Blender: Mesh > Clean Up > Merge by Distance)";
  return "";
}

/// A coordinate token in double precision (as written; a leading '+' allowed), or NaN when it is
/// not a plain number.
double parseCoordinate(std::string_view token) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  double value = std::numeric_limits<double>::quiet_NaN();
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  return error == std::errc() && end == token.data() + token.size() ? value : std::numeric_limits<double>::quiet_NaN();
}

/// OpenMesh's readers keep coordinates in single precision: a model far from the origin loses its
/// shape (a 1 cm square at x = 100 km became 0.78 cm wide). The text scan below reads them again in
/// double precision; the vertices are replaced (true) when every one was read so.
bool keepDoublePrecision(const std::vector<std::array<double, 3>>& exact, MeshArrays& arrays) {
  if (exact.size() != arrays.vertices.size()) return false;
  for (const auto& p : exact)
    for (double c : p)
      if (!std::isfinite(c)) return false;
  arrays.vertices = exact;
  return true;
}

/// The vertex records of a PLY file whose first element is "vertex" with scalar properties only, x,
/// y and z among them, read again in double precision (ASCII, or binary of either byte order);
/// empty when the file is laid out otherwise or its records cannot be read.
std::vector<std::array<double, 3>> plyVertexCoordinates(std::ifstream& in, const std::string& format,
                                                        size_t count, const std::vector<std::string>& types,
                                                        const std::array<int, 3>& column) {
  static const std::map<std::string, int> sizes = {
      {"char", 1},  {"int8", 1},   {"uchar", 1},  {"uint8", 1},  {"short", 2},   {"int16", 2},  {"ushort", 2},
      {"uint16", 2}, {"int", 4},   {"int32", 4},  {"uint", 4},   {"uint32", 4},  {"float", 4},  {"float32", 4},
      {"double", 8}, {"float64", 8}};
  std::vector<std::array<double, 3>> exact(count);
  if (format == "ascii") {
    std::string token;
    for (size_t v = 0; v < count; ++v)
      for (size_t k = 0; k < types.size(); ++k) {
        if (!(in >> token)) return {};
        for (int c = 0; c < 3; ++c)
          if (column[c] == int(k)) exact[v][c] = parseCoordinate(token);
      }
    return exact;
  }
  const bool littleEndian = format == "binary_little_endian";
  if (!littleEndian && format != "binary_big_endian") return {};
  std::vector<int> offset;
  int record = 0;
  for (const std::string& type : types) {
    const auto size = sizes.find(type);
    if (size == sizes.end()) return {};
    offset.push_back(record);
    record += size->second;
  }
  std::vector<unsigned char> bytes(static_cast<size_t>(record));
  for (size_t v = 0; v < count; ++v) {
    if (!in.read(reinterpret_cast<char*>(bytes.data()), record)) return {};
    for (int c = 0; c < 3; ++c) {
      unsigned char value[8];
      const int size = sizes.at(types[size_t(column[c])]);
      for (int b = 0; b < size; ++b)  // into this machine's order (x86: little endian)
        value[b] = bytes[size_t(offset[size_t(column[c])] + (littleEndian ? b : size - 1 - b))];
      const std::string& type = types[size_t(column[c])];
      if (size == 8) {
        double d;
        std::memcpy(&d, value, 8);
        exact[v][c] = d;
      } else if (type == "float" || type == "float32") {
        float f;
        std::memcpy(&f, value, 4);
        exact[v][c] = f;
      } else {
        return {};  // integer coordinates (refused before the reader when binary)
      }
    }
  }
  return exact;
}

/// What a PLY header says of its vertex element.
struct PlyHeader {
  std::string format;
  bool vertexSeen = false, vertexFirst = false, doubleCoordinates = false;
  size_t count = 0;                // vertices declared
  std::vector<std::string> types;  // the vertex element's properties' types, in order ("list" for a list)
  std::string listProperty;        // the name of its first list property, if any
  std::array<int, 3> column{-1, -1, -1};  // of x, y, z among its properties
  std::streampos body = 0;                 // where the records start, after "end_header"
};

/// PLY layouts OpenMesh's reader misreads, named before it reads (it would also print its own
/// complaints): a list among the vertex properties, which it takes for scalars (every vertex after
/// it and the faces misread: "face 0 refers to vertex 5", "face 0 has 0 vertices"), and binary
/// integer coordinates ("unsupported conversion type to float"). Text integer coordinates it reads.
void checkPlyLayout(const std::string& path, const PlyHeader& header) {
  auto again = [](const std::string& how) {
    return "save it again " + how + " (Blender: File > Export > PLY) or as OBJ or OFF";
  };
  if (!header.listProperty.empty())
    throw InputError("'" + path + "' has a list property ('" + header.listProperty +
                     "') in its vertex element, which the PLY reader cannot read: " + again("without it"));
  if (header.format == "ascii") return;
  for (int c = 0; c < 3; ++c) {
    if (header.column[size_t(c)] < 0) continue;
    const std::string& type = header.types[size_t(header.column[size_t(c)])];
    if (type != "float" && type != "float32" && type != "double" && type != "float64")
      throw InputError("'" + path + "' has binary " + type + " vertex coordinates, which the PLY reader cannot read: " +
                       again("with float coordinates"));
  }
}

/// Text from a file as a one-line message shows it: at most 60 characters, bytes that are not
/// printable as '?' (a control byte such as 0x1c reads as a line break).
std::string shownText(std::string_view text) {
  std::string shown(text.substr(0, 60));
  for (char& c : shown)
    if (!std::isprint(static_cast<unsigned char>(c))) c = '?';
  return shown;
}

/// Whether a token is a number as the readers take it (strtod: also "nan" and "inf", which the
/// intake names later), and whether it is a whole one (its value in `value`).
bool isNumberToken(std::string_view token) {
  const std::string word(token);
  char* stop = nullptr;
  std::strtod(word.c_str(), &stop);
  return !word.empty() && *stop == '\0';
}
bool isWholeToken(std::string_view token, long long& value) {
  const std::string word(token);
  char* stop = nullptr;
  value = std::strtoll(word.c_str(), &stop, 10);
  return !word.empty() && *stop == '\0';
}

/// The whole PLY file walked before OpenMesh's reader sees it, which on malformed files crashes
/// (a mangled 'element' line: a segmentation fault), hangs (an ascii int '0nan': its stream loops) or
/// allocates without end (an element count '.'), printing 'Unsupported entry type' millions of times.
/// A strict header (known keywords and types, numeric counts, x, y, z in the vertex element), then
/// every record: in ascii each value a number of its property's kind, in binary every byte inside the
/// file. Only the layout is checked here; the values are the reader's and the intake's. Returns what
/// the header says of the vertex element, for the checks before and after the reader.
PlyHeader checkPlyStructure(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto fail = [&](const std::string& what) { throw InputError("cannot parse '" + path + "' as .ply: " + what); };
  static const std::map<std::string, int> kSize{
      {"char", 1}, {"uchar", 1}, {"int8", 1}, {"uint8", 1}, {"short", 2}, {"ushort", 2}, {"int16", 2}, {"uint16", 2},
      {"int", 4}, {"uint", 4}, {"int32", 4}, {"uint32", 4}, {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
  auto isInteger = [](const std::string& type) { return type.find("float") == std::string::npos && type != "double"; };
  struct Property { std::string type, countType, name; };  // countType set: a list
  struct Element { std::string name; size_t count = 0; std::vector<Property> properties; };
  std::vector<Element> elements;
  std::string format;
  size_t pos = 0, lineNumber = 0;
  bool ended = false;
  while (!ended && pos < file.size() && lineNumber < 10000) {
    size_t end = file.find('\n', pos);
    if (end == std::string::npos) end = file.size();
    std::string line = file.substr(pos, end - pos);
    pos = std::min(file.size(), end + 1);
    ++lineNumber;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::vector<std::string> w;
    for (std::string word; words >> word;) w.push_back(word);
    const std::string at = "header line " + std::to_string(lineNumber) + " ('" + shownText(line) + "')";
    if (lineNumber == 1) {
      if (line != "ply") fail("it does not start with 'ply'");
      continue;
    }
    if (w.empty()) fail(at + " is empty");
    if (w[0] == "comment" || w[0] == "obj_info") continue;
    if (format.empty()) {  // (the first line that is no comment)
      if (w.size() != 3 || w[0] != "format" || w[2] != "1.0" ||  // (a mangled version: the reader hung)
          (w[1] != "ascii" && w[1] != "binary_little_endian" && w[1] != "binary_big_endian"))
        fail(at + " is no 'format ascii|binary_little_endian|binary_big_endian 1.0'");
      format = w[1];
      continue;
    }
    if (w[0] == "end_header" && w.size() == 1) {
      ended = true;
    } else if (w[0] == "element" && w.size() == 3) {
      if (w[2].find_first_not_of("0123456789") != std::string::npos || w[2].size() > 10 ||
          std::stoull(w[2]) > size_t(std::numeric_limits<int32_t>::max()))
        fail(at + ": the element count is no number below 2^31");
      elements.push_back({w[1], size_t(std::stoull(w[2])), {}});
    } else if (w[0] == "property" && !elements.empty() &&
               ((w.size() == 3 && kSize.count(w[1])) ||
                (w.size() == 5 && w[1] == "list" && kSize.count(w[2]) && isInteger(w[2]) && kSize.count(w[3])))) {
      elements.back().properties.push_back(w.size() == 3 ? Property{w[1], "", w[2]} : Property{w[3], w[2], w[4]});
    } else {
      fail(at + " is no comment, element, property (of a known type, after an element) or end_header");
    }
  }
  if (!ended) fail("its header has no 'end_header' line");
  const auto vertex = std::find_if(elements.begin(), elements.end(), [](const Element& e) { return e.name == "vertex"; });
  if (vertex == elements.end()) fail("it has no vertex element");
  for (const char* axis : {"x", "y", "z"})
    if (std::none_of(vertex->properties.begin(), vertex->properties.end(), [&](const Property& p) { return p.name == axis; }))
      fail(std::string("its vertex element has no '") + axis + "' property");
  PlyHeader header;
  header.format = format;
  header.vertexSeen = true;
  header.vertexFirst = vertex == elements.begin();
  header.count = vertex->count;
  header.body = std::streampos(std::streamoff(pos));
  for (const Property& p : vertex->properties) {
    const bool list = !p.countType.empty();
    if (list && header.listProperty.empty()) header.listProperty = p.name;
    for (int c = 0; c < 3; ++c)
      if (!list && p.name == std::string(1, char('x' + c))) {
        header.column[size_t(c)] = int(header.types.size());
        if (p.type == "double" || p.type == "float64") header.doubleCoordinates = true;
      }
    header.types.push_back(list ? "list" : p.type);
  }
  const bool bigEndian = format == "binary_big_endian";
  auto where = [&](const Element& e, size_t record) {
    return "record " + std::to_string(record) + " of its " + shownText(e.name) + " element (of " + std::to_string(e.count) + ")";
  };
  if (format == "ascii") {
    TokenScanner scan(std::string_view(file).substr(pos), false);
    for (const auto& e : elements)
      for (size_t r = 0; r < e.count; ++r)
        for (const auto& p : e.properties) {
          auto value = [&](const std::string& type) {
            const std::string_view token = scan.next();
            if (token.empty()) fail("the file ends in " + where(e, r) + ": it is truncated");
            long long whole = 0;
            if (isInteger(type) ? !isWholeToken(token, whole) : !isNumberToken(token))
              fail(where(e, r) + " has '" + shownText(token) + "' where its " + type + " '" + shownText(p.name) + "' is");
            return whole;
          };
          if (p.countType.empty()) {
            value(p.type);
          } else {
            const long long n = value(p.countType);
            if (n < 0) fail(where(e, r) + " has a list of " + std::to_string(n) + " entries");
            for (long long k = 0; k < n; ++k) value(p.type);
          }
        }
    return header;
  }
  size_t at = pos;
  for (const auto& e : elements)
    for (size_t r = 0; r < e.count; ++r)
      for (const auto& p : e.properties) {
        if (!p.countType.empty()) {
          const int size = kSize.at(p.countType);
          if (at + size_t(size) > file.size()) fail("the file ends in " + where(e, r) + ": it is truncated");
          uint64_t n = 0;
          for (int b = 0; b < size; ++b) {
            const uint64_t byte = static_cast<unsigned char>(file[at + size_t(bigEndian ? b : size - 1 - b)]);
            n = (n << 8) | byte;
          }
          if (size < 8 && !(p.countType[0] == 'u') && (n >> (8 * size - 1)))
            fail(where(e, r) + " has a list of a negative number of entries");
          at += size_t(size) + n * size_t(kSize.at(p.type));
        } else {
          at += size_t(kSize.at(p.type));
        }
        if (at > file.size()) fail("the file ends in " + where(e, r) + ": it is truncated");
      }
  return header;
}

/// A text OFF file's counts and lines, before OpenMesh's reader, which reads it line by line and
/// hangs on a header without its counts ("OFF", "4": a fuzzed copy of tetra.off) or allocates
/// without end when a line is missing (a vertex line cut to "0": the lines after it shift, and one
/// became a face of -4e38 corners). The counts whole numbers; each vertex line at least 3 numbers;
/// each face a corner count and as many vertex indices, whole numbers. (Binary OFF is the reader's.)
void checkOffStructure(const std::string& path, const std::string& text) {
  auto fail = [&](const std::string& what) { throw InputError("cannot parse '" + path + "' as .off: " + what); };
  TokenScanner scan(text, true);
  const std::string_view keyword = scan.next();
  if (keyword.size() < 3 || keyword.substr(keyword.size() - 3) != "OFF") fail("it does not start with 'OFF'");
  std::string_view first = scan.next();
  if (first == "BINARY") return;
  if (keyword.find('n') != std::string_view::npos) first = scan.next();  // nOFF: the dimension first
  std::array<long long, 3> counts{};
  for (int k = 0; k < 3; ++k) {
    const std::string_view token = k == 0 ? first : scan.next();
    if (token.empty()) fail("its header has no vertex, face and edge counts");
    if (!isWholeToken(token, counts[size_t(k)]) || counts[size_t(k)] < 0 || counts[size_t(k)] > std::numeric_limits<int32_t>::max())
      fail("its header's " + std::string(k == 0 ? "vertex" : k == 1 ? "face" : "edge") + " count '" +
           shownText(token) + "' is no whole number below 2^31");
  }
  scan.nextLine();
  // The next line with anything on it (comments and blank lines skipped), as its tokens.
  auto nextLine = [&]() {
    std::vector<std::string_view> tokens;
    for (;;) {
      for (std::string_view t = scan.nextOnLine(); !t.empty(); t = scan.nextOnLine()) tokens.push_back(t);
      const bool more = scan.nextLine();
      if (!tokens.empty() || !more) return tokens;
    }
  };
  for (long long v = 0; v < counts[0]; ++v) {
    const auto tokens = nextLine();
    if (tokens.empty())
      fail("it declares " + std::to_string(counts[0]) + " vertices but ends after " + std::to_string(v) + ": it is truncated");
    if (tokens.size() < 3 || !std::all_of(tokens.begin(), tokens.end(), isNumberToken))
      fail("vertex " + std::to_string(v) + " ('" + shownText(tokens[0]) + (tokens.size() > 1 ? " ..." : "") +
           "') is not a line of 3 or more numbers");
  }
  // A face's indices may run on over lines (inspired_mesh_quads_conjugate.off), as the reader takes
  // them; what follows them on their last line (a colour) is skipped.
  for (long long f = 0; f < counts[1]; ++f) {
    const std::string_view count = scan.next();
    long long corners = 0, index = 0;
    if (count.empty())
      fail("it declares " + std::to_string(counts[1]) + " faces but ends after " + std::to_string(f) + ": it is truncated");
    if (!isWholeToken(count, corners) || corners < 0 || corners > counts[0])
      fail("face " + std::to_string(f) + " starts with '" + shownText(count) +
           "', not its number of corners (a whole number up to the vertex count): it is malformed");
    for (long long k = 0; k < corners; ++k) {
      const std::string_view token = scan.next();
      if (token.empty()) fail("face " + std::to_string(f) + " ends after " + std::to_string(k) + " of its " +
                              std::to_string(corners) + " corners: it is truncated");
      if (!isWholeToken(token, index))
        fail("face " + std::to_string(f) + " has '" + shownText(token) + "' where a vertex index is");
    }
    scan.nextLine();
  }
}

/// An OBJ file's face corners, before OpenMesh's reader, which aborts on a corner without a vertex
/// index ("f /4 1 5": an assertion, a signal): each corner a vertex index, then optionally '/' and a
/// texture index, and '/' and a normal index.
void checkObjFaces(const std::string& path, const std::string& text) {
  auto isIndex = [](std::string_view t) {
    if (!t.empty() && t[0] == '-') t.remove_prefix(1);
    return !t.empty() && std::all_of(t.begin(), t.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  size_t lineNumber = 0;
  TokenScanner scan(text, true);
  do {
    ++lineNumber;
    const std::string_view keyword = scan.nextOnLine();
    if (keyword != "f" && keyword != "fo") continue;
    for (std::string_view corner = scan.nextOnLine(); !corner.empty(); corner = scan.nextOnLine()) {
      const size_t slash = corner.find('/');
      bool ok = isIndex(corner.substr(0, slash));
      if (ok && slash != std::string_view::npos) {
        const std::string_view rest = corner.substr(slash + 1);
        const size_t second = rest.find('/');
        const std::string_view texture = rest.substr(0, second);
        ok = (texture.empty() || isIndex(texture)) &&
             (second == std::string_view::npos || isIndex(rest.substr(second + 1)) ||
              (rest.substr(second + 1).empty() && !texture.empty()));
      }
      if (!ok)
        throw InputError("cannot parse '" + path + "' as .obj: line " + std::to_string(lineNumber) + ": face corner '" +
                         shownText(corner) + "' is not v, v/vt, v//vn or v/vt/vn with whole-number indices");
    }
  } while (scan.nextLine());
}

/// After the reader, by the PLY file's header: a vertex count the reader fell short of is named (with the
/// vertex element after the faces it read none, and intake called the mesh empty), and double
/// coordinates, which the reader keeps in single precision, are read again from the file
/// (plyVertexCoordinates). Where the file is laid out otherwise, a warning when the rounding moves
/// vertices by more than 1e-5 of the model's size.
void checkPlyFile(const std::string& path, const PlyHeader& header, MeshArrays& arrays) {
  const size_t count = header.count;
  if (header.vertexSeen && arrays.vertices.size() < count)
    throw InputError("'" + path + "' declares " + std::to_string(count) + " vertices but the PLY reader read " +
                     std::to_string(arrays.vertices.size()) +
                     (header.vertexFirst ? ": the file is malformed or truncated"
                                  : ": its vertex element comes after another, which the reader does not take") +
                     "; save it again with the vertices first (Blender: File > Export > PLY) or as OBJ or OFF");
  if (!header.doubleCoordinates || arrays.vertices.empty()) return;
  const std::array<int, 3>& column = header.column;
  if (header.vertexFirst && column[0] >= 0 && column[1] >= 0 && column[2] >= 0 && count == arrays.vertices.size()) {
    std::ifstream in(path, std::ios::binary);
    in.seekg(header.body);
    if (keepDoublePrecision(plyVertexCoordinates(in, header.format, count, header.types, column), arrays)) return;
  }
  std::array<double, 3> lo = arrays.vertices[0], hi = lo;
  double largest = 0;
  for (const auto& p : arrays.vertices)
    for (int c = 0; c < 3; ++c) {
      lo[c] = std::min(lo[c], p[c]);
      hi[c] = std::max(hi[c], p[c]);
      largest = std::max(largest, std::abs(p[c]));
    }
  const double diagonal = norm(sub(hi, lo));
  const double rounding = largest * std::ldexp(1.0, -24);  // half a float's step at the largest coordinate
  if (!(rounding > 1e-5 * diagonal)) return;
  std::ostringstream message;
  message.precision(3);
  message << "'" << path << "' has double coordinates, which the PLY reader keeps in single precision: so far from "
          << "the origin (up to " << largest << ", model size " << diagonal << ") vertices move by up to " << rounding
          << "; move the model near the origin or save it as OBJ or OFF";
  arrays.readWarnings.push_back(message.str());
}

/// OpenMesh's text readers skip what they cannot parse (a "nan" coordinate, a truncated tail), which
/// would make a defect look like a different one. A cheap scan of OBJ and OFF text names it exactly,
/// and reads the coordinates again in double precision (keepDoublePrecision).
void checkTextFile(const std::string& path, const std::string& ext, const std::string& text, MeshArrays& arrays) {
  if (ext != "obj" && ext != "off") return;
  std::vector<std::array<double, 3>> exact;
  exact.reserve(arrays.vertices.size());
  if (ext == "obj") {
    TokenScanner scan(text, false);
    size_t vertexLines = 0, faceLines = 0, lineNo = 0;
    std::string faceProblem;  // the first face line the reader would drop, and why
    do {
      ++lineNo;
      const std::string_view key = scan.nextOnLine();
      if (key == "v") {
        std::array<double, 3> p{NAN, NAN, NAN};
        for (int c = 0; c < 3; ++c) {
          const std::string_view token = scan.nextOnLine();
          if (token.empty()) break;
          if (const std::string problem = coordinateProblem(token); !problem.empty())
            throw InputError("vertex " + std::to_string(vertexLines) + " (line " + std::to_string(lineNo) + " of '" +
                             path + "') has " + problem);
          p[c] = parseCoordinate(token);
        }
        exact.push_back(p);
        ++vertexLines;
      } else if (key == "f") {
        if (faceProblem.empty())
          if (const std::string problem = faceLineProblem(scan, vertexLines); !problem.empty())
            faceProblem = "face " + std::to_string(faceLines) + " (line " + std::to_string(lineNo) + " of '" + path +
                          "') " + problem;
        ++faceLines;
      }
    } while (scan.nextLine());
    // The reader drops such a face line; the count below would only call the file malformed.
    if (faceLines != arrays.faceSizes.size() && !faceProblem.empty()) throw InputError(faceProblem);
    if (vertexLines != arrays.vertices.size() || faceLines != arrays.faceSizes.size())
      throw InputError("'" + path + "' has " + std::to_string(vertexLines) + " vertex and " + std::to_string(faceLines) +
                       " face lines but only " + std::to_string(arrays.vertices.size()) + " and " +
                       std::to_string(arrays.faceSizes.size()) + " could be parsed: the file is malformed");
    keepDoublePrecision(exact, arrays);
    return;
  }
  TokenScanner scan(text, true);
  if (scan.next() != "OFF") return;  // COFF, NOFF, binary...: trust the reader
  const std::string_view nvToken = scan.next(), nfToken = scan.next(), neToken = scan.next();
  if (neToken.empty()) throw InputError("'" + path + "' is truncated: its OFF header is incomplete");
  const long nv = toLong(nvToken), nf = toLong(nfToken);
  for (long v = 0; v < nv; ++v) {
    std::array<double, 3> p{};
    for (int c = 0; c < 3; ++c) {
      const std::string_view token = scan.next();
      if (token.empty())
        throw InputError("'" + path + "' is truncated: the header promises " + std::to_string(nv) +
                         " vertices but the file ends at vertex " + std::to_string(v));
      if (const std::string problem = coordinateProblem(token); !problem.empty())
        throw InputError("vertex " + std::to_string(v) + " of '" + path + "' has " + problem);
      p[c] = parseCoordinate(token);
    }
    exact.push_back(p);
  }
  std::string_view token = scan.next();
  for (long f = 0; f < nf; ++f) {
    if (token.empty())
      throw InputError("'" + path + "' is truncated: the header promises " + std::to_string(nf) +
                       " faces but the file ends at face " + std::to_string(f));
    const long n = toLong(token);
    if (n < 1) throw InputError("'" + path + "' is truncated or malformed at face " + std::to_string(f));
    for (long k = 0; k < n; ++k)
      if (scan.next().empty())
        throw InputError("'" + path + "' is truncated or malformed at face " + std::to_string(f));
    // Optional per-face colour values may follow; skip tokens that are not a plausible face size.
    token = scan.next();
    while (f + 1 < nf && !token.empty() && token.find('.') != std::string_view::npos) token = scan.next();
  }
  keepDoublePrecision(exact, arrays);
}

/// A text OFF file's content without its '#' comments (to the end of their lines), or "" when the
/// file is binary or has no comment. OFF text may have comments; OpenMesh's reader does not skip
/// them (a comment line after the header made it read no vertex at all, one among the vertices a
/// face with vertex 1852729632).
std::string offTextWithoutComments(const std::string& text) {
  if (text.find('#') == std::string::npos) return "";
  TokenScanner scan(text, true);
  const std::string_view keyword = scan.next();
  if (keyword.size() < 3 || keyword.substr(keyword.size() - 3) != "OFF" || scan.next() == "BINARY") return "";
  std::string cleaned;
  cleaned.reserve(text.size());
  bool inComment = false;
  for (char c : text) {
    if (c == '#') inComment = true;
    if (c == '\n') inComment = false;
    if (!inComment && !(cleaned.empty() && std::isspace(static_cast<unsigned char>(c)))) cleaned.push_back(c);
  }
  return cleaned;  // (the header first: the reader takes the first line for it)
}

}  // namespace

MeshArrays readMeshFile(const std::string& path) {
  // OpenMesh reports its own parse warnings on std::cerr; our errors say what matters in one line.
  omerr().disable();
  omlog().disable();
  omout().disable();
  std::error_code ignored;
  if (std::filesystem::is_directory(path, ignored))
    throw InputError("'" + path + "' is a directory, not a mesh file: give the path of an .obj, .off, .ply or .stl file");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw InputError("cannot open mesh file '" + path + "': no such file or no permission");
  }
  const std::string ext = lowerExtension(path);
  if (ext != "obj" && ext != "off" && ext != "ply" && ext != "stl")
    throw InputError("unsupported mesh format '." + ext + "' for '" + path + "': use .obj, .off, .ply or .stl");
  std::string text;  // OBJ and OFF: read once, for the comment-free copy and the scan after the reader
  if (ext == "obj" || ext == "off") {
    std::ifstream in(path, std::ios::binary);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  if (ext == "off") checkOffStructure(path, text);
  if (ext == "obj") checkObjFaces(path, text);
  const PlyHeader ply = ext == "ply" ? checkPlyStructure(path) : PlyHeader{};
  if (ext == "ply") checkPlyLayout(path, ply);
  MeshArrays arrays;
  arrays.fromStl = (ext == "stl");
  ArrayImporter importer(arrays);
  OpenMesh::IO::Options opt;
  bool ok = false;
  try {
    const std::string withoutComments = ext == "off" ? offTextWithoutComments(text) : "";
    if (!withoutComments.empty()) {
      std::istringstream stream(withoutComments);
      ok = OpenMesh::IO::IOManager().read(stream, "mesh.off", importer, opt);
    } else {
      ok = OpenMesh::IO::IOManager().read(path, importer, opt);
    }
  } catch (const std::exception& e) {
    throw InputError("cannot parse '" + path + "': " + e.what());
  }
  if (!ok) throw InputError("cannot parse '" + path + "' as ." + ext + ": the file is malformed or truncated");
  checkTextFile(path, ext, text, arrays);
  if (ext == "ply") checkPlyFile(path, ply, arrays);
  return arrays;
}

namespace {
/// A component collapsed below single precision (its spread under 1e-7 of its size, where Blender's
/// float coordinates cannot tell its points apart) along one direction when it is closed, or along
/// two: a closed one scaled to nearly 0 along one axis has its two sides lying on each other, and its
/// field and parameterization fold at its rim (a flattened cup: 1,715 flipped triangles, a graph
/// of 10,760 candidates with 7 million conflicts, minutes to no layout); a sheet squeezed onto a
/// line has no surface. Refused, with the direction. (Exactly collapsed, such faces have zero area
/// and are refused as such.)
void rejectCollapsedComponents(const SurfaceMesh& out, const std::vector<long>& boundaryLoops, size_t components) {
  std::vector<Eigen::Vector3d> sum(components, Eigen::Vector3d::Zero());
  std::vector<Eigen::Matrix3d> moments(components, Eigen::Matrix3d::Zero());
  std::vector<size_t> count(components, 0), faces(components, 0);
  std::vector<int> componentOfVertex(out.mesh.n_vertices(), -1);
  for (auto f : out.mesh.faces()) {
    ++faces[out.componentOfFace[f.idx()]];
    for (auto v : out.mesh.fv_range(f)) componentOfVertex[v.idx()] = out.componentOfFace[f.idx()];
  }
  auto position = [&](OpenMesh::VertexHandle v) {
    const auto& q = out.mesh.point(v);
    return Eigen::Vector3d(q[0], q[1], q[2]);
  };
  // Moments about each component's first vertex (about the origin they cancel: a triangle 1e-3
  // across at 2e12).
  std::vector<Eigen::Vector3d> reference(components);
  for (auto v : out.mesh.vertices()) {
    const int c = componentOfVertex[v.idx()];
    if (c < 0) continue;
    if (count[c] == 0) reference[c] = position(v);
    const Eigen::Vector3d x = position(v) - reference[c];
    sum[c] += x;
    moments[c] += x * x.transpose();
    ++count[c];
  }
  const std::vector<double> diagonals = componentDiagonals(out.mesh, componentOfVertex, int(components));
  // Each component's principal directions (smallest spread first, their components below 1e-6 shown
  // as 0), then its spread along them, in one pass over the vertices.
  std::vector<Eigen::Matrix3d> axes(components, Eigen::Matrix3d::Identity());
  const Eigen::Vector3d far = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  std::vector<Eigen::Vector3d> centre(components), lo(components, far), hi(components, -far);
  for (size_t c = 0; c < components; ++c) {
    if (count[c] == 0) continue;
    const Eigen::Vector3d mean = sum[c] / double(count[c]);
    centre[c] = reference[c] + mean;
    const Eigen::Matrix3d covariance = moments[c] / double(count[c]) - mean * mean.transpose();
    axes[c] = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance).eigenvectors().unaryExpr(
        [](double a) { return std::abs(a) < 1e-6 ? 0.0 : a; });
  }
  for (auto v : out.mesh.vertices()) {
    const int c = componentOfVertex[v.idx()];
    if (c < 0) continue;
    const Eigen::Vector3d along = axes[c].transpose() * (position(v) - centre[c]);
    lo[c] = lo[c].cwiseMin(along);
    hi[c] = hi[c].cwiseMax(along);
  }
  for (size_t c = 0; c < components; ++c) {
    if (count[c] < 3) continue;
    const double size = diagonals[c];
    const Eigen::Vector3d spread = hi[c] - lo[c];
    const bool line = spread[1] < 1e-7 * size, flat = boundaryLoops[c] == 0 && spread[0] < 1e-7 * size;
    if (!line && !flat) continue;
    const int k = line ? 1 : 0;
    std::ostringstream s;
    s.precision(3);
    s << (components > 1 ? "component " + std::to_string(c) + " of the mesh (" + std::to_string(faces[c]) + " triangles)"
                         : std::string("the mesh"))
      << (line ? " is collapsed onto a line: its width across (" : " is closed but flat: its thickness along (")
      << axes[c](0, k) << ", " << axes[c](1, k) << ", " << axes[c](2, k) << ") is " << spread[k] << " against a size of " << size
      << (line ? ", so it has no surface to lay out: undo the scale that collapsed it, or delete it"
               : ", so its two sides lie on each other and no layout can tell them apart: undo the flattening "
                 "scale, or delete one side and lay out the open sheet");
    throw InputError(s.str());
  }
}

/// Where components touch without being joined: boundary vertices at exactly the position of a
/// boundary vertex of another component (Blender's text converted to a mesh: each letter's caps and
/// sides are pieces of their own). Each piece is laid out on its own, its seams taken as
/// boundaries. Empty when there are none, else what the components warning adds.
std::string unjoinedPieces(const SurfaceMesh& out) {
  struct BoundaryVertex {
    std::array<double, 3> position;
    int component, vertex;
  };
  std::vector<BoundaryVertex> rim;
  for (auto v : out.mesh.vertices()) {
    if (!out.mesh.is_boundary(v)) continue;
    const auto h = out.mesh.halfedge_handle(v);  // boundary: its face is across it
    const auto face = out.mesh.face_handle(out.mesh.opposite_halfedge_handle(h));
    if (!face.is_valid()) continue;
    const auto& p = out.mesh.point(v);
    rim.push_back({{p[0], p[1], p[2]}, out.componentOfFace[size_t(face.idx())], out.vertexToInput[size_t(v.idx())]});
  }
  std::sort(rim.begin(), rim.end(), [](const BoundaryVertex& a, const BoundaryVertex& b) {
    return std::tie(a.position, a.component, a.vertex) < std::tie(b.position, b.component, b.vertex);
  });
  size_t shared = 0;
  const BoundaryVertex* first[2] = {nullptr, nullptr};
  for (size_t i = 0, j = 0; i < rim.size(); i = j) {
    while (j < rim.size() && rim[j].position == rim[i].position) ++j;
    if (rim[j - 1].component == rim[i].component) continue;  // (sorted by component within a position)
    shared += j - i;
    if (!first[0]) first[0] = &rim[i], first[1] = &rim[j - 1];
  }
  if (!shared) return "";
  return "; " + std::to_string(shared) + " of their boundary vertices lie at the positions of another "
         "component's (the first: vertices " + std::to_string(first[0]->vertex) + " and " +
         std::to_string(first[1]->vertex) + " at " + fmt(first[0]->position) +
         "), so pieces that touch there are laid out apart, their seams as boundaries; if they are meant to be "
         "one surface, merge them (Blender: Mesh > Clean Up > Merge by Distance)";
}
}  // namespace

SurfaceMesh intakeMesh(const MeshArrays& in, const IntakeOptions& options) {
  const size_t nv = in.vertices.size();
  const size_t nf = in.faceSizes.size();
  if (nv == 0) throw InputError("the mesh is empty: it has no vertices");
  if (nf == 0)
    throw InputError("the mesh has " + std::to_string(nv) +
                     " vertices but no faces (points or edges only): a layout needs a surface of faces");

  // Coordinates must be finite.
  for (size_t v = 0; v < nv; ++v)
    for (double c : in.vertices[v])
      if (!std::isfinite(c))
        throw InputError("vertex " + std::to_string(v) + " has a non-finite coordinate " + fmt(in.vertices[v]) +
                         ": fix or delete it");

  // Face sizes and index ranges.
  size_t total = 0;
  for (size_t f = 0; f < nf; ++f) {
    if (in.faceSizes[f] < 3)
      throw InputError("face " + std::to_string(f) + " has " + std::to_string(in.faceSizes[f]) +
                       " vertices; a face needs at least 3");
    total += size_t(in.faceSizes[f]);
  }
  if (total != in.faceIndices.size())
    throw InputError("face sizes add up to " + std::to_string(total) + " corners but " +
                     std::to_string(in.faceIndices.size()) + " face indices were given");
  std::vector<size_t> faceStart(nf + 1, 0);
  for (size_t f = 0; f < nf; ++f) faceStart[f + 1] = faceStart[f] + size_t(in.faceSizes[f]);
  for (size_t f = 0; f < nf; ++f)
    for (size_t k = faceStart[f]; k < faceStart[f + 1]; ++k) {
      int32_t v = in.faceIndices[k];
      if (v < 0 || size_t(v) >= nv)
        throw InputError("face " + std::to_string(f) + " refers to vertex " + std::to_string(v) + ", but the mesh has " +
                         std::to_string(nv) + " vertices (valid indices 0.." + std::to_string(nv - 1) + ")");
    }

  std::vector<std::string> warnings = in.readWarnings;
  std::string farFromOrigin;  // (into MeshInfo with the rest)

  // STL soups repeat every corner: merge vertices at exactly equal positions (a safe repair).
  std::vector<int32_t> canonical(nv);
  std::iota(canonical.begin(), canonical.end(), 0);
  if (in.fromStl) {
    std::map<Vec3a, int32_t> first;
    size_t merged = 0;
    for (size_t v = 0; v < nv; ++v) {
      auto [it, inserted] = first.emplace(in.vertices[v], int32_t(v));
      if (!inserted) {
        canonical[v] = it->second;
        ++merged;
      }
    }
    if (merged) warnings.push_back("merged " + std::to_string(merged) + " STL vertices at equal positions");
  }
  std::vector<int32_t> idx(in.faceIndices.size());
  for (size_t k = 0; k < idx.size(); ++k) idx[k] = canonical[in.faceIndices[k]];

  // Repeated vertices inside a face.
  for (size_t f = 0; f < nf; ++f) {
    std::vector<int32_t> vs(idx.begin() + faceStart[f], idx.begin() + faceStart[f + 1]);
    std::sort(vs.begin(), vs.end());
    auto dup = std::adjacent_find(vs.begin(), vs.end());
    if (dup != vs.end())
      throw InputError("face " + std::to_string(f) + " uses vertex " + std::to_string(*dup) +
                       " more than once: remove the degenerate face (Blender: Mesh > Clean Up > Merge by Distance)");
  }

  // Bounding box (used vertices only) for scale-relative tests.
  std::vector<char> used(nv, 0);
  for (int32_t v : idx) used[v] = 1;
  Vec3a lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (size_t v = 0; v < nv; ++v)
    if (used[v])
      for (int c = 0; c < 3; ++c) {
        lo[c] = std::min(lo[c], in.vertices[v][c]);
        hi[c] = std::max(hi[c], in.vertices[v][c]);
      }
  const double diag = norm(sub(hi, lo));
  if (!(diag > 0)) throw InputError("all " + std::to_string(nv) + " vertices are at one point: the mesh has no extent");
  // Far from the origin against its size, a double keeps few digits of the shape (at 1e12, 1e-4):
  // crossings of the split can coincide and solves lose their precision. Said (a warning; it
  // names the cause should the parameterization fail outright, pipeline.cpp).
  {
    double farthest = 0;
    for (int c = 0; c < 3; ++c) farthest = std::max({farthest, std::abs(lo[c]), std::abs(hi[c])});
    if (farthest > 1e9 * diag) {
      char text[256];
      std::snprintf(text, sizeof text,
                    "the mesh lies %.3g from the origin against a size of %.3g: a double resolves only %.2g of "
                    "its size there",
                    farthest, diag, farthest * 2.2e-16 / diag);
      farFromOrigin = text;
      warnings.push_back(farFromOrigin + ", and the layout may lose precision; move it near the origin (Blender: "
                         "Object > Set Origin > Origin to Geometry, then clear the location)");
    }
  }

  // Duplicate faces (same vertex set): sorted vertex lists, compared after sorting the faces by them.
  {
    std::vector<int32_t> sortedIdx(idx);
    for (size_t f = 0; f < nf; ++f) std::sort(sortedIdx.begin() + faceStart[f], sortedIdx.begin() + faceStart[f + 1]);
    auto vertexList = [&](size_t f) {
      return std::make_pair(sortedIdx.begin() + faceStart[f], sortedIdx.begin() + faceStart[f + 1]);
    };
    auto less = [&](size_t a, size_t b) {
      const auto [a0, a1] = vertexList(a);
      const auto [b0, b1] = vertexList(b);
      return std::lexicographical_compare(a0, a1, b0, b1) || (!std::lexicographical_compare(b0, b1, a0, a1) && a < b);
    };
    std::vector<size_t> order(nf);
    std::iota(order.begin(), order.end(), size_t(0));
    std::sort(order.begin(), order.end(), less);
    for (size_t i = 1; i < nf; ++i) {
      const auto [a0, a1] = vertexList(order[i - 1]);
      const auto [b0, b1] = vertexList(order[i]);
      if (std::equal(a0, a1, b0, b1)) {
        // Where an edge of theirs has two other faces (a flap of no volume folded onto a surface
        // edge: triangulated Suzanne), deleting one still leaves that edge non-manifold: both go.
        const size_t a = order[i - 1];
        auto facesOnEdge = [&](int32_t u, int32_t w) {
          size_t count = 0;
          for (size_t f = 0; f < nf; ++f)
            for (size_t k = faceStart[f]; k < faceStart[f + 1]; ++k) {
              const int32_t p = idx[k], q = idx[k + 1 < faceStart[f + 1] ? k + 1 : faceStart[f]];
              if ((p == u && q == w) || (p == w && q == u)) ++count;
            }
          return count;
        };
        for (size_t k = faceStart[a]; k < faceStart[a + 1]; ++k) {
          const int32_t u = idx[k], w = idx[k + 1 < faceStart[a + 1] ? k + 1 : faceStart[a]];
          if (facesOnEdge(u, w) >= 4)
            throw InputError("faces " + std::to_string(a) + " and " + std::to_string(order[i]) +
                             " are duplicates (same vertices), a flap on edge " + std::to_string(u) + "-" +
                             std::to_string(w) + ", which has two other faces: delete both");
        }
        throw InputError("faces " + std::to_string(a) + " and " + std::to_string(order[i]) +
                         " are duplicates (same vertices): delete one of them");
      }
    }
  }

  // Triangulate: quads along the shorter diagonal unless it lies outside (pure-quad meshes along 0-2
  // so quads stay recoverable), other polygons by ear clipping (polygon_triangulation.h).
  const double minArea = options.zeroAreaRelative * diag * diag;
  bool allTri = true, allQuad = true;
  for (auto s : in.faceSizes) {
    allTri = allTri && s == 3;
    allQuad = allQuad && s == 4;
  }
  // A diagonal must not coincide with an existing edge (two quads sharing opposite corners would
  // otherwise make it non-manifold), so every polygon edge and chosen diagonal is remembered.
  std::unordered_set<uint64_t> knownEdges;
  if (!allTri)
    for (size_t f = 0; f < nf; ++f)
      for (size_t k = faceStart[f]; k < faceStart[f + 1]; ++k) {
        size_t next = k + 1 == faceStart[f + 1] ? faceStart[f] : k + 1;
        knownEdges.insert(edgeKey(idx[k], idx[next]));
      }
  // A side of zero length (two corners at one point, e.g. a Boolean's coincident vertices) leaves a
  // triangle of no area however the polygon is cut: named here as what it is. (Its triangle's area
  // would be at most half this length times the diagonal, below the zero-area test's bound.)
  const double minLength = options.zeroAreaRelative * diag;
  for (size_t f = 0; f < nf; ++f)
    for (size_t k = faceStart[f]; k < faceStart[f + 1]; ++k) {
      const int32_t a = idx[k], b = idx[k + 1 == faceStart[f + 1] ? faceStart[f] : k + 1];
      if (norm(sub(in.vertices[a], in.vertices[b])) <= minLength)
        throw InputError("face " + std::to_string(f) + " has a side of zero length: its vertices " + std::to_string(a) +
                         " and " + std::to_string(b) + " are at one point " + fmt(in.vertices[a]) +
                         "; merge them (Blender: Mesh > Clean Up > Merge by Distance)");
    }
  std::vector<std::array<int32_t, 3>> tris;
  std::vector<int32_t> triFace;
  std::vector<char> quadRotated(nf, 0);
  tris.reserve(total);
  for (size_t f = 0; f < nf; ++f) {
    const int32_t* c = &idx[faceStart[f]];
    const int n = in.faceSizes[f];
    if (n == 4) {
      bool use13 = false;
      if (!allQuad) {
        use13 = norm(sub(in.vertices[c[1]], in.vertices[c[3]])) < norm(sub(in.vertices[c[0]], in.vertices[c[2]]));
      }
      // A concave quad (a dart) has one diagonal outside it, whose two triangles face opposite ways.
      // (Not in a pure-quad mesh, laid out along its quads' own uv, where either diagonal is right:
      // Dragon quad has 54 quads folded along 0-2, and cut along 1-3 its matching took 22 s, not 6.)
      auto folds = [&](int s) {
        const auto& p = in.vertices;
        return dot(cross(sub(p[c[s + 1]], p[c[s]]), sub(p[c[s + 2]], p[c[s]])),
                   cross(sub(p[c[s + 2]], p[c[s]]), sub(p[c[(s + 3) % 4]], p[c[s]]))) <= 0;
      };
      const bool fold02 = !allQuad && folds(0), fold13 = !allQuad && folds(1);
      if (fold02 != fold13)
        use13 = fold02;
      else if (knownEdges.count(edgeKey(c[use13 ? 1 : 0], c[use13 ? 3 : 2])))
        use13 = !use13;
      const int s0 = use13 ? 1 : 0;
      knownEdges.insert(edgeKey(c[s0], c[s0 + 2]));
      quadRotated[f] = char(use13);
      tris.push_back({c[s0], c[s0 + 1], c[s0 + 2]});
      tris.push_back({c[s0], c[s0 + 2], c[(s0 + 3) % 4]});
      triFace.push_back(int32_t(f));
      triFace.push_back(int32_t(f));
      continue;
    }
    if (n == 3) {
      tris.push_back({c[0], c[1], c[2]});
      triFace.push_back(int32_t(f));
      continue;
    }
    for (const auto& t : triangulatePolygon(
             in.vertices, c, n, minArea, [&](int32_t a, int32_t b) { return knownEdges.count(edgeKey(a, b)) > 0; },
             [&](int32_t a, int32_t b) { knownEdges.insert(edgeKey(a, b)); })) {
      tris.push_back(t);
      triFace.push_back(int32_t(f));
    }
  }

  // Zero-area faces (checked on the triangles: also a polygon whose corners are all in a line).
  for (size_t t = 0; t < tris.size(); ++t) {
    const auto& p = in.vertices;
    double area = 0.5 * norm(cross(sub(p[tris[t][1]], p[tris[t][0]]), sub(p[tris[t][2]], p[tris[t][0]])));
    if (area <= minArea)
      throw InputError("face " + std::to_string(triFace[t]) + " has zero area (its vertices " +
                       std::to_string(tris[t][0]) + ", " + std::to_string(tris[t][1]) + ", " +
                       std::to_string(tris[t][2]) +
                       " are collinear or coincide): dissolve it (Blender: Mesh > Clean Up > Degenerate Dissolve)");
  }

  // Edge manifoldness and orientation: each undirected edge has at most two triangles, traversed in
  // opposite directions. The triangle sides (3 per triangle) sorted by their undirected edge.
  struct Side {
    uint64_t key;
    int32_t tri, from;
  };
  std::vector<Side> sides;
  sides.reserve(tris.size() * 3);
  for (size_t t = 0; t < tris.size(); ++t)
    for (int k = 0; k < 3; ++k) sides.push_back({edgeKey(tris[t][k], tris[t][(k + 1) % 3]), int32_t(t), tris[t][k]});
  std::sort(sides.begin(), sides.end(), [](const Side& a, const Side& b) {
    return a.key < b.key || (a.key == b.key && a.tri < b.tri);
  });
  std::vector<int32_t> across(tris.size() * 3, -1);  // triangle on the other side of side 3t + k
  auto sideIndex = [&](const Side& side) {
    for (int k = 0; k < 3; ++k)
      if (tris[side.tri][k] == side.from) return size_t(side.tri) * 3 + size_t(k);
    return size_t(0);
  };
  for (size_t i = 0; i < sides.size();) {
    size_t j = i;
    while (j < sides.size() && sides[j].key == sides[i].key) ++j;
    const int32_t a = int32_t(sides[i].key >> 32), b = int32_t(sides[i].key & 0xffffffffu);
    if (j - i > 2)
      throw InputError("non-manifold edge between vertices " + std::to_string(a) + " and " + std::to_string(b) +
                       ": it is shared by " + std::to_string(j - i) + " faces (first: face " +
                       std::to_string(triFace[sides[i].tri]) +
                       "); a surface edge can have at most 2. Split it (Blender: Edge Split) or delete the extra faces");
    if (j - i == 2) {
      if (sides[i].from == sides[i + 1].from)
        throw InputError("faces " + std::to_string(triFace[sides[i].tri]) + " and " +
                         std::to_string(triFace[sides[i + 1].tri]) +
                         " are oriented inconsistently across the edge between vertices " + std::to_string(a) + " and " +
                         std::to_string(b) +
                         " (or the surface is not orientable): recalculate normals (Blender: Mesh > Normals > "
                         "Recalculate Outside)");
      across[sideIndex(sides[i])] = sides[i + 1].tri;
      across[sideIndex(sides[i + 1])] = sides[i].tri;
    }
    i = j;
  }
  sides = {};

  // Vertex manifoldness: the triangles around each vertex must form a single fan.
  {
    std::vector<int32_t> starStart(nv + 1, 0);
    for (const auto& tri : tris)
      for (int32_t v : tri) ++starStart[size_t(v) + 1];
    std::partial_sum(starStart.begin(), starStart.end(), starStart.begin());
    std::vector<int32_t> starTris(tris.size() * 3);
    {
      std::vector<int32_t> fill(starStart.begin(), starStart.end() - 1);
      for (size_t t = 0; t < tris.size(); ++t)
        for (int32_t v : tris[t]) starTris[fill[v]++] = int32_t(t);
    }
    for (size_t v = 0; v < nv; ++v) {
      const int32_t* star = starTris.data() + starStart[v];
      const int n = starStart[v + 1] - starStart[v];
      if (n < 2) continue;
      auto position = [&](int32_t t) { return int(std::find(star, star + n, t) - star); };
      UnionFind fans{size_t(n)};
      for (int i = 0; i < n; ++i) {
        const auto& tri = tris[star[i]];
        for (int k = 0; k < 3; ++k) {
          if (tri[k] != int32_t(v) && tri[(k + 1) % 3] != int32_t(v)) continue;
          const int32_t other = across[size_t(star[i]) * 3 + size_t(k)];
          if (other >= 0) fans.unite(i, position(other));
        }
      }
      int groups = 0;
      for (int i = 0; i < n; ++i) groups += fans.find(i) == i;
      if (groups > 1)
        throw InputError("non-manifold vertex " + std::to_string(v) + " at " + fmt(in.vertices[v]) + ": it joins " +
                         std::to_string(groups) +
                         " separate fans of faces (a 'bowtie'); split it (Blender: Rip or Edge Split) or delete faces");
    }
  }

  // Drop unused vertices (a safe repair) and build the OpenMesh triangle mesh.
  SurfaceMesh out;
  out.inputToVertex.assign(nv, -1);
  size_t unused = 0;
  for (size_t v = 0; v < nv; ++v) {
    if (!used[v]) {
      if (canonical[v] == int32_t(v)) ++unused;
      continue;
    }
    out.inputToVertex[v] = int32_t(out.vertexToInput.size());
    out.vertexToInput.push_back(int32_t(v));
    const auto& p = in.vertices[v];
    out.mesh.add_vertex(Vec3d(p[0], p[1], p[2]));
  }
  for (size_t v = 0; v < nv; ++v) out.inputToVertex[v] = out.inputToVertex[canonical[v]];
  if (unused) warnings.push_back("dropped " + std::to_string(unused) + " unused vertices");
  for (size_t t = 0; t < tris.size(); ++t) {
    std::vector<VertexHandle> vh;
    for (int k = 0; k < 3; ++k) vh.push_back(VertexHandle(out.inputToVertex[tris[t][k]]));
    if (!out.mesh.add_face(vh).is_valid())
      throw InputError("face " + std::to_string(triFace[t]) + " could not be added to the mesh (a topological defect)");
  }
  out.triangleToInputFace = std::move(triFace);
  if (allQuad) {
    out.quads.resize(nf);
    for (size_t f = 0; f < nf; ++f)
      for (int k = 0; k < 4; ++k)
        out.quads[f][k] = out.inputToVertex[idx[faceStart[f] + (k + quadRotated[f]) % 4]];
  }

  // A boundary vertex whose two rim edges leave it in the same direction: the tip of a crack of zero
  // width (a vertex duplicated for one face, a seam split without being moved apart). The rim turns
  // there by a half turn, and the corners beside it can be exactly between two quarter turns.
  // Mostly laid out as a boundary; a cube with one inside a face failed in the parameterization
  // ("inconsistent combing"), which then names the crack (pipeline.cpp).
  size_t crackTips = 0;
  for (auto v : out.mesh.vertices()) {
    if (!out.mesh.is_boundary(v)) continue;
    const auto leaving = out.mesh.halfedge_handle(v);  // the boundary halfedge leaving v
    if (!out.mesh.is_boundary(leaving)) continue;
    const auto next = out.mesh.to_vertex_handle(leaving);
    const auto prev = out.mesh.from_vertex_handle(out.mesh.prev_halfedge_handle(leaving));
    auto at = [&](OpenMesh::VertexHandle w) { return in.vertices[size_t(out.vertexToInput[size_t(w.idx())])]; };
    const Vec3a a = sub(at(next), at(v)), b = sub(at(prev), at(v)), c = cross(a, b);
    if (!(c[0] == 0 && c[1] == 0 && c[2] == 0 && a[0] * b[0] + a[1] * b[1] + a[2] * b[2] > 0)) continue;
    if (crackTips++ == 0)
      out.info.zeroWidthCrack = "boundary vertex " + std::to_string(out.vertexToInput[size_t(v.idx())]) + " at " +
                                fmt(at(v)) + " is the tip of a crack of zero width (its rim edges to vertices " +
                                std::to_string(out.vertexToInput[size_t(prev.idx())]) + " and " +
                                std::to_string(out.vertexToInput[size_t(next.idx())]) +
                                " leave it in the same direction";
  }
  if (crackTips > 0) {
    out.info.zeroWidthCrack += crackTips > 1 ? "; " + std::to_string(crackTips) + " such tips)" : std::string(")");
    warnings.push_back(out.info.zeroWidthCrack +
                       ": the layout takes the crack as a boundary; if it is not meant to be one, merge its vertices "
                       "(Blender: Mesh > Clean Up > Merge by Distance)");
  }

  out.info.farFromOrigin = farFromOrigin;

  // Statistics.
  MeshInfo& info = out.info;
  info.inputVertices = nv;
  info.vertices = out.mesh.n_vertices();
  info.faces = nf;
  info.triangles = out.mesh.n_faces();
  info.faceType = allTri ? FaceType::Triangle : (allQuad ? FaceType::Quad : FaceType::Mixed);
  info.bboxDiagonal = diag;
  // Edges of the polygon mesh: triangulating an n-gon adds n-3 diagonals.
  size_t diagonals = 0;
  for (auto s : in.faceSizes) diagonals += size_t(s - 3);
  const size_t polyEdges = out.mesh.n_edges() - diagonals;
  info.edges = polyEdges;
  info.eulerCharacteristic = long(info.vertices) - long(polyEdges) + long(nf);

  UnionFind comps(out.mesh.n_faces());
  for (auto e : out.mesh.edges())
    if (!e.is_boundary()) comps.unite(e.h0().face().idx(), e.h1().face().idx());
  out.componentOfFace.assign(out.mesh.n_faces(), -1);
  std::vector<int> compId(out.mesh.n_faces(), -1);
  for (size_t f = 0; f < out.mesh.n_faces(); ++f) {
    int root = comps.find(int(f));
    if (compId[root] < 0) compId[root] = int(info.components++);
    out.componentOfFace[f] = compId[root];
  }
  // Per component: chi and boundary loops, for the genus.
  std::vector<long> compV(info.components, 0), compE(info.components, 0), compF(info.components, 0),
      compB(info.components, 0);
  {  // polygons per component; their triangulation diagonals are not polygon edges
    std::vector<char> counted(nf, 0);
    for (size_t t = 0; t < out.mesh.n_faces(); ++t)
      if (!counted[out.triangleToInputFace[t]]) {
        counted[out.triangleToInputFace[t]] = 1;
        compF[out.componentOfFace[t]] += 1;
        compE[out.componentOfFace[t]] -= in.faceSizes[out.triangleToInputFace[t]] - 3;
      }
  }
  for (auto e : out.mesh.edges()) {
    auto h = e.h0().is_boundary() ? e.h1() : e.h0();
    ++compE[out.componentOfFace[h.face().idx()]];
    if (e.is_boundary()) ++info.boundaryEdges;
  }
  for (auto v : out.mesh.vertices()) {
    auto h = v.halfedge();
    if (h.is_valid()) {
      auto f = h.face().is_valid() ? h.face() : h.opp().face();
      ++compV[out.componentOfFace[f.idx()]];
    }
  }
  std::vector<char> visited(out.mesh.n_halfedges(), 0);
  for (auto h : out.mesh.halfedges()) {
    if (!h.is_boundary() || visited[h.idx()]) continue;
    auto c = out.componentOfFace[h.opp().face().idx()];
    ++compB[c];
    ++info.boundaryLoops;
    auto cur = h;
    do {
      visited[cur.idx()] = 1;
      cur = cur.next();
    } while (cur != h);
  }
  for (size_t c = 0; c < info.components; ++c) {
    long chi = compV[c] - compE[c] + compF[c];
    info.genus += (2 - compB[c] - chi) / 2;
  }
  rejectCollapsedComponents(out, compB, info.components);
  if (info.components > 1)
    warnings.push_back("the mesh has " + std::to_string(info.components) +
                       " connected components; each is laid out on its own" + unjoinedPieces(out));
  info.warnings = std::move(warnings);
  return out;
}

std::vector<int> sharpEdgesToMeshEdges(const SurfaceMesh& surface, const std::vector<VertexPair>& pairs) {
  std::vector<int> edges;
  edges.reserve(pairs.size());
  const auto& mesh = surface.mesh;
  const auto nInput = surface.inputToVertex.size();
  for (size_t i = 0; i < pairs.size(); ++i) {
    auto [a, b] = pairs[i];
    auto describe = [&] {
      return "sharp edge " + std::to_string(i) + " (" + std::to_string(a) + ", " + std::to_string(b) + ")";
    };
    if (a < 0 || b < 0 || size_t(a) >= nInput || size_t(b) >= nInput)
      throw InputError(describe() + " refers to a vertex outside 0.." + std::to_string(nInput - 1));
    int va = surface.inputToVertex[a], vb = surface.inputToVertex[b];
    if (va < 0 || vb < 0) throw InputError(describe() + " refers to a vertex that no face uses");
    auto h = mesh.find_halfedge(VertexHandle(va), VertexHandle(vb));
    if (!h.is_valid()) throw InputError(describe() + " is not an edge of the mesh");
    edges.push_back(mesh.edge_handle(h).idx());
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

namespace {
/// Calls `parse(line, lineNo)` for every line of a text file with its "#" comment removed and
/// something left on it. Throws InputError when the file cannot be opened.
template <class Parse>
void forEachDataLine(const std::string& path, const char* what, const Parse& parse) {
  std::ifstream in(path);
  if (!in) throw InputError(std::string("cannot open ") + what + " file '" + path + "'");
  std::string line;
  size_t lineNo = 0;
  while (std::getline(in, line)) {
    ++lineNo;
    auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    parse(line, lineNo);
  }
}
}  // namespace

std::vector<VertexPair> readSharpEdgeFile(const std::string& path) {
  std::vector<VertexPair> pairs;
  forEachDataLine(path, "sharp-edge", [&](const std::string& line, size_t lineNo) {
    std::istringstream s(line);
    long a, b;
    std::string rest;
    if (!(s >> a) || !(s >> b) || (s >> rest) || a < 0 || b < 0 || a > INT32_MAX || b > INT32_MAX)
      throw InputError("sharp-edge file '" + path + "' line " + std::to_string(lineNo) +
                       ": expected two non-negative vertex indices");
    pairs.push_back({int32_t(a), int32_t(b)});
  });
  return pairs;
}

std::vector<std::array<double, 3>> readDirectionFile(const std::string& path) {
  std::vector<std::array<double, 3>> directions;
  forEachDataLine(path, "field", [&](const std::string& line, size_t lineNo) {
    std::istringstream s(line);
    std::array<double, 3> d{};
    std::string rest;
    if (!(s >> d[0] >> d[1] >> d[2]) || (s >> rest) || !std::isfinite(d[0]) || !std::isfinite(d[1]) ||
        !std::isfinite(d[2]))
      throw InputError("field file '" + path + "' line " + std::to_string(lineNo) +
                       ": expected three finite numbers (a direction of the cross)");
    directions.push_back(d);
  });
  return directions;
}

}  // namespace quadmatch
