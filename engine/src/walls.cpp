// Wall spheres and their prescribed motions: validation of what a scene adds, and the rigid
// rotation of each set of wall spheres about its centre.
#include "walls.hpp"

#include <cmath>
#include <stdexcept>

namespace granular::engine {

int Walls::add_motion(const WallMotion& motion) {
  if (!std::isfinite(motion.omega) || !std::isfinite(motion.centre.x) || !std::isfinite(motion.centre.y))
    throw std::invalid_argument("wall motion needs a finite centre and omega");
  if (motion.omega != 0.0 && !moving) throw std::logic_error("a rotating wall needs effects.moving_walls");
  motions.push_back(motion);
  motion_phi.push_back(0.0);
  return static_cast<int>(motions.size()) - 1;
}

void Walls::set_omega(int motion, double omega) {
  if (motion < 0 || motion >= static_cast<int>(motions.size())) throw std::invalid_argument("unknown wall motion index");
  if (omega != 0.0 && !moving) throw std::logic_error("a rotating wall needs effects.moving_walls");
  if (!std::isfinite(omega)) throw std::invalid_argument("omega must be finite");
  motions[static_cast<std::size_t>(motion)].omega = omega;
  if (moving) place(motion);
}

void Walls::place(int motion) {
  const WallMotion& mo = motions[static_cast<std::size_t>(motion)];
  const double phi = motion_phi[static_cast<std::size_t>(motion)];
  const double c = std::cos(phi), s = std::sin(phi);
  for (std::size_t w = 0; w < wx.size(); ++w)
    if (wmotion[w] == motion) place_one(w, mo, c, s);
}

void Walls::place_one(std::size_t w, const WallMotion& mo, double c, double s) {
  const double ox = wx0[w] - mo.centre.x, oy = wy0[w] - mo.centre.y;
  wx[w] = mo.centre.x + c * ox - s * oy;
  wy[w] = mo.centre.y + s * ox + c * oy;
  if (moving) {
    wvx[w] = -mo.omega * (wy[w] - mo.centre.y);
    wvy[w] = mo.omega * (wx[w] - mo.centre.x);
    wspin[w] = mo.omega;
  }
}

std::size_t Walls::add_sphere(Vec2 p, double radius, int motion) {
  if (!(radius > 0.0) || !std::isfinite(p.x) || !std::isfinite(p.y))
    throw std::invalid_argument("wall sphere needs a finite position and radius > 0");
  if (motion < -1 || motion >= static_cast<int>(motions.size())) throw std::invalid_argument("unknown wall motion index");
  // Store the reference position at motion angle 0, so the wall follows the rigid rotation.
  double rx = p.x, ry = p.y;
  if (motion >= 0) {
    const WallMotion& mo = motions[static_cast<std::size_t>(motion)];
    const double phi = -motion_phi[static_cast<std::size_t>(motion)];
    const double ox = p.x - mo.centre.x, oy = p.y - mo.centre.y;
    rx = mo.centre.x + std::cos(phi) * ox - std::sin(phi) * oy;
    ry = mo.centre.y + std::sin(phi) * ox + std::cos(phi) * oy;
  }
  wx.push_back(p.x);
  wy.push_back(p.y);
  wr.push_back(radius);
  wx0.push_back(rx);
  wy0.push_back(ry);
  wmotion.push_back(motion);
  if (moving) {
    wvx.push_back(0.0);
    wvy.push_back(0.0);
    wspin.push_back(0.0);
    // Only the new sphere is placed (what place(motion) gives it): placing the whole motion
    // per added sphere made building a ring quadratic (3.1e4 wall spheres: 2.65 s).
    if (motion >= 0) {
      const double phi = motion_phi[static_cast<std::size_t>(motion)];
      place_one(wx.size() - 1, motions[static_cast<std::size_t>(motion)], std::cos(phi), std::sin(phi));
    }
  }
  return wx.size() - 1;
}

void Walls::advance(double dt) {
  for (std::size_t q = 0; q < motions.size(); ++q) {
    motion_phi[q] += motions[q].omega * dt;
    place(static_cast<int>(q));
  }
}

}  // namespace granular::engine
