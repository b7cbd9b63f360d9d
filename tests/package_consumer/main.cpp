#include <bimloc/model/citygml_reader.h>
#include <bimloc/model/summary.h>

#include <iostream>

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  const auto b = bimloc::model::read_citygml(argv[1]);
  std::cout << bimloc::model::summarize(b).counts[static_cast<int>(bimloc::model::ObjectClass::Room)] << "\n";
  return 0;
}
