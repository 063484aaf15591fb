#include <cstdio>

#include "bench.hpp"

namespace granular::bench {

int bench_api(int, char**) {
  std::fprintf(stderr, "granulard bench api: not built yet\n");
  return 2;
}

}  // namespace granular::bench
