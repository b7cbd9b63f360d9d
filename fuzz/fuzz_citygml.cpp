// libFuzzer entry: any byte string must either read or fail with ReadError, never crash, hang or leak.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "bimloc/model/citygml_reader.h"
#include "bimloc/model/summary.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  bimloc::model::ReadOptions options;
  options.geodetic = false;  // PROJ's database lookups are PROJ's to fuzz, and slow
  try {
    const auto b = bimloc::model::read_citygml_buffer(std::string_view(reinterpret_cast<const char*>(data), size),
                                                      "fuzz.gml", "/nonexistent", options);
    (void)bimloc::model::summarize(b);
  } catch (const bimloc::model::ReadError&) {
  }
  return 0;
}
