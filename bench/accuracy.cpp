#include <cstdio>

#include "bench.hpp"

namespace granular::bench {

int bench_accuracy(int, char**) {
  std::fprintf(stderr, "granulard bench accuracy: not built yet\n");
  return 2;
}

}  // namespace granular::bench
