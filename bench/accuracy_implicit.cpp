// `granulard bench accuracy --implicit`: issue 14's accuracy check of implicit_damping on the
// paper's material where an explicit reference is affordable. The small drum of the stiff
// case (12 composite grains, D = 34, Omega = 0.2) turns two revolutions (the drum's
// statistics take the second half of the rotation: one revolution after the first), for
// each seed: implicit_damping at fractions of its limit against velocity Verlet at a quarter
// of its own. Per scheme the mean Theta over the seeds, its standard error, the wall time.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "accuracy_extra.hpp"
#include "granular/bench/accuracy_study.hpp"
#include "granular/scenes/analysis.hpp"

namespace granular::bench::accuracy {

using nlohmann::json;

json implicit_study(int seeds, const std::vector<double>& fractions, bool reference, const Log& log) {
  DrumSetup ds;
  ds.paper_material = true;
  ds.grains = 12;
  ds.diameter = 34.0;
  ds.omega = 0.2;
  ds.rotate_time = 2.0 * 2.0 * std::numbers::pi / ds.omega;
  ds.settle_max_time = 5.0;
  const Variant vv{engine::Scheme::velocity_verlet, engine::Corrector::velocity_dependent, "velocity_verlet"};
  const Variant imp{engine::Scheme::implicit_damping, engine::Corrector::velocity_dependent, "implicit_damping"};
  struct Case {
    Variant v;
    double f;
  };
  std::vector<Case> cases;
  if (reference) cases.push_back({vv, 0.25});
  for (double f : fractions) cases.push_back({imp, f});
  json rows = json::array();
  for (const auto& c : cases) {
    std::vector<double> th;
    double wall = 0.0, steps = 0.0;
    json per = json::array();
    bool ok = true;
    for (int s = 1; s <= seeds; ++s) {
      ds.seed = static_cast<std::uint64_t>(s);
      const double lim = drum_stability(c.v, ds).dt_limit;
      const DrumResult r = drum(c.v, ds, c.f * lim);
      per.push_back({{"seed", s}, {"ok", r.ok}, {"failure", r.failure}, {"theta_mean_deg", r.theta_mean_deg},
                     {"dt", c.f * lim}, {"dt_limit", lim}, {"steps", r.steps}, {"wall_seconds", r.wall_seconds},
                     {"max_overlap", r.max_overlap}});
      ok = ok && r.ok;
      if (r.ok) th.push_back(r.theta_mean_deg);
      wall += r.wall_seconds;
      steps += static_cast<double>(r.steps);
      log("implicit: " + c.v.name + " at " + g3(c.f) + " of its limit, seed " + std::to_string(s) + ": Theta " +
          g3(r.theta_mean_deg) + " deg, " + g3(r.wall_seconds) + " s" + (r.ok ? "" : " (" + r.failure + ")"));
    }
    const scenes::MeanSd st = scenes::mean_sd(th);
    const double sem = st.n > 1 ? st.sem : NAN;  // one seed has no scatter
    rows.push_back({{"variant", c.v.name}, {"dt_over_limit", c.f}, {"ok", ok}, {"seeds", per},
                    {"theta_mean_deg", st.mean}, {"theta_sem_deg", sem}, {"wall_seconds", wall}, {"steps", steps}});
  }
  // Velocity Verlet runs at 0.25 of its limit here; at its limit (the fastest explicit scheme
  // on this material, docs/accuracy.md) the same steps cost the same, so its wall time there
  // is this one's 0.25/0.99 (it is no more accurate than the reference, so "equal accuracy"
  // holds for it only as far as the reference's own error).
  const double ref_theta = rows[0]["theta_mean_deg"], ref_wall = rows[0]["wall_seconds"];
  for (auto& r : rows) {
    r["theta_diff_deg"] = r["theta_mean_deg"].get<double>() - ref_theta;
    r["speedup_vs_reference"] = ref_wall / r["wall_seconds"].get<double>();
    r["speedup_vs_verlet_at_limit"] = ref_wall * 0.25 / 0.99 / r["wall_seconds"].get<double>();
  }
  return {{"scene", "drum"}, {"grains", ds.grains}, {"diameter", ds.diameter}, {"omega", ds.omega},
          {"rotate_time", ds.rotate_time}, {"settle_max_time", ds.settle_max_time},
          {"material", "paper (Y = 1e4, gamma = 1.5e4, alpha = 1e4, gamma_sp = gamma_s = 3e4)"},
          {"statistics", "Theta over the second half of the rotation: the second revolution"},
          {"reference", reference ? "velocity_verlet at 0.25 of its limit" : "the first row (no explicit reference run)"},
          {"rows", rows}};
}

std::string implicit_markdown(const json& j) {
  std::ostringstream m;
  m << "## implicit_damping against velocity Verlet: drum D = " << g3(j["diameter"]) << ", " << j["grains"].get<int>()
    << " composite grains, Omega = " << g3(j["omega"]) << ", paper's material\n\n"
    << "Two revolutions each (Theta over the second), " << j["rows"][0]["seeds"].size()
    << " seeds; reference: " << j["reference"].get<std::string>() << ".\n\n"
    << "| scheme | dt/limit | dt | ok | mean Theta (deg) | SEM (deg) | minus reference (deg) | steps | wall s | speed-up vs reference | vs Verlet at its limit |\n"
    << "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : j["rows"])
    m << "| " << r["variant"].get<std::string>() << " | " << g3(r["dt_over_limit"]) << " | " << g3(r["seeds"][0]["dt"]) << " | "
      << (r["ok"].get<bool>() ? "yes" : "no") << " | " << g3(r["theta_mean_deg"]) << " | " << g3(r["theta_sem_deg"]) << " | "
      << g3(r["theta_diff_deg"]) << " | " << g3(r["steps"]) << " | " << g3(r["wall_seconds"]) << " | "
      << g3(r["speedup_vs_reference"]) << " | " << g3(r["speedup_vs_verlet_at_limit"]) << " |\n";
  m << "\nPer seed (Theta in deg):\n\n| scheme | dt/limit |";
  const auto& s0 = j["rows"][0]["seeds"];
  for (const auto& s : s0) m << " seed " << s["seed"].get<int>() << " |";
  m << "\n|---|---|";
  for (std::size_t k = 0; k < s0.size(); ++k) m << "---|";
  m << "\n";
  for (const auto& r : j["rows"]) {
    m << "| " << r["variant"].get<std::string>() << " | " << g3(r["dt_over_limit"]) << " |";
    for (const auto& s : r["seeds"]) m << " " << (s["ok"].get<bool>() ? g3(s["theta_mean_deg"]) : "failed") << " |";
    m << "\n";
  }
  return m.str();
}

}  // namespace granular::bench::accuracy
