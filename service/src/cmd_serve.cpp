#include <cstdio>

#include "commands.hpp"

namespace granular::service {

int cmd_serve(int, char**) {
  std::fprintf(stderr, "granulard serve: not built yet\n");
  return 2;
}

}  // namespace granular::service
