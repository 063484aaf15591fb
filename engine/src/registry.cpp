// Names of schemes, friction models and force laws (the API's JSON keywords), the
// measured stability limits, and the shape value.
#include <array>
#include <cmath>
#include <numbers>

#include "granular/engine/simulation.hpp"

namespace granular::engine {

namespace {
struct SchemeName {
  Scheme scheme;
  std::string_view name;
};
constexpr std::array<SchemeName, 5> kSchemes{{{Scheme::velocity_verlet, "velocity_verlet"},
                                              {Scheme::gear3, "gear3"},
                                              {Scheme::gear4, "gear4"},
                                              {Scheme::gear5, "gear5"},
                                              {Scheme::gear6, "gear6"}}};
struct FrictionName {
  FrictionModel model;
  std::string_view name;
};
constexpr std::array<FrictionName, 3> kFriction{{{FrictionModel::none, "none"},
                                                 {FrictionModel::haff_werner, "haff_werner"},
                                                 {FrictionModel::cundall_strack, "cundall_strack"}}};
constexpr std::array<ForceLawInfo, 6> kLaws{{
    {"spring_dashpot", "normal contact Y xi - gamma m_eff v_n (all sphere pairs, walls included)"},
    {"damped_spring", "intra-grain spring alpha (C - d) - gamma_sp m_eff v_n (8 per composite grain)"},
    {"haff_werner", "tangential -sign(v_t) min(gamma_s m_eff |v_t|, mu |F_n|) with torque"},
    {"cundall_strack", "tangential spring k_t s with history plus gamma_s m_eff v_t, capped at mu |F_n|"},
    {"none", "no tangential force"},
    {"gravity", "uniform acceleration g"},
}};
}  // namespace

std::optional<Scheme> scheme_from_name(std::string_view name) {
  for (const auto& s : kSchemes)
    if (s.name == name) return s.scheme;
  return std::nullopt;
}
std::string_view scheme_name(Scheme scheme) {
  for (const auto& s : kSchemes)
    if (s.scheme == scheme) return s.name;
  return "unknown";
}
std::optional<FrictionModel> friction_from_name(std::string_view name) {
  for (const auto& f : kFriction)
    if (f.name == name) return f.model;
  return std::nullopt;
}
std::string_view friction_name(FrictionModel model) {
  for (const auto& f : kFriction)
    if (f.model == model) return f.name;
  return "unknown";
}
std::span<const ForceLawInfo> force_law_registry() { return kLaws; }

SchemeLimits scheme_limits(Scheme scheme, Corrector corrector) {
  // Measured by bisection (tests/engine/test_stability.cpp, label "long"; method in
  // docs/stability.md): largest omega0*dt of an undamped oscillator and gamma*dt of a pure
  // damper x'' = -gamma x' that stay bounded over 2e4 steps.
  // default_safety: the fraction of the limit the automatic dt uses. stability() already
  // scales the pair rates for many-contact modes (x2 damping in packings, x3 in composite
  // grains); the safety adds a margin of >= 2 against what we measured in dense packings
  // (docs/stability.md) and keeps a binary collision resolved by >= ~10 steps
  // (omega0*dt <= ~0.3), which is what makes it smaller for Verlet and Gear 3/4.
  const bool vel = corrector == Corrector::velocity_dependent;
  switch (scheme) {
    case Scheme::velocity_verlet: return {2.0000, 1.0004, 0.15};
    case Scheme::gear3: return {2.0000, 1.0004, 0.15};
    case Scheme::gear4: return {1.4146, 0.5460, 0.2};
    case Scheme::gear5: return {vel ? 0.4302 : 0.4801, 0.3004, 0.3};
    case Scheme::gear6: return {vel ? 0.5339 : 0.5243, 0.1638, 0.3};
  }
  return {};
}

// Part of every run's parameter hash: bump it when the same request gives other numbers.
std::string_view engine_version() { return "granular-engine 1.3.0 (blob v3; grains renumbered by cell in scenes; pair kernel with a shorter dependency chain, diagnostics summed per block)"; }

double shape_value(double x) {
  // In units of r: L = x.
  const double R_max = x / std::numbers::sqrt2 + 1.0;
  const double x_c = 2.0 / (1.0 / std::numbers::sqrt2 - 0.5);
  const double R_min = x <= x_c ? x / 2.0 + 1.0 : x / std::numbers::sqrt2 - 1.0;
  return 1.0 - R_min / R_max;
}

}  // namespace granular::engine
