// Particle state of a run as structure of arrays: per-sphere hot state (positions, velocities,
// the integrator's stored derivatives, rotation) and bookkeeping (grain ids, stable sphere ids).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <vector>

#include "granular/engine/simulation.hpp"

namespace granular::engine {

/// Stable sphere ids at and above this are walls (kWallUid + wall index) in history keys.
constexpr std::uint32_t kWallUidBase = 0x80000000u;

struct Particles {
  int nd = 1;             // stored higher-derivative arrays: r_2..r_{V-1} (Gear) or a (Verlet)
  bool rotation = false;  // angular arrays exist

  // ---- grains ----
  std::vector<GrainInfo> grains;
  std::vector<double> grain_L;  // side L of composite grains (unit: L), 0 for round ones
  std::int64_t next_grain_id = 0;

  // ---- spheres (hot state) ----
  std::vector<double> x, y, vx, vy, r, m, inv_m, inv_r;
  std::array<std::vector<double>, 4> dx, dy;  // higher derivatives
  std::vector<double> th, om;                 // angle (rad) and spin (1/T), rotation only
  std::array<std::vector<double>, 4> dth;
  // ---- spheres (bookkeeping) ----
  std::vector<std::int64_t> grain_id;
  std::vector<std::uint32_t> grain_index, uid;
  std::uint32_t next_uid = 0;

  std::size_t n() const { return x.size(); }

  /// Appends a sphere with zero stored derivatives; returns its index. Throws
  /// std::invalid_argument on a non-finite position or velocity or a radius or mass <= 0.
  std::size_t push_sphere(Vec2 p, Vec2 v, double radius, double mass, std::int64_t gid, std::uint32_t gidx);

  /// Calls f on every per-sphere array this run keeps (grain_index aside: it is derived from
  /// `grains`), for the edits that move spheres as a block.
  template <class F>
  void for_each_sphere_array(F&& f) {
    for (std::vector<double>* v : {&x, &y, &vx, &vy, &r, &m, &inv_m, &inv_r}) f(*v);
    for (int k = 0; k < nd; ++k) {
      f(dx[k]);
      f(dy[k]);
      if (rotation) f(dth[k]);
    }
    if (rotation) {
      f(th);
      f(om);
    }
    f(grain_id);
    f(uid);
  }

  /// Removes grain number gpos (spheres and grain entry); later spheres move down, order kept.
  void erase_grain(std::size_t gpos);
  /// Renumbers the grains into `order` (new position -> old position), each grain's spheres
  /// kept together.
  void permute_grains(const std::vector<std::uint32_t>& order);

  /// Inverse masses and radii from m and r (after a load).
  void derive_inverses();
};

}  // namespace granular::engine
