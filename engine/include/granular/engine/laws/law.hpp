// What a contact law declares for the registry (laws/registry.hpp): its keyword, the effect it
// reports, a description, its own parameters with units and bounds, and the rates that bound dt.
//
// Conventions for a pair (i, j), shared by every law:
//   n = (x_i - x_j)/|x_i - x_j| (points from j to i), t = (-n_y, n_x),
//   overlap xi = r_i + r_j - |x_i - x_j|, v = v_i - v_j, v_n = v . n,
//   contact-point tangential slip v_t = v . t - (r_i w_i + r_j w_j)  (w = spin, CCW > 0).
// A force F_n n + F_t t acts on i, the opposite on j; the torque on both is -r F_t.
#pragma once

#include <span>
#include <string_view>

namespace granular::engine {

/// A parameter a law owns beyond the shared ContactLaw fields (Y, gamma, mu, ...).
struct LawParameter {
  std::string_view name;         ///< keyword, e.g. "k_n"
  std::string_view unit;         ///< in L, M, T, e.g. "M L^-1/2 T^-2"
  double default_value = 0.0;
  double min = 0.0, max = 0.0;   ///< inclusive bounds
  std::string_view description;
};

struct LawInfo {
  std::string_view name;         ///< selection keyword (ContactLaw::normal_law, FrictionModel names)
  std::string_view effect;       ///< keyword in force_law_registry() and active_effects()
  std::string_view description;
  std::span<const LawParameter> parameters;
};

/// The registered laws of each slot, in registry order. Normal: the force along n of every
/// sphere pair; tangential: the friction force along t between different bodies.
std::span<const LawInfo> normal_laws();
std::span<const LawInfo> tangential_laws();
/// The normal law of that keyword, or nullptr.
const LawInfo* find_normal_law(std::string_view name);

/// A normal law whose dashpot can push with the motion (and so inject energy) declares
/// `static constexpr bool kInjects = true`; the pair kernel then books its dashpot's work apart,
/// dissipated and injected (EnergyLedger::literal_dissipated, literal_injected). Other laws
/// declare nothing and pay nothing.
namespace law {
template <class Law>
inline constexpr bool kInjects = requires { requires Law::kInjects; };
}  // namespace law

/// Rates of a law that bound the explicit time step of a pair of effective mass m_eff:
/// a stiffness dF/dxi (unit: M/T^2; omega = sqrt(k/m_eff)) and a damping rate (unit: 1/T).
struct LawRates {
  double k = 0.0;
  double gamma = 0.0;
};

}  // namespace granular::engine
