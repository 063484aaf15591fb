// The registry of contact laws: every law of each slot, as a type list the engine dispatches
// on once per step (one templated loop per law). Adding a law: its file and one entry here.
#pragma once

#include <array>
#include <cstddef>
#include <type_traits>

#include "granular/engine/laws/cundall_strack.hpp"
#include "granular/engine/laws/haff_werner.hpp"
#include "granular/engine/laws/hertz.hpp"
#include "granular/engine/laws/literal_damping.hpp"
#include "granular/engine/laws/no_friction.hpp"
#include "granular/engine/laws/spring_dashpot.hpp"

namespace granular::engine::law {

template <class... L>
struct LawList {
  static constexpr std::size_t size = sizeof...(L);
  /// Calls f(std::type_identity<Law>{}) with the law at `index` (nothing when out of range).
  template <class F>
  static void with(std::size_t index, F&& f) {
    std::size_t i = 0;
    (void)((i++ == index && (f(std::type_identity<L>{}), true)) || ...);
  }
  static std::array<LawInfo, size> infos() { return {L::info()...}; }
};

/// Normal slot; the first is the default ("linear").
using NormalLaws = LawList<NormalSpringDashpot, Hertz, LiteralDamping>;
/// Tangential slot, in the order of FrictionModel (its values index this list).
using TangentialLaws = LawList<NoFriction, HaffWerner, CundallStrack>;

}  // namespace granular::engine::law
