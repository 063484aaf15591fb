// Particle state edits that move spheres as a block: appending a sphere, erasing a grain,
// renumbering the grains; every per-sphere array goes through for_each_sphere_array.
#include "particles.hpp"

#include <cmath>
#include <stdexcept>

namespace granular::engine {

std::size_t Particles::push_sphere(Vec2 p, Vec2 v, double radius, double mass, std::int64_t gid,
                                   std::uint32_t gidx) {
  if (!(radius > 0.0) || !(mass > 0.0) || !std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(v.x) ||
      !std::isfinite(v.y))
    throw std::invalid_argument("sphere needs finite position/velocity and radius, mass > 0");
  if (next_uid >= kWallUidBase) throw std::length_error("too many spheres in one run");
  x.push_back(p.x);
  y.push_back(p.y);
  vx.push_back(v.x);
  vy.push_back(v.y);
  r.push_back(radius);
  m.push_back(mass);
  inv_m.push_back(1.0 / mass);
  inv_r.push_back(1.0 / radius);
  for (int k = 0; k < nd; ++k) {
    dx[k].push_back(0.0);
    dy[k].push_back(0.0);
    if (rotation) dth[k].push_back(0.0);
  }
  if (rotation) {
    th.push_back(0.0);
    om.push_back(0.0);
  }
  grain_id.push_back(gid);
  grain_index.push_back(gidx);
  uid.push_back(next_uid++);
  return x.size() - 1;
}

void Particles::erase_grain(std::size_t gpos) {
  const std::size_t f = grains[gpos].first_sphere, cnt = grains[gpos].sphere_count;
  auto erase = [&](auto& v) {
    if (!v.empty()) v.erase(v.begin() + static_cast<std::ptrdiff_t>(f), v.begin() + static_cast<std::ptrdiff_t>(f + cnt));
  };
  for_each_sphere_array(erase);
  erase(grain_index);
  grains.erase(grains.begin() + static_cast<std::ptrdiff_t>(gpos));
  grain_L.erase(grain_L.begin() + static_cast<std::ptrdiff_t>(gpos));
  for (std::size_t k = gpos; k < grains.size(); ++k) {
    grains[k].first_sphere -= static_cast<std::uint32_t>(cnt);
    for (std::size_t i = grains[k].first_sphere; i < grains[k].first_sphere + grains[k].sphere_count; ++i)
      grain_index[i] = static_cast<std::uint32_t>(k);
  }
}

void Particles::permute_grains(const std::vector<std::uint32_t>& order) {
  const std::size_t G = grains.size();
  // Sphere permutation: new index -> old index, each grain's spheres kept together.
  std::vector<std::uint32_t> from;
  from.reserve(n());
  std::vector<GrainInfo> new_grains(G);
  std::vector<double> new_L(G);
  for (std::size_t q = 0; q < G; ++q) {
    GrainInfo gi = grains[order[q]];
    new_L[q] = grain_L[order[q]];
    const std::uint32_t f = gi.first_sphere;
    gi.first_sphere = static_cast<std::uint32_t>(from.size());
    for (std::uint32_t a = 0; a < gi.sphere_count; ++a) from.push_back(f + a);
    new_grains[q] = gi;
  }
  auto permute = [&](auto& v) {
    if (v.empty()) return;
    auto tmp = v;
    for (std::size_t k = 0; k < from.size(); ++k) tmp[k] = v[from[k]];
    v.swap(tmp);
  };
  for_each_sphere_array(permute);
  grains.swap(new_grains);
  grain_L.swap(new_L);
  for (std::size_t q = 0; q < G; ++q)
    for (std::uint32_t i = grains[q].first_sphere; i < grains[q].first_sphere + grains[q].sphere_count; ++i)
      grain_index[i] = static_cast<std::uint32_t>(q);
}

void Particles::derive_inverses() {
  inv_m.resize(n());
  inv_r.resize(n());
  for (std::size_t i = 0; i < n(); ++i) {
    inv_m[i] = 1.0 / m[i];
    inv_r[i] = 1.0 / r[i];
  }
}

}  // namespace granular::engine
