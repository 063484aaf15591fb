// The run's contact laws as values: the normal law resolved once from its keyword and own
// parameters, and the one switch from a run's selection to the loops templated on its laws.
#pragma once

#include <cstddef>
#include <vector>

#include "granular/engine/laws/registry.hpp"
#include "granular/engine/simulation.hpp"

namespace granular::engine {

/// The normal law of a run: its index in law::NormalLaws and its own parameter values in
/// the order the law declares them (defaults filled in).
struct NormalLawChoice {
  std::size_t index = 0;
  std::vector<double> values;
};

/// From ContactLaw::normal_law and normal_params; throws std::invalid_argument naming an
/// unknown law, a parameter the law does not have, or a value outside its bounds.
NormalLawChoice resolve_normal_law(const ContactLaw& c);

/// Calls f with the run's normal law as a value (one instantiation per law).
template <class F>
void with_normal_law(const ContactLaw& c, const NormalLawChoice& choice, F&& f) {
  law::NormalLaws::with(choice.index, [&](auto tag) {
    using Law = typename decltype(tag)::type;
    f(Law::make(c, choice.values));
  });
}

/// Calls f with the run's tangential law as a value (FrictionModel indexes the list).
template <class F>
void with_tangential_law(const SimulationConfig& c, F&& f) {
  law::TangentialLaws::with(static_cast<std::size_t>(c.effects.friction), [&](auto tag) {
    using Law = typename decltype(tag)::type;
    f(Law::make(c.contact, {}));
  });
}

/// Calls f(tangential, normal) with both laws of the run: chosen once per step or pass, so
/// the pair loops are templated on them and make no call per contact through a pointer.
template <class F>
void with_laws(const SimulationConfig& c, const NormalLawChoice& normal, F&& f) {
  with_tangential_law(c, [&](const auto& fr) { with_normal_law(c.contact, normal, [&](const auto& nrm) { f(fr, nrm); }); });
}

/// Stiffness dF/dxi and damping rate of the run's normal law for a pair of effective mass
/// m_eff (the rates that bound dt; a nonlinear law states at which overlap).
LawRates normal_law_rates(const ContactLaw& c, const NormalLawChoice& normal, double m_eff);

}  // namespace granular::engine
