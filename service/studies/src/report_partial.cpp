// A report written from part of the plan (a --budget-minutes run, or one that another
// session finishes): which runs of each part are done and which are missing.
#include <map>
#include <sstream>

#include "drum/drum.hpp"
#include "heap/heap.hpp"
#include "plan.hpp"
#include "report.hpp"

namespace granular::studies {

using namespace scenes;

std::string point_of(const Job& j) {
  const auto& p = j.params;
  std::string s = model_label(p);
  if (p.scenario == "drum") {
    s += " Omega " + f3(drum_spec(p).omega, 5);
    if (j.tag == "xi_map") s += " mu " + f3(p.material.mu, 2) + " gamma_s " + f3(p.material.gamma_s, 3);
    if (j.tag == "theta_stiffness") s += " Y x" + f3(drum_stiffening(p), 0);
    if (const auto* h = j.tag == "units" ? hypothesis_of(p) : nullptr) s = h->name + " " + units_config(p);
  } else if (j.tag == "heap_growth") {
    s += " N " + std::to_string(p.grains.count);
  } else if (j.tag == "heap_platform") {
    s += " P " + f3(heap_spec(p).platform_length, 0);
  } else if (j.tag == "phi_shape" || j.tag == "phi_shape_paper_y") {
    s += " L/r " + f3(p.grains.L_over_r, 3);
  }
  return s;
}

bool Completeness::complete() const {
  for (const auto& [tag, p] : parts)
    if (p.done < p.planned) return false;
  return true;
}

bool Completeness::partial(const std::string& tag) const {
  const auto it = parts.find(tag);
  return it != parts.end() && it->second.done < it->second.planned;
}

std::string Completeness::mark(const std::string& tag) const {
  if (!partial(tag)) return {};
  const auto& p = parts.at(tag);
  return " (partial: " + std::to_string(p.done) + " of " + std::to_string(p.planned) + " runs; not final)";
}

Completeness completeness(const Plan& plan, const std::vector<char>& have) {
  Completeness c;
  // Missing seeds per point, in plan order of the points.
  std::map<std::string, std::vector<std::pair<std::string, std::string>>> missing;  // tag: (point, seeds)
  const double om0 = plan.omegas.empty() ? 0.0 : plan.omegas.front();
  for (std::size_t i = 0; i < plan.jobs.size(); ++i) {
    const auto& j = plan.jobs[i];
    std::vector<std::string> tags{j.tag};
    if (j.tag == "theta_omega" && drum_spec(j.params).omega == om0) tags.push_back("theta_omega@Omega_0");
    for (const auto& tag : tags) {
      auto& part = c.parts[tag];
      ++part.planned;
      part.done += have[i] != 0;
      if (have[i]) continue;
      auto& list = missing[tag];
      const std::string point = point_of(j);
      if (list.empty() || list.back().first != point) list.emplace_back(point, "");
      list.back().second += (list.back().second.empty() ? "" : ",") + std::to_string(j.params.seed);
    }
  }
  for (const auto& [tag, list] : missing)
    for (const auto& [point, seeds] : list) c.parts[tag].missing.push_back(point + ": seed " + seeds);
  return c;
}

std::string partial_markdown(const Completeness& c) {
  if (c.complete()) return {};
  std::ostringstream md;
  md << "## Partial report\n\nThis report was written from part of the plan. A part marked partial below gives no "
        "final number, fit or verdict: its rows in the tables carry \"(partial: n of N runs; not final)\" and its checks "
        "say \"not determined\". Rerunning the same `reproduce` command with the same --out reuses every run done "
        "(runs/) and runs the rest.\n\n";
  for (const auto& [tag, p] : c.parts) {
    if (p.done >= p.planned) {
      md << "- " << tag << ": complete, " << p.done << " of " << p.planned << " runs\n";
      continue;
    }
    md << "- **" << tag << ": partial: " << p.done << " of " << p.planned << " runs; missing:** ";
    for (std::size_t k = 0; k < p.missing.size(); ++k) md << (k ? "; " : "") << p.missing[k];
    md << "\n";
  }
  md << "\n";
  return md.str();
}

}  // namespace granular::studies
