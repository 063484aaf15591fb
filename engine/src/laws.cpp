// The law registry's lists and lookups, the resolution of a run's normal law and its own
// parameters, the rates that bound dt, and evaluate_pair (one pair through the kernel).
#include <stdexcept>
#include <string>
#include <type_traits>

#include "granular/engine/laws/pair.hpp"
#include "law_dispatch.hpp"
#include "pair_kernel.hpp"

namespace granular::engine {

namespace {
const auto kNormalInfos = law::NormalLaws::infos();
const auto kTangentialInfos = law::TangentialLaws::infos();
}  // namespace

std::span<const LawInfo> normal_laws() { return kNormalInfos; }
std::span<const LawInfo> tangential_laws() { return kTangentialInfos; }

const LawInfo* find_normal_law(std::string_view name) {
  for (const LawInfo& l : kNormalInfos)
    if (l.name == name) return &l;
  return nullptr;
}

NormalLawChoice resolve_normal_law(const ContactLaw& c) {
  const LawInfo* info = find_normal_law(c.normal_law);
  if (!info) {
    std::string known;
    for (const LawInfo& l : kNormalInfos) known += (known.empty() ? "" : ", ") + std::string(l.name);
    throw std::invalid_argument("unknown normal law '" + c.normal_law + "' (known: " + known + ")");
  }
  NormalLawChoice choice{static_cast<std::size_t>(info - kNormalInfos.data()), {}};
  for (const LawParameter& p : info->parameters) {
    const auto it = c.normal_params.find(p.name);
    const double v = it == c.normal_params.end() ? p.default_value : it->second;
    if (!(v >= p.min && v <= p.max))
      throw std::invalid_argument("normal law " + c.normal_law + ": " + std::string(p.name) + " = " + fmt(v) +
                                  " outside [" + fmt(p.min) + ", " + fmt(p.max) + "]");
    choice.values.push_back(v);
  }
  for (const auto& [name, value] : c.normal_params) {
    bool known = false;
    for (const LawParameter& p : info->parameters) known = known || p.name == name;
    if (!known) throw std::invalid_argument("normal law " + c.normal_law + " has no parameter '" + name + "'");
  }
  return choice;
}

LawRates normal_law_rates(const ContactLaw& c, const NormalLawChoice& normal, double m_eff) {
  LawRates r;
  with_normal_law(c, normal, [&](const auto& nrm) { r = nrm.rates(m_eff); });
  return r;
}

PairContact evaluate_pair(const SimulationConfig& c, const PairBody& i, const PairBody& j, double s_old, double dt) {
  const NormalLawChoice normal = resolve_normal_law(c.contact);
  const bool rot = c.effects.rotation;
  PairContact out;
  with_laws(c, normal, [&](const auto& fr, const auto& nrm) {
    using Fr = std::decay_t<decltype(fr)>;
    using Nrm = std::decay_t<decltype(nrm)>;
    const double meff = 1.0 / (1.0 / i.m + 1.0 / j.m);
    const ContactOut k = contact_law<Fr, Nrm, false>(fr, nrm, dt, i.x.x - j.x.x, i.x.y - j.x.y, i.r + j.r,
                                                     i.v.x - j.v.x, i.v.y - j.v.y, rot ? i.r * i.omega : 0.0,
                                                     rot ? j.r * j.omega : 0.0, meff, true, s_old);
    out.touching = k.touch;
    out.xi = k.xi_ov;
    out.force_on_i = {k.fx, k.fy};
    out.f_t = k.ft;
    out.f_n = k.fn;
    out.torque_i = k.touch ? -i.r * k.ft : 0.0;
    out.torque_j = k.touch ? -j.r * k.ft : 0.0;
    out.spring = k.s;
    out.dissipated = k.diss;
  });
  return out;
}

}  // namespace granular::engine
