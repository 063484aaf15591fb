#include <cstdio>

#include "bench.hpp"

namespace granular::bench {

int bench_store(int, char**) {
  std::fprintf(stderr, "granulard bench store: not built yet\n");
  return 2;
}

}  // namespace granular::bench
