#include "bimloc/model/mesh_io.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace bimloc::model {
namespace {

std::string fixture(const std::string& name) { return std::string(BIMLOC_TEST_DATA_DIR) + "/mesh/" + name; }

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Sum of polygon areas: half the length of the sum of edge cross products (exact for planar polygons).
double surface_area(const Mesh& m) {
  double area = 0;
  for (const auto& f : m.faces) {
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < f.size(); ++i) n += m.vertices[f[i]].cross(m.vertices[f[(i + 1) % f.size()]]);
    area += 0.5 * n.norm();
  }
  return area;
}

// Signed volume by the divergence theorem: +1 for a unit cube whose faces turn counter-clockwise
// seen from outside, -1 if they were reversed.
double signed_volume(const Mesh& m) {
  double v = 0;
  for (const auto& f : m.faces)
    for (std::size_t i = 1; i + 1 < f.size(); ++i)
      v += m.vertices[f[0]].dot(m.vertices[f[i]].cross(m.vertices[f[i + 1]])) / 6.0;
  return v;
}

// The cube's corners in the order the OBJ, OFF and PLY fixtures write them.
const std::vector<Eigen::Vector3d>& cube_corners() {
  static const std::vector<Eigen::Vector3d> v = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                                                 {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  return v;
}

const std::vector<std::vector<std::uint32_t>> kCubeQuads = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                                            {3, 7, 6, 2}, {0, 4, 7, 3}, {1, 2, 6, 5}};

std::vector<std::vector<std::uint32_t>> cube_triangles() {
  std::vector<std::vector<std::uint32_t>> t;
  for (const auto& q : kCubeQuads) {
    t.push_back({q[0], q[1], q[2]});
    t.push_back({q[0], q[2], q[3]});
  }
  return t;
}

void expect_cube_corners(const Mesh& m) {
  ASSERT_EQ(m.vertices.size(), 8u);
  for (std::size_t i = 0; i < 8; ++i) EXPECT_EQ(m.vertices[i], cube_corners()[i]) << "vertex " << i;
}

void expect_unit_cube_surface(const Mesh& m) {
  EXPECT_NEAR(surface_area(m), 6.0, 1e-12);
  EXPECT_NEAR(signed_volume(m), 1.0, 1e-12);
}

MeshReadResult read_ok(const std::string& name) {
  MeshReadResult r = read_mesh(fixture(name));
  EXPECT_TRUE(r.ok()) << r.reason;
  return r;
}

MeshReadResult parse(std::string_view text, MeshFormat f) { return parse_mesh(text, f, "mem"); }

// Error expected with "mem:LINE:" in front and `what` somewhere in the message.
void expect_error(std::string_view text, MeshFormat f, int line, const std::string& what) {
  const MeshReadResult r = parse(text, f);
  ASSERT_FALSE(r.ok()) << "no error for:\n" << text;
  EXPECT_EQ(r.reason.rfind("mem:" + std::to_string(line) + ": ", 0), 0u) << r.reason;
  EXPECT_NE(r.reason.find(what), std::string::npos) << r.reason;
  EXPECT_TRUE(r.mesh.vertices.empty() && r.mesh.faces.empty());
}

// ----------------------------------------------------------------------------------- good fixtures

TEST(MeshIo, ObjCubeQuadsWithAllEntryFormsAndNegativeIndices) {
  const MeshReadResult r = read_ok("cube.obj");
  expect_cube_corners(r.mesh);
  EXPECT_EQ(r.mesh.faces, kCubeQuads);  // the last face is written with negative indices
  expect_unit_cube_surface(r.mesh);
}

TEST(MeshIo, OffCubeTrianglesWithColoursAndComments) {
  const MeshReadResult r = read_ok("cube.off");
  expect_cube_corners(r.mesh);
  EXPECT_EQ(r.mesh.faces, cube_triangles());
  expect_unit_cube_surface(r.mesh);
}

TEST(MeshIo, AsciiPlyCubeSkipsOtherPropertiesAndElements) {
  const MeshReadResult r = read_ok("cube_ascii.ply");
  expect_cube_corners(r.mesh);
  EXPECT_EQ(r.mesh.faces, kCubeQuads);
  expect_unit_cube_surface(r.mesh);
}

TEST(MeshIo, BinaryLittleEndianPlyCube) {
  const MeshReadResult r = read_ok("cube_binary_le.ply");
  expect_cube_corners(r.mesh);
  EXPECT_EQ(r.mesh.faces, cube_triangles());
  expect_unit_cube_surface(r.mesh);
}

TEST(MeshIo, BinaryBigEndianPlyCube) {
  const MeshReadResult r = read_ok("cube_binary_be.ply");
  expect_cube_corners(r.mesh);
  EXPECT_EQ(r.mesh.faces, kCubeQuads);
  expect_unit_cube_surface(r.mesh);
}

void expect_stl_cube(const Mesh& m) {
  // STL keeps 3 unmerged vertices per facet.
  ASSERT_EQ(m.faces.size(), 12u);
  ASSERT_EQ(m.vertices.size(), 36u);
  for (std::uint32_t i = 0; i < 12; ++i)
    EXPECT_EQ(m.faces[i], (std::vector<std::uint32_t>{3 * i, 3 * i + 1, 3 * i + 2}));
  for (const auto& v : m.vertices) EXPECT_TRUE((v.array() == 0 || v.array() == 1).all()) << v.transpose();
  EXPECT_EQ(m.vertices[1], Eigen::Vector3d(0, 1, 0));
  expect_unit_cube_surface(m);
}

TEST(MeshIo, AsciiStlCube) { expect_stl_cube(read_ok("cube_ascii.stl").mesh); }

TEST(MeshIo, BinaryStlCubeWhoseHeaderStartsWithSolid) {
  ASSERT_EQ(slurp(fixture("cube_binary.stl")).rfind("solid", 0), 0u);
  expect_stl_cube(read_ok("cube_binary.stl").mesh);
}

TEST(MeshIo, ExtensionIsCaseInsensitive) {
  EXPECT_TRUE(is_supported_mesh_extension("a/b/Chair.OBJ"));
  EXPECT_TRUE(is_supported_mesh_extension("x.Off"));
  EXPECT_TRUE(is_supported_mesh_extension("x.ply"));
  EXPECT_TRUE(is_supported_mesh_extension("C:\\lib\\table.StL"));
  EXPECT_FALSE(is_supported_mesh_extension("x.obj.gz"));
  EXPECT_FALSE(is_supported_mesh_extension("dir.obj/file"));
  EXPECT_FALSE(is_supported_mesh_extension("obj"));
  EXPECT_FALSE(is_supported_mesh_extension(""));
  EXPECT_EQ(mesh_format_from_path("m.PLY"), MeshFormat::Ply);
}

// ---------------------------------------------------------------------------------- bad fixtures

TEST(MeshIo, UnsupportedExtensionRejected) {
  const MeshReadResult r = read_mesh("lib/model.xyz");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.reason, "lib/model.xyz:0: unsupported library object format '.xyz' (supported: OBJ, OFF, PLY, STL)");
  EXPECT_FALSE(read_mesh("lib/model").ok());
}

TEST(MeshIo, MissingFileNamesThePath) {
  const std::string path = fixture("does_not_exist.obj");
  const MeshReadResult r = read_mesh(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.reason.rfind(path + ":0: ", 0), 0u) << r.reason;
}

TEST(MeshIo, TruncatedBinaryStl) {
  const MeshReadResult r = read_mesh(fixture("truncated.stl"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.reason.find("truncated.stl:0: "), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("12 triangles"), std::string::npos) << r.reason;
  EXPECT_TRUE(r.mesh.vertices.empty());
}

TEST(MeshIo, ObjIndexOutOfRangeNamesFileAndLine) {
  const MeshReadResult r = read_mesh(fixture("bad_index.obj"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.reason.find("bad_index.obj:14: "), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("vertex index 9 out of range (8 vertices)"), std::string::npos) << r.reason;
}

TEST(MeshIo, PlyUnknownFormatNamesFileAndLine) {
  const MeshReadResult r = read_mesh(fixture("unknown_format.ply"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.reason.find("unknown_format.ply:2: "), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("binary_middle_endian"), std::string::npos) << r.reason;
}

// ------------------------------------------------------------------------------- in-memory cases

constexpr const char* kObjTriangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";

TEST(MeshIo, ObjErrors) {
  expect_error(std::string(kObjTriangle) + "f 1 2\n", MeshFormat::Obj, 4, "at least 3");
  expect_error(std::string(kObjTriangle) + "f 0 1 2\n", MeshFormat::Obj, 4, "index 0");
  expect_error(std::string(kObjTriangle) + "\nf -4 -2 -1\n", MeshFormat::Obj, 5, "before the first vertex");
  expect_error(std::string(kObjTriangle) + "f 1 2 x/1\n", MeshFormat::Obj, 4, "invalid face vertex");
  expect_error(std::string(kObjTriangle) + "f 1 2 99999999999\n", MeshFormat::Obj, 4, "out of range");
  expect_error("v 0 0\n", MeshFormat::Obj, 1, "fewer than 3");
  expect_error("# c\nv 0 nan 0\n", MeshFormat::Obj, 2, "non-finite");
  expect_error("v 0 1e999 0\n", MeshFormat::Obj, 1, "invalid coordinate");
  expect_error("v 0 0 0,5\n", MeshFormat::Obj, 1, "invalid coordinate");
}

TEST(MeshIo, ObjForwardReferenceAndCrlf) {
  // A face may use a vertex written after it; CRLF line ends and '+' signs are accepted.
  const MeshReadResult r = parse("v 0 0 0\r\nf 1 2 3\r\nv +1 0 0\r\nv 0 1.5e0 0\r\n", MeshFormat::Obj);
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_EQ(r.mesh.faces, (std::vector<std::vector<std::uint32_t>>{{0, 1, 2}}));
  EXPECT_EQ(r.mesh.vertices[2], Eigen::Vector3d(0, 1.5, 0));
}

TEST(MeshIo, OffVariants) {
  // COFF: RGBA after x y z; NOFF: a normal; counts glued to the keyword as some datasets write it.
  const MeshReadResult c =
      parse("COFF\n3 1 0\n0 0 0 1 2 3 4\n1 0 0 1 2 3 4\n0 1 0 1 2 3 4\n3 0 1 2\n", MeshFormat::Off);
  ASSERT_TRUE(c.ok()) << c.reason;
  EXPECT_EQ(c.mesh.vertices[1], Eigen::Vector3d(1, 0, 0));
  const MeshReadResult n = parse("NOFF 3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n", MeshFormat::Off);
  ASSERT_TRUE(n.ok()) << n.reason;
  EXPECT_EQ(n.mesh.faces.size(), 1u);
  const MeshReadResult g = parse("OFF3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", MeshFormat::Off);
  ASSERT_TRUE(g.ok()) << g.reason;
  EXPECT_NEAR(surface_area(g.mesh), 0.5, 1e-15);
}

TEST(MeshIo, OffErrors) {
  const std::string head = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n";
  expect_error(head + "2 0 1\n", MeshFormat::Off, 6, "at least 3");
  expect_error(head + "3 0 1 3\n", MeshFormat::Off, 6, "out of range");
  expect_error(head + "3 0 1\n", MeshFormat::Off, 6, "lists 2");
  expect_error(head + "3 0 1 -1\n", MeshFormat::Off, 6, "out of range");
  expect_error(head, MeshFormat::Off, 5, "0 of 1 faces");
  expect_error("OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n", MeshFormat::Off, 4, "fewer than 3");
  expect_error("OFF\n4000000000 4000000000 0\n0 0 0\n", MeshFormat::Off, 2, "cannot fit");
  expect_error("OFF\n3\n", MeshFormat::Off, 2, "counts");
  expect_error("PLY\n", MeshFormat::Off, 1, "not an OFF file");
  expect_error("4OFF\n", MeshFormat::Off, 1, "dimensions");
  expect_error("OFF BINARY\n", MeshFormat::Off, 1, "binary OFF");
  expect_error("", MeshFormat::Off, 0, "empty");
}

TEST(MeshIo, PlyIntegerCoordinatesAndVertexIndexName) {
  const MeshReadResult r = parse(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty int16 x\nproperty short y\nproperty uint8 z\n"
      "element face 1\nproperty list uint8 uint32 vertex_index\nend_header\n-2 0 0\n2 0 0\n0 3 255\n3 0 1 2\n",
      MeshFormat::Ply);
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_EQ(r.mesh.vertices[0], Eigen::Vector3d(-2, 0, 0));
  EXPECT_EQ(r.mesh.vertices[2], Eigen::Vector3d(0, 3, 255));
}

constexpr const char* kPlyHead =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\nend_header\n";  // 9 lines

TEST(MeshIo, PlyAsciiErrors) {
  expect_error(
      "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\n"
      "element vertex 0\n",
      MeshFormat::Ply, 7, "second 'vertex'");
  const std::string verts = std::string(kPlyHead) + "0 0 0\n1 0 0\n0 1 0\n";  // lines 10-12
  expect_error(verts + "3 0 1 7\n", MeshFormat::Ply, 13, "out of range");
  expect_error(verts + "2 0 1\n", MeshFormat::Ply, 13, "at least 3");
  expect_error(verts + "3 0 1\n", MeshFormat::Ply, 13, "end of file");
  expect_error(std::string(kPlyHead) + "0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n", MeshFormat::Ply, 11, "non-finite");
  expect_error(std::string(kPlyHead) + "0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n", MeshFormat::Ply, 11, "invalid number");
  // Too few values for the announced vertices: caught by the size check on the element line.
  expect_error(std::string(kPlyHead) + "0 0 0\n1 0 0\n", MeshFormat::Ply, 3, "cannot fit");
  expect_error("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nend_header\n",
               MeshFormat::Ply, 3, "no property z");
  expect_error(
      "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 0\nproperty list uchar float vertex_indices\nend_header\n",
      MeshFormat::Ply, 7, "integer type");
  expect_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\n", MeshFormat::Ply, 4,
               "unknown property type");
  expect_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", MeshFormat::Ply, 4, "end_header");
  expect_error("ply\nformat ascii 2.0\n", MeshFormat::Ply, 2, "version");
  expect_error("plyx\n", MeshFormat::Ply, 1, "not a PLY file");
  expect_error(
      "ply\nformat ascii 1.0\nelement vertex 99999999999\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n0 0 0\n",
      MeshFormat::Ply, 3, "cannot fit");
}

std::string binary_ply_header(std::uint64_t nv, std::uint64_t nf) {
  return "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(nv) +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::to_string(nf) +
         "\nproperty list uchar int vertex_indices\nend_header\n";
}

TEST(MeshIo, PlyBinaryErrors) {
  // Huge counts with no data behind them: rejected before any memory is reserved.
  expect_error(binary_ply_header(4000000000ull, 0) + std::string(12, '\0'), MeshFormat::Ply, 3, "cannot fit");
  expect_error(binary_ply_header(1, 18446744073709551615ull) + std::string(12, '\0'), MeshFormat::Ply, 7, "cannot fit");
  // One vertex, then a face announcing 255 indices of which only a few bytes exist.
  expect_error(binary_ply_header(1, 1) + std::string(12, '\0') + "\xff" + std::string(8, '\0'), MeshFormat::Ply, 0,
               "face 0: list length 255");
  // A face whose indices are present but point past the single vertex.
  std::string bad = binary_ply_header(1, 1) + std::string(12, '\0') + "\x03";
  for (int i : {0, 0, 5}) bad += std::string{static_cast<char>(i), 0, 0, 0};
  expect_error(bad, MeshFormat::Ply, 0, "face 0: vertex index 5 out of range (1 vertices)");
  // Vertex coordinates cut off in the middle: the element cannot hold its minimal size.
  expect_error(binary_ply_header(1, 0) + std::string(7, '\0'), MeshFormat::Ply, 3, "cannot fit");
  // Face indices cut off in the middle of the third index.
  expect_error(binary_ply_header(1, 1) + std::string(12, '\0') + "\x03" + std::string(10, '\0'), MeshFormat::Ply, 0,
               "end of file in PLY data at byte");
  // NaN coordinate.
  std::string nan = binary_ply_header(1, 0) + std::string(8, '\0') + std::string{0, 0, '\xc0', '\x7f'};
  expect_error(nan, MeshFormat::Ply, 0, "vertex 0: non-finite");
}

TEST(MeshIo, StlAsciiErrors) {
  const std::string facet = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n";
  expect_error(facet, MeshFormat::Stl, 5, "end of file");
  expect_error(facet + "vertex 0 1 0\nendfacet\n", MeshFormat::Stl, 7, "expected 'endloop'");
  expect_error(facet + "vertex 0 1\nendloop\n", MeshFormat::Stl, 7, "invalid coordinate");
  expect_error("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 nan\n", MeshFormat::Stl, 4, "non-finite");
  expect_error("solid t\nbanana\n", MeshFormat::Stl, 2, "expected 'facet'");
  expect_error("hello", MeshFormat::Stl, 0, "not an ASCII STL");
  // Starts with "solid" but holds binary data of the wrong size: reported as a binary STL.
  std::string bin = "solid but binary";
  bin.resize(80, ' ');
  bin += std::string{2, 0, 0, 0};
  bin += std::string(60, '\0');
  expect_error(bin, MeshFormat::Stl, 0, "truncated");
  // Upper case keywords and an empty solid are fine.
  const MeshReadResult r = parse(
      "SOLID T\nFACET NORMAL 0 0 1\nOUTER LOOP\nVERTEX 0 0 0\nVERTEX 1 0 0\nVERTEX 0 1 0\nENDLOOP\nENDFACET\n"
      "ENDSOLID T\nsolid empty\nendsolid empty\n",
      MeshFormat::Stl);
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_EQ(r.mesh.vertices.size(), 3u);
}

TEST(MeshIo, EmptyBinaryStlIsAnEmptyMesh) {
  std::string s(80, ' ');
  s += std::string(4, '\0');
  const MeshReadResult r = parse(s, MeshFormat::Stl);
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_TRUE(r.mesh.faces.empty());
}

// ------------------------------------------------------------------------------------ robustness

struct FixtureFile {
  const char* name;
  MeshFormat format;
};

const FixtureFile kFixtures[] = {
    {"cube.obj", MeshFormat::Obj},           {"cube.off", MeshFormat::Off},
    {"cube_ascii.ply", MeshFormat::Ply},     {"cube_binary_le.ply", MeshFormat::Ply},
    {"cube_binary_be.ply", MeshFormat::Ply}, {"cube_ascii.stl", MeshFormat::Stl},
    {"cube_binary.stl", MeshFormat::Stl},
};

// Every result is either a mesh whose indices are valid or an error naming the input.
void expect_consistent(const MeshReadResult& r) {
  if (!r.ok()) {
    EXPECT_EQ(r.reason.rfind("mem:", 0), 0u) << r.reason;
    return;
  }
  for (const auto& v : r.mesh.vertices) EXPECT_TRUE(v.allFinite());
  for (const auto& f : r.mesh.faces) {
    EXPECT_GE(f.size(), 3u);
    for (std::uint32_t i : f) EXPECT_LT(i, r.mesh.vertices.size());
  }
}

TEST(MeshIo, EveryTruncationIsHandled) {
  for (const FixtureFile& f : kFixtures) {
    const std::string bytes = slurp(fixture(f.name));
    ASSERT_FALSE(bytes.empty()) << f.name;
    for (std::size_t n = 0; n < bytes.size(); ++n) {
      // A copy of exactly n bytes so a read past the end is visible to sanitizers.
      const std::string cut = bytes.substr(0, n);
      expect_consistent(parse(cut, f.format));
    }
  }
}

TEST(MeshIo, EveryByteMutationIsHandled) {
  const char replacements[] = {'\0', '\xff', '\x7f', '9', '-', '\n', ' ', '/'};
  for (const FixtureFile& f : kFixtures) {
    std::string bytes = slurp(fixture(f.name));
    for (std::size_t i = 0; i < bytes.size(); ++i) {
      const char keep = bytes[i];
      for (char c : replacements) {
        bytes[i] = c;
        expect_consistent(parse(bytes, f.format));
      }
      bytes[i] = keep;
    }
  }
}

}  // namespace
}  // namespace bimloc::model
