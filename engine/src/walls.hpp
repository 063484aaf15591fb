// Wall spheres of a run: positions, their reference positions at motion angle 0, the prescribed
// rigid rotations (WallMotion) and, with moving walls, the surface velocities the contacts see.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "granular/engine/simulation.hpp"

namespace granular::engine {

struct Walls {
  bool moving = false;  // effects.moving_walls: velocity arrays exist
  std::vector<double> wx, wy, wr, wx0, wy0;
  std::vector<double> wvx, wvy, wspin;  // moving walls only
  std::vector<std::int32_t> wmotion;     // motion index per wall sphere, -1 = fixed
  std::vector<WallMotion> motions;
  std::vector<double> motion_phi;  // accumulated rotation angle (rad)

  std::size_t size() const { return wx.size(); }
  int add_motion(const WallMotion& motion);
  void set_omega(int motion, double omega);
  /// Appends a wall sphere at p (now), following motion `motion` (-1 = fixed); its index.
  std::size_t add_sphere(Vec2 p, double radius, int motion);
  /// Places the spheres of one motion at its current angle (and sets their velocities).
  void place(int motion);
  /// Places sphere w of a motion turned by the angle of cosine c and sine s (and its velocity).
  void place_one(std::size_t w, const WallMotion& mo, double c, double s);
  /// Turns every motion by omega dt and places its spheres.
  void advance(double dt);
};

}  // namespace granular::engine
