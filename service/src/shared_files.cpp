// Files on the Slurm executor's shared folder, read and written whole: the daemon's address,
// the per-attempt tokens and job scripts, and the records a worker spools.
#include <sys/stat.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "slurm_internal.hpp"

namespace granular::service {

std::string read_whole_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void replace_file(const std::filesystem::path& path, const std::string& text, unsigned mode) {
  const auto tmp = path.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << text;
    if (!f) throw std::runtime_error("cannot write " + tmp);
  }
  if (mode != 0) ::chmod(tmp.c_str(), static_cast<mode_t>(mode));
  std::filesystem::rename(tmp, path);
}

}  // namespace granular::service
