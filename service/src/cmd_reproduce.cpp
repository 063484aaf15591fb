#include <cstdio>

#include "commands.hpp"

namespace granular::service {

int cmd_reproduce(int, char**) {
  std::fprintf(stderr, "granulard reproduce: not built yet\n");
  return 2;
}

}  // namespace granular::service
