// Names of schemes, friction models and force laws (the API's JSON keywords; the contact
// laws come from their registry), the engine version, and the shape value.
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "granular/engine/laws/law.hpp"
#include "granular/engine/simulation.hpp"

namespace granular::engine {

namespace {
struct SchemeName {
  Scheme scheme;
  std::string_view name;
};
constexpr std::array<SchemeName, 6> kSchemes{{{Scheme::velocity_verlet, "velocity_verlet"},
                                              {Scheme::gear3, "gear3"},
                                              {Scheme::gear4, "gear4"},
                                              {Scheme::gear5, "gear5"},
                                              {Scheme::gear6, "gear6"},
                                              {Scheme::implicit_damping, "implicit_damping"}}};
struct FrictionName {
  FrictionModel model;
  std::string_view name;
};
constexpr std::array<FrictionName, 3> kFriction{{{FrictionModel::none, "none"},
                                                 {FrictionModel::haff_werner, "haff_werner"},
                                                 {FrictionModel::cundall_strack, "cundall_strack"}}};
// Besides the contact laws of the two slots (laws/registry.hpp).
constexpr std::array<ForceLawInfo, 2> kOtherLaws{{
    {"damped_spring", "intra-grain spring alpha (C - d) - gamma_sp m_eff v_n (8 per composite grain)"},
    {"gravity", "uniform acceleration g"},
}};
// The keyword of `value` in a table of rows {value member `key`, name}, or "unknown"; and
// the value of a keyword.
template <class Table, class Key, class V>
std::string_view name_of(const Table& table, Key key, V value) {
  for (const auto& row : table)
    if (row.*key == value) return row.name;
  return "unknown";
}
template <class Table, class Row, class V>
std::optional<V> value_named(const Table& table, V Row::*key, std::string_view name) {
  for (const auto& row : table)
    if (row.name == name) return row.*key;
  return std::nullopt;
}

std::vector<ForceLawInfo> all_laws() {
  std::vector<ForceLawInfo> out;
  for (const LawInfo& l : normal_laws()) out.push_back({l.effect, l.description});
  out.push_back(kOtherLaws[0]);
  for (const LawInfo& l : tangential_laws()) out.push_back({l.effect, l.description});
  out.push_back(kOtherLaws[1]);
  return out;
}
}  // namespace

std::optional<Scheme> scheme_from_name(std::string_view name) { return value_named(kSchemes, &SchemeName::scheme, name); }
std::string_view scheme_name(Scheme scheme) { return name_of(kSchemes, &SchemeName::scheme, scheme); }
std::optional<FrictionModel> friction_from_name(std::string_view name) {
  return value_named(kFriction, &FrictionName::model, name);
}
std::string_view friction_name(FrictionModel model) { return name_of(kFriction, &FrictionName::model, model); }
std::span<const ForceLawInfo> force_law_registry() {
  static const std::vector<ForceLawInfo> laws = all_laws();
  return laws;
}

// Part of every run's parameter hash: bump it when the same request gives other numbers.
std::string_view engine_version() {
  static const std::string version = "granular-engine 1.5.0 (blob v" + std::to_string(kCheckpointVersion) +
                                     "; grains renumbered by cell in scenes; pair kernel with a shorter dependency "
                                     "chain, diagnostics summed per block; contact laws as slots; implicit_damping's "
                                     "frictional slots see the drift)";
  return version;
}

double shape_value(double x) {
  // In units of r: L = x.
  const double R_max = x / std::numbers::sqrt2 + 1.0;
  const double x_c = 2.0 / (1.0 / std::numbers::sqrt2 - 0.5);
  const double R_min = x <= x_c ? x / 2.0 + 1.0 : x / std::numbers::sqrt2 - 1.0;
  return 1.0 - R_min / R_max;
}

}  // namespace granular::engine
