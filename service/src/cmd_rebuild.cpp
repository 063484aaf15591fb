#include <cstdio>

#include "commands.hpp"

namespace granular::service {

int cmd_rebuild(int, char**) {
  std::fprintf(stderr, "granulard rebuild: not built yet\n");
  return 2;
}

}  // namespace granular::service
