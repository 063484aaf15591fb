#include <cstdio>

#include "bench.hpp"

namespace granular::bench {

int bench_throughput(int, char**) {
  std::fprintf(stderr, "granulard bench throughput: not built yet\n");
  return 2;
}

}  // namespace granular::bench
