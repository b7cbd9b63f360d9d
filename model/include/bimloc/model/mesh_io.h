// Mesh files referenced by CityGML ImplicitGeometry/libraryObject: OBJ, OFF, PLY and STL.
//
// Only what a library object needs is read: vertex positions and polygons. Normals, texture
// coordinates, colours and materials are skipped. Faces keep the vertex order of the file
// (counter-clockwise seen from outside by the usual convention); nothing is triangulated, merged or
// re-oriented, except that STL has no shared vertices, so an STL mesh has 3 vertices per facet
// (36 for a cube), left unmerged on purpose.
//
// The readers take untrusted input (they are fuzzed): every count is checked against the bytes left
// before memory is reserved, every index against the vertex count, every coordinate for finiteness.
// An unreadable file gives an error, never a partial mesh.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace bimloc::model {

struct Mesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::vector<std::uint32_t>> faces;  // polygons, indices into vertices, counter-clockwise as in the file
};

struct MeshReadResult {
  Mesh mesh;           // empty when reason is set
  std::string reason;  // empty on success; otherwise "PATH:LINE: what is wrong" (line 0 when not line based)
  bool ok() const { return reason.empty(); }
};

enum class MeshFormat : std::uint8_t { Obj, Off, Ply, Stl };

// Format from the file extension, case-insensitive: .obj .off .ply .stl.
std::optional<MeshFormat> mesh_format_from_path(std::string_view path);
bool is_supported_mesh_extension(std::string_view path);

// Reads a file; the format is chosen by extension. Other extensions give the error
// "unsupported library object format '.xyz' (supported: OBJ, OFF, PLY, STL)".
// Files above 1 GiB are refused (a library object is a small mesh).
MeshReadResult read_mesh(const std::string& path);

// Parses bytes already in memory (what read_mesh does after reading the file; the fuzz entry point).
// `name` stands for the path in error messages.
MeshReadResult parse_mesh(std::string_view bytes, MeshFormat format, std::string_view name);

}  // namespace bimloc::model
