// Beverloo's law in the silo (label "long"): the steady flow rate W over six orifice widths
// per grain model (one run per seed), fitted with W = C (D_o - k d)^(3/2); prints the
// table, the fit, a blocking check of the errors and, where an orifice ran with two or more
// seeds, whether the seeds agree within those errors; with GRANULAR_SILO_STUDY_DIR set it
// writes beverloo.csv and beverloo.svg there (docs/silo/, docs/scenes.md "Beverloo's law").
// With GRANULAR_SILO_STUDY_FROM set to such a CSV the (orifice, seed) runs it has are read
// from it, only the others run: the fit, its checks and the figure are redone from the
// table, and a study grows by one orifice or one seed at the cost of one run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "granular/plot/svg.hpp"
#include "granular/scenes/scenario.hpp"
#include "silo/flow.hpp"
#include "silo/silo.hpp"

using namespace granular::scenes;

namespace {

struct Point {
  std::uint64_t seed = 0;
  double orifice = 0, rate = 0, error = 0, window = 0, grains = 0, clogs = 0, max_overlap = 0, wall_seconds = 0;
  std::vector<double> blocked_errors;  ///< the rate's error from 4, 5, 10, 20 blocks of the sampled mass
  std::string failure;
};

constexpr int kBlockings[] = {4, 5, 10, 20};

double value(const Summary& s, const std::string& name) {
  for (const auto& [k, v] : s)
    if (k == name) return v;
  return NAN;
}

/// The study's silo: the quick preset (its material, Y = alpha = 1e5), a silo of width W,
/// `count` grains, `discharge` T after the gate opens of which the first `transient` are
/// left out, 10 blocks, one engine thread. Clogs do not end the run; the window ends at
/// the first one.
ScenarioParams study_silo(GrainModel model, double width, int count, double orifice, double discharge, double transient,
                          std::uint64_t seed) {
  ScenarioParams p = *preset("silo", "quick");
  use_model(p, model);
  p.seed = seed;
  p.threads = 1;
  p.grains.count = count;
  auto& s = silo_spec(p);
  s.width = width;
  s.orifice = orifice;
  s.transient = transient;
  s.end_on_clog = false;
  s.blocks = 10;
  p.duration.sim_time = discharge;
  p.sampling.interval = 1.0;
  return p;
}

/// Errors of the window's mean rate from `nb` blocks of the 1 T samples of discharged_mass
/// (standard deviation of the block rates over sqrt(nb)): if blocks are long against the
/// flow's correlation time, the error does not grow with the block length.
double blocked_error(const std::vector<double>& t, const std::vector<double>& m, int nb) {
  if (t.size() < 2) return NAN;
  const std::size_t per = (t.size() - 1) / static_cast<std::size_t>(nb);
  if (per == 0) return NAN;
  std::vector<double> r;
  for (std::size_t k = 0; k < static_cast<std::size_t>(nb); ++k)
    r.push_back((m[(k + 1) * per] - m[k * per]) / (t[(k + 1) * per] - t[k * per]));
  double mean = 0, ss = 0;
  for (double x : r) mean += x / nb;
  for (double x : r) ss += (x - mean) * (x - mean);
  return std::sqrt(ss / (nb - 1) / nb);
}

Point run_point(const ScenarioParams& p) {
  Point pt;
  pt.orifice = silo_spec(p).orifice;
  pt.seed = p.seed;
  auto built = ScenarioRun::build(p);
  if (auto* e = std::get_if<BuildError>(&built)) {
    pt.failure = e->pointer + ": " + e->message;
    return pt;
  }
  auto& run = std::get<ScenarioRun>(built);
  std::vector<double> sample_t, sample_m;
  while (!run.finished()) {
    run.advance(200000);
    for (const auto& smp : run.drain_samples())
      if (smp.name == "discharged_mass") sample_t.push_back(smp.t), sample_m.push_back(smp.value);
    run.drain_events();
  }
  // A scene's own failure (e.g. a silo full to its walls) ends the run between steps: the
  // status of a finished run says it.
  if (const auto st = run.advance(0); !st.ok) pt.failure = st.reason;
  const auto s = run.summary();
  pt.rate = value(s, "flow_rate_mean"), pt.error = value(s, "flow_rate_err");
  const double a = value(s, "flow_window_start"), b = value(s, "flow_window_end");
  pt.window = b - a;
  pt.grains = value(s, "flow_window_grains"), pt.clogs = value(s, "clogs");
  pt.max_overlap = value(s, "max_overlap"), pt.wall_seconds = value(s, "wall_seconds");
  std::vector<double> wt, wm;
  for (std::size_t i = 0; i < sample_t.size(); ++i)
    if (sample_t[i] >= a - 1e-6 && sample_t[i] <= b + 1e-6) wt.push_back(sample_t[i]), wm.push_back(sample_m[i]);
  for (int nb : kBlockings) pt.blocked_errors.push_back(blocked_error(wt, wm, nb));
  return pt;
}

/// A failure message as one CSV field (no commas, no line breaks).
std::string unquoted(std::string s) {
  for (char& c : s)
    if (c == ',' || c == '\n') c = ';';
  return s;
}

/// The points of a table written by write_outputs, by (model, D_o/d rounded to 1e-6, seed).
using Table = std::map<std::tuple<std::string, long long, std::uint64_t>, Point>;
long long orifice_key(double orifice_over_d) { return std::llround(orifice_over_d * 1e6); }

Table read_table(const std::string& path) {
  Table t;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (f.size() < 10) continue;
    const auto num = [](const std::string& x) { return std::strtod(x.c_str(), nullptr); };
    Point pt;
    pt.orifice = num(f[2]), pt.rate = num(f[4]), pt.error = num(f[5]), pt.window = num(f[6]);
    pt.grains = num(f[7]), pt.clogs = num(f[8]), pt.max_overlap = num(f[9]), pt.wall_seconds = NAN;
    pt.blocked_errors.assign(std::size(kBlockings), NAN);
    if (f.size() > 16) pt.failure = f[16];
    // Tables before the seed column ran seed 11 only.
    pt.seed = f.size() > 17 ? std::strtoull(f[17].c_str(), nullptr, 10) : 11;
    t[{f[0], orifice_key(num(f[3])), pt.seed}] = pt;
  }
  return t;
}

/// The shortest window whose 10 blocks are still long against the flow's correlation
/// time (the blocking check printed with every point: errors from blocks of 2 T to 10 T
/// agree): 20 T. A clog ends the window (the law is for a flowing silo); an orifice whose
/// window a clog cut shorter is reported and left out of the fit.
constexpr double kMinWindow = 20.0;
/// Beverloo's law asks for at least 5 orifice widths.
constexpr std::size_t kMinOrifices = 5;

struct Study {
  GrainModel model;
  const char* name;
  double width;
  int count;
  std::vector<double> orifice_over_d;
  double discharge, transient;
  std::vector<std::uint64_t> seeds;
};

struct Result {
  const Study* study = nullptr;
  double d = 0;
  std::vector<Point> points;  ///< every run, orifice by orifice, seed by seed
  std::vector<Point> fitted;  ///< per orifice the mean over its steady seeds
  BeverlooFit fit;
};

bool steady(const Point& pt) { return pt.failure.empty() && pt.window >= kMinWindow && pt.error > 0; }

std::vector<Result>& results() {
  static std::vector<Result> all;
  return all;
}

void run_study(const Study& st) {
  Result res;
  res.study = &st;
  ScenarioParams probe = *preset("silo", "quick");
  use_model(probe, st.model);
  const double d = res.d = silo_grain_width(probe.grains);
  std::printf("%s: d = %.4f L, W = %.0f L, %d grains, window %.0f-%.0f T after the gate opens\n", st.name, d, st.width,
              st.count, st.transient, st.discharge);
  std::printf("  D_o/d  seed   D_o (L)   W (M/T)   err (M/T)  window (T)  grains  clogs  max_overlap  wall (s)  "
              "err from 4/5/10/20 blocks\n");
  std::vector<double> D, W, E;
  const char* from = std::getenv("GRANULAR_SILO_STUDY_FROM");
  const Table table = from ? read_table(from) : Table{};
  // Seeds that agree within their errors: z = (W_a - W_b)/sqrt(e_a^2 + e_b^2) of each
  // orifice's steady seeds against the first one, sum of z^2 over such pairs.
  double seed_chi2 = 0;
  int seed_pairs = 0;
  // One run at a time, one engine thread each (the engine's results do not depend on it).
  for (double x : st.orifice_over_d) {
    std::vector<const Point*> ok;
    for (std::uint64_t seed : st.seeds) {
      const auto it = table.find({st.name, orifice_key(x), seed});
      const Point pt = it != table.end() ? it->second
                                         : run_point(study_silo(st.model, st.width, st.count, x * d, st.discharge,
                                                                st.transient, seed));
      std::printf("  %5.2f  %4llu  %8.3f  %8.3f  %9.3f  %10.2f  %6.0f  %5.0f  %11.3f  %8.0f ", pt.orifice / d,
                  static_cast<unsigned long long>(pt.seed), pt.orifice, pt.rate, pt.error, pt.window, pt.grains,
                  pt.clogs, pt.max_overlap, pt.wall_seconds);
      for (double e : pt.blocked_errors) std::printf(" %.2f", e);
      std::printf("%s%s\n", steady(pt) ? "" : "  (not fitted: clogged or failed) ", pt.failure.c_str());
      std::fflush(stdout);
      EXPECT_TRUE(pt.failure.empty()) << pt.failure;
      res.points.push_back(pt);
    }
    for (std::size_t i = res.points.size() - st.seeds.size(); i < res.points.size(); ++i)
      if (steady(res.points[i])) ok.push_back(&res.points[i]);
    if (ok.empty()) continue;
    // The seeds' mean, with the error of a mean of independent runs (equal windows).
    Point mean = *ok.front();
    const double n = static_cast<double>(ok.size());
    double var = 0;
    mean.rate = 0;
    for (const Point* p : ok) mean.rate += p->rate / n, var += p->error * p->error;
    mean.error = std::sqrt(var) / n;
    for (std::size_t i = 1; i < ok.size(); ++i) {
      const double z = (ok[i]->rate - ok[0]->rate) / std::hypot(ok[i]->error, ok[0]->error);
      seed_chi2 += z * z, ++seed_pairs;
    }
    if (ok.size() > 1)
      std::printf("  %5.2f  mean of %zu seeds: %8.3f +- %.3f\n", x, ok.size(), mean.rate, mean.error);
    D.push_back(mean.orifice), W.push_back(mean.rate), E.push_back(mean.error);
    res.fitted.push_back(mean);
  }
  if (seed_pairs > 0) {
    std::printf("  seeds against each other: sum z^2 = %.2f for %d pairs\n", seed_chi2, seed_pairs);
    // Errors that are honest give sum z^2 ~ chi2 with seed_pairs dof: the same 3 sd bound.
    EXPECT_LT(seed_chi2, seed_pairs + 3.0 * std::sqrt(2.0 * seed_pairs)) << "seeds disagree beyond their errors";
  }
  EXPECT_GE(D.size(), kMinOrifices) << "orifices with a steady window";
  res.fit = fit_beverloo(D, W, E, d);
  const auto& fit = res.fit;
  EXPECT_TRUE(fit.ok) << fit.reason;
  if (fit.ok) {
    std::printf("  fit W = C (D_o - k d)^1.5: C = %.4f +- %.4f M/T/L^1.5, k = %.3f +- %.3f, chi2 = %.2f for %d dof\n",
                fit.C, fit.C_err, fit.k, fit.k_err, fit.chi2, fit.dof);
    std::printf("  C / (rho sqrt(g)) = %.4f +- %.4f\n", fit.C / (probe.grains.density * std::sqrt(probe.material.g)),
                fit.C_err / (probe.grains.density * std::sqrt(probe.material.g)));
    std::printf("  residuals / err:");
    for (double r : fit.residuals) std::printf(" %+.2f", r);
    std::printf("\n");
    std::fflush(stdout);
    // Beverloo's law within the errors: no residual beyond 3 errors, and chi2 within 3 sd
    // of its mean dof (sd sqrt(2 dof)) - a fit that fails these does not describe the data.
    for (double r : fit.residuals) EXPECT_LT(std::fabs(r), 3.0);
    EXPECT_LT(fit.chi2, fit.dof + 3.0 * std::sqrt(2.0 * fit.dof));
    // k of order 1.5 for disks in published 2D work (physics.md); the issue asks for 1..3:
    // k within 2 of its errors of [1, 3], and an error small enough for that to say
    // something (docs/scenes.md, "Beverloo's law", has what each model gives).
    EXPECT_LT(fit.k_err, 0.75);
    EXPECT_GT(fit.k + 2.0 * fit.k_err, 1.0);
    EXPECT_LT(fit.k - 2.0 * fit.k_err, 3.0);
  }
  results().push_back(std::move(res));
}

/// The law made straight: (W/C)^(2/3)/d = D_o/d - k for every model, points with errors
/// and each model's fitted line, which meets the axis at its k.
void write_outputs(const std::string& dir, const std::vector<Result>& all) {
  namespace plot = granular::plot;
  std::ofstream csv(dir + "/beverloo.csv");
  csv.precision(10);  // enough for GRANULAR_SILO_STUDY_FROM to redo the fit to ~1e-9
  csv << "model,d,orifice,orifice_over_d,rate,rate_err,window,grains,clogs,max_overlap,C,C_err,k,k_err,chi2,dof,failure,"
         "seed\n";
  plot::PlotSpec spec;
  spec.title = "Beverloo's law in the silo, exponent 3/2: (W/C)^(2/3) / d = D_o / d - k";
  spec.x_label = "D_o / d";
  spec.y_label = "(W / C)^(2/3) / d";
  for (const auto& r : all) {
    const auto& f = r.fit;
    plot::Series pts, line;
    pts.markers = true;
    char label[96];
    std::snprintf(label, sizeof label, "%s: k = %.2f +- %.2f", r.study->name, f.k, f.k_err);
    pts.label = label;  // the fitted line, in its points' colour, has none: the legend stays small
    double x_max = 0;
    for (const auto& pt : r.points) {
      csv << r.study->name << ',' << r.d << ',' << pt.orifice << ',' << pt.orifice / r.d << ',' << pt.rate << ','
          << pt.error << ',' << pt.window << ',' << pt.grains << ',' << pt.clogs << ',' << pt.max_overlap << ',' << f.C
          << ',' << f.C_err << ',' << f.k << ',' << f.k_err << ',' << f.chi2 << ',' << f.dof << ','
          << unquoted(pt.failure) << ',' << pt.seed << '\n';
    }
    for (const auto& pt : r.fitted) {
      if (!f.ok || !(pt.rate > 0)) continue;
      const double y = std::pow(pt.rate / f.C, 2.0 / 3.0) / r.d;
      pts.x.push_back(pt.orifice / r.d), pts.y.push_back(y), pts.y_err.push_back(2.0 / 3.0 * y * pt.error / pt.rate);
      x_max = std::max(x_max, pt.orifice / r.d);
    }
    if (!f.ok) continue;
    line.x = {f.k, x_max * 1.05}, line.y = {0.0, x_max * 1.05 - f.k};
    line.colour = static_cast<int>(spec.series.size());
    spec.series.push_back(pts), spec.series.push_back(line);
  }
  std::ofstream(dir + "/beverloo.svg") << plot::render_plot(spec);
}

/// Writes the table and the figure of the models that ran (with GRANULAR_SILO_STUDY_DIR).
class StudyOutput : public ::testing::Environment {
 public:
  void TearDown() override {
    if (const char* dir = std::getenv("GRANULAR_SILO_STUDY_DIR"); dir && !results().empty()) write_outputs(dir, results());
  }
};
const auto* const kOutput = ::testing::AddGlobalTestEnvironment(new StudyOutput);

// Orifices from where clogs stop cutting the window short up to W/D_o ~ 4.6: over a wider
// orifice the crater moves faster than sqrt(g d), recycled grains are put only beside it,
// pile up at the walls and fill the silo to their top (spheres through 10 d in W = 100, the
// run's end after 31 T of discharge; through 12 d after 16 T). A bed ~1.5 D_o deep at the
// largest.
TEST(SiloBeverloo, SpheresFollowTheLawWithExponentThreeHalves) {
  static const Study spheres{GrainModel::sphere, "spheres", 100.0, 750, {4.5, 5, 6, 7, 8, 9}, 50.0, 10.0, {11}};
  run_study(spheres);
}

TEST(SiloBeverloo, CompositeGrainsFollowTheLawWithExponentThreeHalves) {
  static const Study composite{GrainModel::composite, "composite", 150.0, 570, {7, 8, 9, 10, 11, 12}, 50.0, 10.0, {11, 12}};
  run_study(composite);
}

}  // namespace
