// Tangential law "none": no tangential force. A real no-op: the pair loop instantiated with it
// computes no slip, no friction force and no torque, and keeps no tangential slots.
#pragma once

#include <span>

#include "granular/engine/laws/law.hpp"
#include "granular/engine/simulation.hpp"

namespace granular::engine::law {

struct NoFriction {
  static constexpr bool kActive = false;
  static constexpr bool kHistory = false;
  static constexpr bool kLanes = true;  // nothing to compute in either lane

  static LawInfo info() { return {"none", "none", "no tangential force", {}}; }
  static NoFriction make(const ContactLaw& /*c*/, std::span<const double> /*own*/) { return {}; }
  LawRates rates() const { return {}; }
};

}  // namespace granular::engine::law
