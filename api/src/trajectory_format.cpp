#include "trajectory_format.hpp"

#include <algorithm>
#include <charconv>

namespace granular::api::detail {
namespace {

// Shortest text that reads back as the same double (what the JSON form gives too), so a
// reader's positions equal the run's.
void num(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}
void num(std::string& out, std::int64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

struct Box {
  double xlo = 0, xhi = 1, ylo = 0, yhi = 1, zlo = -0.5, zhi = 0.5;
};

// The frame's bounding box (spheres' extents); the plane z = 0 in the middle of a slab as
// thick as the largest sphere, so 3-D readers get a non-degenerate cell.
Box box_of(const storage::TrajectoryFrame& f) {
  Box b;
  double rmax = 0.5;
  for (std::size_t i = 0; i < f.x.size(); ++i) {
    const double r = f.radius[i];
    if (i == 0) b.xlo = f.x[i] - r, b.xhi = f.x[i] + r, b.ylo = f.y[i] - r, b.yhi = f.y[i] + r;
    b.xlo = std::min(b.xlo, f.x[i] - r), b.xhi = std::max(b.xhi, f.x[i] + r);
    b.ylo = std::min(b.ylo, f.y[i] - r), b.yhi = std::max(b.yhi, f.y[i] + r);
    rmax = std::max(rmax, r);
  }
  if (b.xhi - b.xlo < 1) b.xhi = b.xlo + 1;
  if (b.yhi - b.ylo < 1) b.yhi = b.ylo + 1;
  b.zlo = -rmax, b.zhi = rmax;
  return b;
}

std::size_t kind_index(std::uint8_t k) { return k < std::size(kKindNames) ? k : 1; }

// Per sphere an id that follows it from frame to frame (sphere indices change when the
// engine reorders grains): walls first by index, then 5 ids per grain id (a composite grain
// has five spheres, the ones of a grain stay in order).
std::vector<std::int64_t> stable_ids(const storage::TrajectoryFrame& f) {
  std::int64_t walls = 0;
  for (const auto g : f.grain) walls += g < 0;
  std::vector<std::int64_t> id(f.x.size());
  std::int64_t wall = 0, within = 0;
  for (std::size_t i = 0; i < f.x.size(); ++i) {
    const auto g = f.grain[i];
    if (g < 0) {
      id[i] = 1 + wall++;
      continue;
    }
    within = i > 0 && f.grain[i - 1] == g ? within + 1 : 0;
    id[i] = 1 + walls + 5 * g + within;
  }
  return id;
}

template <class F>
nlohmann::json frame_json_of(const F& f) {
  nlohmann::json kinds = nlohmann::json::array();
  for (const auto k : f.kind) kinds.push_back(kKindNames[kind_index(static_cast<std::uint8_t>(k))]);
  return {{"t", f.t}, {"step", f.step}, {"spheres", f.x.size()}, {"x", f.x}, {"y", f.y}, {"radius", f.radius},
          {"vx", f.vx}, {"vy", f.vy}, {"wz", f.wz}, {"grain", f.grain}, {"kind", std::move(kinds)}};
}

}  // namespace

void append_xyz_frame(std::string& out, const storage::TrajectoryFrame& f, const std::string& run_id) {
  const Box b = box_of(f);
  num(out, static_cast<std::int64_t>(f.x.size()));
  out += "\nLattice=\"";
  num(out, b.xhi - b.xlo), out += " 0 0 0 ", num(out, b.yhi - b.ylo), out += " 0 0 0 ", num(out, b.zhi - b.zlo);
  out += "\" Origin=\"";
  num(out, b.xlo), out += ' ', num(out, b.ylo), out += ' ', num(out, b.zlo);
  out += "\" Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3:omega:R:3:grain_id:I:1:kind:S:1 Time=";
  num(out, f.t);
  out += " Step=";
  num(out, f.step);
  out += " pbc=\"F F F\" run_id=" + run_id + "\n";
  for (std::size_t i = 0; i < f.x.size(); ++i) {
    const auto k = kind_index(f.kind[i]);
    out += kSpecies[k], out += ' ';
    num(out, f.x[i]), out += ' ', num(out, f.y[i]), out += " 0 ";
    num(out, f.radius[i]), out += ' ';
    num(out, f.vx[i]), out += ' ', num(out, f.vy[i]), out += " 0 0 0 ";
    num(out, f.wz[i]), out += ' ';
    num(out, f.grain[i]), out += ' ';
    out += kKindNames[k], out += '\n';
  }
}

void append_lammps_frame(std::string& out, const storage::TrajectoryFrame& f) {
  const Box b = box_of(f);
  out += "ITEM: TIMESTEP\n";
  num(out, f.step);
  out += "\nITEM: NUMBER OF ATOMS\n";
  num(out, static_cast<std::int64_t>(f.x.size()));
  out += "\nITEM: BOX BOUNDS ff ff ff\n";
  num(out, b.xlo), out += ' ', num(out, b.xhi), out += '\n';
  num(out, b.ylo), out += ' ', num(out, b.yhi), out += '\n';
  num(out, b.zlo), out += ' ', num(out, b.zhi), out += '\n';
  // type = kind + 1 (1 grain sphere, 2 wall); mol = grain id + 1, 0 for walls (LAMMPS: no molecule).
  out += "ITEM: ATOMS id type mol x y z radius vx vy vz omegax omegay omegaz\n";
  const auto ids = stable_ids(f);
  for (std::size_t i = 0; i < f.x.size(); ++i) {
    num(out, ids[i]), out += ' ';
    num(out, static_cast<std::int64_t>(kind_index(f.kind[i]) + 1)), out += ' ';
    num(out, f.grain[i] < 0 ? std::int64_t{0} : f.grain[i] + 1), out += ' ';
    num(out, f.x[i]), out += ' ', num(out, f.y[i]), out += " 0 ";
    num(out, f.radius[i]), out += ' ';
    num(out, f.vx[i]), out += ' ', num(out, f.vy[i]), out += " 0 0 0 ";
    num(out, f.wz[i]), out += '\n';
  }
}

nlohmann::json frame_json(const storage::TrajectoryFrame& f) { return frame_json_of(f); }
nlohmann::json frame_json(const scenes::Frame& f) { return frame_json_of(f); }

}  // namespace granular::api::detail
