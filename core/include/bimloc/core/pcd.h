// PCD v0.7 (PCL's point cloud format): the one reader and writer of bimloc. The reader takes DATA
// ascii, binary and binary_compressed (LZF, fields stored column by column) and hands back every
// point as one little-endian record in the binary layout, whatever the file held; readers of
// particular clouds (labelled model clouds, ToF frames, registration frames) pick their fields from
// it. Sizes in the header are checked against the file before memory is committed.
// Errors throw std::runtime_error("PATH: what is wrong").
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "bimloc/core/limits.h"

namespace bimloc::core {

struct PcdField {
  std::string name;
  int size = 4;            // bytes per element: 1, 2, 4 or 8
  char type = 'F';         // F float, I signed integer, U unsigned integer
  int count = 1;           // elements
  std::size_t offset = 0;  // bytes into a point's record
  std::size_t column = 0;  // first value of this field on an ascii line
};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::uint64_t width = 0, height = 1, points = 0;
  std::string data = "binary";  // ascii, binary or binary_compressed
  std::size_t record_bytes = 0;
  std::size_t values_per_point = 0;

  // Index of the field, -1 when absent.
  int find(std::string_view name) const;
  bool organized() const { return height > 1; }
};

// A header from its fields: offsets, record size, WIDTH = points and HEIGHT 1 unless set.
PcdHeader make_pcd_header(std::vector<PcdField> fields, std::uint64_t width, std::uint64_t height = 1);
// The header text, up to and including the DATA line.
std::string pcd_header_text(const PcdHeader& header);

struct PcdCloud {
  PcdHeader header;
  std::vector<unsigned char> records;  // header.points × header.record_bytes

  std::size_t size() const { return header.points; }
  const unsigned char* record(std::size_t point) const { return records.data() + point * header.record_bytes; }
  // Element `element` of `field` of a point as a double, whatever its stored type.
  double value(std::size_t point, const PcdField& field, int element = 0) const;
};

struct PcdLimits {
  std::uint64_t max_points = input_limits().max_points;
  std::uint64_t max_record_bytes = 1 << 16;
};

PcdCloud read_pcd(const std::string& path, const PcdLimits& limits = {});
PcdCloud parse_pcd(std::string_view bytes, const std::string& path, const PcdLimits& limits = {});

// Header + records (header.points × header.record_bytes, binary layout), atomically.
void write_pcd(const std::string& path, const PcdHeader& header, std::string_view records);

}  // namespace bimloc::core
