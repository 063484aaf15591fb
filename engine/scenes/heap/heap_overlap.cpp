// The heap's predicted static overlap at its base (heap_overlap.hpp).
#include "heap/heap_overlap.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "granular/scenes/analysis.hpp"
#include "granular/scenes/scene.hpp"
#include "heap/heap.hpp"
#include "silo/flow.hpp"

namespace granular::scenes {

StaticOverlap heap_static_overlap(const ScenarioParams& P) {
  StaticOverlap s;
  const auto& g = P.grains;
  if (P.material.normal_law != "linear" || !(P.material.Y > 0)) return s;
  const bool composite = g.model == GrainModel::composite;
  const auto m = truncated_normal_moments(g.size_mean, g.size_sd, g.size_min, g.size_max);
  // Area a grain takes in the heap (L^2, or pi R^2, over kHeapPacking, as the estimate counts
  // what a platform holds) and its mean mass: both grow with size^2.
  const double area = (composite ? 1.0 : std::numbers::pi) * m.mean_square / kHeapPacking;
  const double x = ratio_of(g);
  const double mass = (composite ? composite_mass(1.0, g.fixed_mass ? 4.0 : x, g.density) : std::numbers::pi * g.density) *
                      m.mean_square;
  const double rho_bulk = mass / area;
  // A triangle at kHeapSlope holding every grain, no higher than one spanning a finite platform.
  double H = std::sqrt(static_cast<double>(g.count) * area * std::tan(kHeapSlope));
  if (const double L = heap_spec(P).platform_length; L > 0) H = std::min(H, 0.5 * L * std::tan(kHeapSlope));
  const double width = mean_grain_width(g);
  const double smallest = g.size_sd > 0 ? g.size_min : g.size_mean;
  const double r_min = composite ? smallest / x : smallest;
  s.predicted = true;
  s.height = H;
  s.force = kHeapForceConcentration * rho_bulk * P.material.g * H * width / 2.0;
  s.overlap = s.force / P.material.Y / r_min;
  return s;
}

}  // namespace granular::scenes
