// libFuzzer entry for the reference-image database reader (SQLite): the bytes are written to a file
// and read back; a database must read or fail with std::runtime_error, whatever its tables, counts
// and blobs declare.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "bimloc/survey/images/images.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/bimloc_fuzz_image_db_" + std::to_string(::getpid()) + ".sqlite";
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    const auto db = bimloc::survey::read_image_database(path);
    (void)db;
  } catch (const std::runtime_error&) {
  }
  std::remove(path.c_str());
  return 0;
}
