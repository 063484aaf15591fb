// What every report section shares: the run lookup, number formatting, file output, and
// the snapshots of the runs' final states.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "drum/drum.hpp"
#include "granular/plot/svg.hpp"
#include "report.hpp"

namespace granular::studies {

using namespace scenes;

std::vector<const RunOutput*> Runs::select(const std::string& tag) const {
  std::vector<const RunOutput*> v;
  for (const auto& r : all)
    if (r.tag == tag) v.push_back(&r);
  return v;
}

std::vector<const RunOutput*> Runs::select(const std::string& tag, GrainModel model) const {
  std::vector<const RunOutput*> v;
  for (const auto* r : select(tag))
    if (r->params.grains.model == model) v.push_back(r);
  return v;
}

std::string f3(double v, int prec) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

std::string pm(const MeanSd& m, int prec) {
  if (m.n == 0) return "- (not run or no result)";
  if (m.n == 1) return f3(m.mean, prec) + " (n = 1)";
  return f3(m.mean, prec) + " ± " + f3(m.sd, prec) + " (n = " + std::to_string(m.n) + ")";
}

double seed_error(const MeanSd& m) { return m.n > 1 ? m.sem : std::nan(""); }

std::string csv_error(double e, std::size_t n) {
  if (n < 2) return "";
  std::ostringstream s;
  s << e;
  return s.str();
}

std::string model_label(const ScenarioParams& p) {
  if (p.grains.model == GrainModel::composite) return "composite";
  return "sphere_" + std::string(engine::friction_name(p.grains.friction));
}

void write_file(const std::filesystem::path& p, const std::string& s) {
  std::ofstream f(p);
  f << s;
}

std::vector<double> samples_of(const RunOutput& r, const std::string& name, std::vector<double>* t) {
  std::vector<double> v;
  for (const auto& s : r.samples)
    if (s.name == name) {
      v.push_back(s.value);
      if (t) t->push_back(s.t);
    }
  return v;
}

// One run is enough (the unit variants have seed 1 alone, kUnitsVariantSeeds; paper_drum one
// seed a model): the 2 deg floor is above a run's own block-averaged error (0.7-0.9 deg at
// Omega_0 in theta_omega).
bool reads_as(const MeanSd& m, double paper) { return m.n >= 1 && std::fabs(m.mean - paper) <= std::max(2.0 * m.sem, 2.0); }

void write_snapshots(const Runs& runs, double omega0, const std::filesystem::path& out) {
  for (const auto& r : runs.all) {
    if (r.params.seed != 1 || r.final_frame.x.empty()) continue;
    std::string name, what;  // the file, and its title: what the frame shows
    if (r.tag == "theta_omega" && drum_spec(r.params).omega == omega0)
      name = "snapshot_drum_", what = "drum, Omega = " + f3(omega0, 5) + " 1/T";
    if (r.tag == "paper_drum")
      name = "snapshot_paper_drum_", what = "fig. 2's drum on the paper's material, Omega = " + f3(drum_spec(r.params).omega, 5) + " 1/T";
    if (r.tag == "heap_growth") name = "snapshot_heap_", what = "heap on an unbounded plane";
    if (r.tag == "heap_platform") name = "snapshot_platform_", what = "heap on a platform";
    if (name.empty()) continue;
    const auto& f = r.final_frame;
    const std::string title = what + ", " + model_label(r.params) + ", seed 1, last frame (walls grey)";
    write_file(out / (name + model_label(r.params) + ".svg"), plot::render_snapshot({f.t, f.x, f.y, f.radius, f.grain}, title));
  }
}

}  // namespace granular::studies
