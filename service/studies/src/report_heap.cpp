// The heap sections of the report: Phi against the grain count on an unbounded plane,
// heap mass and avalanches on a platform (figs. 4, 5), Phi(S) at constant grain mass (fig. 6).
#include <cmath>
#include <map>
#include <sstream>

#include "granular/plot/svg.hpp"
#include "heap/heap.hpp"
#include "plan.hpp"
#include "report.hpp"

namespace granular::studies {

using namespace scenes;
using plot::PlotSpec;
using plot::Series;

HeapGrowthFindings report_heap_growth(const Runs& runs, const std::filesystem::path& out) {
  std::ostringstream hg_csv;
  hg_csv << "model,seed,grains_on_platform,phi_deg,phi_err_deg\n";
  PlotSpec hg{"Heap slope Phi against the number of grains (unbounded plane)", "grains on the plane N (count)", "Phi (deg)", {}, false, false, 760, 440};
  HeapGrowthFindings f;
  for (const auto* r : runs.select("heap_growth")) {
    const auto m = r->params.grains.model;
    std::vector<double> t;
    // phi samples are recorded at rest; grains_on_platform at the sampling interval:
    // pair each phi with the latest grain count.
    const auto phi = samples_of(*r, "phi", &t);
    std::vector<double> tn;
    const auto n = samples_of(*r, "grains_on_platform", &tn);
    Series s{r->params.seed == 1 ? model_label(r->params) + ", N = " + std::to_string(r->params.grains.count) : "", {}, {}, {}, false};
    std::size_t k = 0;
    for (std::size_t i = 0; i < phi.size(); ++i) {
      while (k + 1 < tn.size() && tn[k + 1] <= t[i]) ++k;
      const double ni = tn.empty() ? 0.0 : n[k];
      hg_csv << model_label(r->params) << ',' << r->params.seed << ',' << ni << ',' << phi[i] << ",\n";
      s.x.push_back(ni), s.y.push_back(phi[i]);
    }
    if (r->params.seed == 1) hg.series.push_back(s);
    if (r->error.empty() && r->get("phi_grains", 0) > 0) {
      // Window means (the heap scene's (0.4 .. 0.5] and (0.8 .. 1] of the final count):
      // single samples jump by several degrees from drop to drop.
      const double half = r->get("phi_half_mean_deg", r->get("phi_half_deg")), full = r->get("phi_mean_deg", r->get("phi_deg"));
      f.phi_half[m].push_back(half);
      f.phi_half_by_n[{m, r->params.grains.count}].push_back(half);
      f.phi_full[m].push_back(full);
      f.phi_change[m].push_back(full - half);
    }
  }
  write_file(out / "heap_growth.svg", plot::render_plot(hg));
  write_file(out / "heap_growth.csv", hg_csv.str());
  // Phi(N) (issue 15, item 3; standard: one heap per N): the final window's Phi per final
  // grain count, mean ± standard error over seeds.
  std::map<std::pair<std::string, int>, std::vector<double>> by_n;
  for (const auto* r : runs.select("heap_growth"))
    if (r->error.empty() && r->get("phi_grains", 0) > 0)
      by_n[{model_label(r->params), r->params.grains.count}].push_back(r->get("phi_mean_deg", r->get("phi_deg")));
  std::ostringstream pn_csv;
  pn_csv << "model,grains,phi_mean_deg,phi_sd_deg,phi_sem_deg,n\n";
  PlotSpec pn{"Phi(N): heap slope on an unbounded plane, mean ± s.e. over seeds (no bar: n = 1)",
              "final grain count N (count)", "Phi (deg)", {}, true, false, 760, 440};
  std::map<std::string, Series> per_model;
  for (const auto& [key, v] : by_n) {
    const auto m = mean_sd(v);
    pn_csv << key.first << ',' << key.second << ',' << m.mean << ',' << csv_error(m.sd, m.n) << ',' << csv_error(m.sem, m.n) << ','
           << m.n << '\n';
    auto& s = per_model.try_emplace(key.first, Series{key.first, {}, {}, {}, true}).first->second;
    s.x.push_back(key.second), s.y.push_back(m.mean), s.y_err.push_back(seed_error(m));
  }
  for (auto& [label, s] : per_model) pn.series.push_back(s);
  write_file(out / "phi_n.svg", plot::render_plot(pn));
  write_file(out / "phi_n.csv", pn_csv.str());
  return f;
}

namespace {

/// Fig. 5 and avalanche_histogram.csv: the pooled composite sizes in log bins, with the
/// least-squares line (count-weighted, at its own intercept) and the paper's exponent drawn
/// through the bins' count-weighted centre (the point every weighted line passes through).
/// Before, both lines started at the first bin: the fit's line (m = -2.06 unweighted) then
/// ran below the middle bins.
void avalanche_size_figure(const AvalancheFindings& f, const std::filesystem::path& out) {
  std::ostringstream hist_csv;
  PlotSpec fig5{"Fig. 5: avalanche size distribution (composite, all seeds pooled)", "N_A (grains)", "h(N_A) (1/grains: fraction per unit size)", {}, true, true, 760, 460};
  Series h{"log-binned histogram", {}, {}, {}, true};
  hist_csv << "lo,hi,centre,count,density\n";
  double sw = 0, cx = 0, cy = 0;  // count-weighted centre in log10
  for (const auto& b : log_histogram(f.sizes_composite)) {
    hist_csv << b.lo << ',' << b.hi << ',' << b.centre << ',' << b.count << ',' << b.density << '\n';
    if (b.count > 0) {
      h.x.push_back(b.centre), h.y.push_back(b.density), h.y_err.push_back(b.density / std::sqrt(b.count));
      sw += b.count, cx += b.count * std::log10(b.centre), cy += b.count * std::log10(b.density);
    }
  }
  fig5.series.push_back(h);
  if (!h.x.empty()) {
    cx /= sw, cy /= sw;
    // The line of slope m through (10^x0, 10^y0) in log-log.
    auto line = [&](double m, double x0, double y0, const std::string& label) {
      Series l{label, {}, {}, {}, false};
      for (double x = 1; x <= h.x.back() * 1.01; x *= 1.2) l.x.push_back(x), l.y.push_back(std::pow(10.0, y0 + m * (std::log10(x) - x0)));
      return l;
    };
    if (f.pooled_lsq.ok)
      fig5.series.push_back(line(f.pooled_lsq.exponent, 0.0, f.pooled_lsq.log10_at_1,
                                 "least squares (count-weighted): m = " + f3(f.pooled_lsq.exponent, 2) + " ± " + f3(f.pooled_lsq.error, 2)));
    fig5.series.push_back(line(-1.4, cx, cy, "paper: m = -1.4"));
  }
  write_file(out / "fig5_avalanche_sizes.svg", plot::render_plot(fig5));
  write_file(out / "avalanche_histogram.csv", hist_csv.str());
}

}  // namespace

AvalancheFindings report_platform(const Runs& runs, const std::filesystem::path& out) {
  std::ostringstream hm_csv, av_csv;
  hm_csv << "model,seed,t,heap_mass\n";
  av_csv << "model,seed,t,size_grains,mass\n";
  const auto platform_runs = runs.select("heap_platform");
  const double P_used = platform_runs.empty() ? 0.0 : heap_spec(platform_runs.front()->params).platform_length;
  PlotSpec fig4{"Fig. 4: heap mass on a platform" + (platform_runs.empty() ? std::string(" (not run)") : " of length P = " + f3(P_used, 0) + " L (composite, seed 1)"),
                "t (T)", "m_h (M)", {}, false, false, 760, 440};
  AvalancheFindings f;
  for (const auto* r : platform_runs) {
    const auto m = r->params.grains.model;
    std::vector<double> t;
    const auto mh = samples_of(*r, "heap_mass", &t);
    for (std::size_t i = 0; i < mh.size(); ++i) hm_csv << model_label(r->params) << ',' << r->params.seed << ',' << t[i] << ',' << mh[i] << '\n';
    if (r->params.seed == 1 && m == GrainModel::composite) fig4.series.push_back({"composite", t, mh, {}, false});
    std::vector<double> sizes;
    for (const auto& e : r->events)
      if (e.type == "avalanche") {
        double n = 0, mass = 0;
        for (const auto& [k, v] : e.fields) {
          if (k == "size_grains") n = v;
          if (k == "mass") mass = v;
        }
        av_csv << model_label(r->params) << ',' << r->params.seed << ',' << e.t << ',' << n << ',' << mass << '\n';
        sizes.push_back(n);
      }
    f.counts[m].push_back(static_cast<double>(sizes.size()));
    f.decades[m].push_back(decades_spanned(sizes));
    const auto mle = fit_power_law_mle(sizes);
    if (mle.ok) f.mle[m].push_back(mle.exponent);
    const auto lsq = fit_power_law_lsq(sizes);
    if (lsq.ok) f.lsq[m].push_back(lsq.exponent);
    if (m == GrainModel::composite) f.sizes_composite.insert(f.sizes_composite.end(), sizes.begin(), sizes.end());
  }
  write_file(out / "fig4_heap_mass.svg", plot::render_plot(fig4));
  write_file(out / "heap_mass.csv", hm_csv.str());
  write_file(out / "avalanches.csv", av_csv.str());
  f.pooled_mle = fit_power_law_mle(f.sizes_composite);
  f.pooled_lsq = fit_power_law_lsq(f.sizes_composite);
  avalanche_size_figure(f, out);
  return f;
}

PhiShapeFindings report_phi_shape(const Runs& runs, const HeapGrowthFindings& growth, const std::filesystem::path& out) {
  PhiShapeFindings f;
  f.stiffened = phi_shape_analyse(runs.select("phi_shape"));
  std::ostringstream psc;
  psc << "series,Y,L_over_r,S,seed,phi_mean_deg,phi_mean_sd_deg,phi_last_deg,error\n";
  for (const char* tag : {"phi_shape", "phi_shape_paper_y"})
    for (const auto* r : runs.select(tag))
      psc << tag << ',' << r->params.material.Y << ',' << r->params.grains.L_over_r << ',' << shape_value(r->params.grains.L_over_r)
          << ',' << r->params.seed << ',' << r->get("phi_mean_deg", std::nan("")) << ',' << r->get("phi_mean_sd_deg", std::nan(""))
          << ',' << r->get("phi_deg", std::nan("")) << ",\"" << r->error << "\"\n";
  write_file(out / "phi_shape.csv", psc.str());
  // Fig. 6's sphere line: the heap_growth spheres whose half-count window holds the Phi(S)
  // heaps' grain count (N = 2 x that count; the plans keep it so). Heaps of other N would not
  // be "the same grain count", and without Phi(S) runs there is no count to match.
  int shape_count = 0;
  for (const auto* r : runs.select("phi_shape")) shape_count = r->params.grains.count;
  const auto same = growth.phi_half_by_n.find({GrainModel::sphere, 2 * shape_count});
  const auto sphere_phi = same == growth.phi_half_by_n.end() ? MeanSd{} : mean_sd(same->second);
  f.paper_y = phi_shape_analyse(runs.select("phi_shape_paper_y"));
  PlotSpec fig6{"Fig. 6: Phi(S) at constant grain mass, mean ± s.e. over seeds (no bar: n = 1)",
                "shape value S (dimensionless)", "Phi (deg)", {}, false, false, 760, 460};
  const std::string material = ", Y x " + f3(phi_shape_stiffening(kThinnestCornerRatio), 0);
  Series b{"L/r <= 9.657 (paper: circles)" + material, {}, {}, {}, true}, a{"L/r >= 9.657 (paper: +)" + material, {}, {}, {}, true};
  for (const auto& p : f.stiffened.below) b.x.push_back(p.x), b.y.push_back(p.y.mean), b.y_err.push_back(seed_error(p.y));
  for (const auto& p : f.stiffened.above) a.x.push_back(p.x), a.y.push_back(p.y.mean), a.y_err.push_back(seed_error(p.y));
  fig6.series.push_back(b);
  fig6.series.push_back(a);
  Series py{"paper's Y (thinner corners end on the overlap limit)", {}, {}, {}, true};
  for (const auto& p : f.paper_y.below) py.x.push_back(p.x), py.y.push_back(p.y.mean), py.y_err.push_back(seed_error(p.y));
  if (!py.x.empty()) fig6.series.push_back(py);
  if (sphere_phi.n > 0)
    fig6.series.push_back({"spheres (Haff-Werner), same grain count (Phi at N/2 of N = " + std::to_string(2 * shape_count) +
                               " heaps, n = " + std::to_string(sphere_phi.n) + ")",
                           {0.0, kShapeMax}, {sphere_phi.mean, sphere_phi.mean}, {}, false});
  write_file(out / "fig6_phi_shape.svg", plot::render_plot(fig6));
  return f;
}

}  // namespace granular::studies
