#include <cstdio>

#include "commands.hpp"

namespace granular::service {

int cmd_run(int, char**) {
  std::fprintf(stderr, "granulard run: not built yet\n");
  return 2;
}

}  // namespace granular::service
