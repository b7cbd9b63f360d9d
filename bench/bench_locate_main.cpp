// bench_locate: the locate benchmark (registration/evaluation) on the source tree's sample floor.
#include "bimloc/registration/evaluation/locate_benchmark.h"

int main(int argc, char** argv) {
  return bimloc::registration::evaluation::run_bench_locate(argc, argv, BIMLOC_DATA_DIR);
}
