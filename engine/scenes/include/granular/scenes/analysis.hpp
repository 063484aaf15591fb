// Pure analysis functions for the drum and heap observables (no engine state): slope
// Theta, surface layer, heap profile and slope Phi, power-law fits of avalanche sizes,
// the fit Omega ~ (Theta - Theta_c)^m, and the composite grain's shape value S.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace granular::scenes {

// ---- shape value S = 1 - R_min/R_max of a composite grain (x = L/r) ----
/// L/r at which the central sphere leaves the cover of the corner spheres: 4 (1 + sqrt 2).
inline constexpr double kShapeRatioMax = 9.65685424949238;
/// S at kShapeRatioMax, the maximum S_m of the shape value.
inline constexpr double kShapeMax = 0.25547916179456576;
/// S(x) for x = L/r > 2.
double shape_value(double L_over_r);
/// Inverse of shape_value on one branch: x <= 9.657 (above = false) or x >= 9.657.
/// S must lie in (0, S_m]; the lower branch starts at x = 2.
double ratio_from_shape(double S, bool above);
/// Mass of a composite grain of side L (unit: L), ratio x = L/r and density rho (unit: M/L^2):
/// four corner disks of radius r and one central disk of radius L/sqrt(2) - r.
double composite_mass(double L, double L_over_r, double rho);
/// Density factor that gives a grain of ratio x the mass of the reference ratio x_ref at the
/// same L (the paper's fixed-mass shape scan). Independent of L.
double fixed_mass_density_factor(double L_over_r, double reference_L_over_r = 4.0);

// ---- drum ----
/// Slope Theta (unit: rad) as the paper defines it: the angle between gravity (-y) and the
/// line from the drum centre to the centre of mass, positive towards -x, the side a
/// clockwise-rotating drum lifts (as in the LAMMPS reference).
double drum_theta(double com_x, double com_y, double centre_x, double centre_y);

/// Indices of the grains forming the free-surface layer. Grain centres are rotated
/// counter-clockwise by theta about the drum centre so the mean surface is horizontal; in columns of width
/// `column_width` (unit: L) along the surface, a grain belongs to the layer when its
/// centre lies within `depth` (unit: L) of the highest centre in its column.
std::vector<std::size_t> surface_layer(std::span<const double> x, std::span<const double> y,
                                       double centre_x, double centre_y, double theta_rad,
                                       double column_width, double depth);

// ---- heap ----
struct HeapProfile {
  std::vector<double> x;  ///< column centres (unit: L)
  std::vector<double> h;  ///< highest point of any sphere in the column above base (unit: L); 0 = empty
};
/// Top surface of the spheres (x, y, radius) in columns of width `column_width`
/// spanning [x_lo, x_hi], measured above `base_y`.
HeapProfile heap_profile(std::span<const double> x, std::span<const double> y, std::span<const double> r,
                         double x_lo, double x_hi, double column_width, double base_y);

struct SlopeFit {
  bool ok = false;
  double phi_deg = 0.0;        ///< mean of the two flank angles
  double phi_err_deg = 0.0;    ///< half the quadrature sum of the flank errors
  double left_deg = 0.0, left_err_deg = 0.0;
  double right_deg = 0.0, right_err_deg = 0.0;
  double tip_x = 0.0, height = 0.0;
  std::size_t left_points = 0, right_points = 0;
  std::string reason;          ///< why not ok
};
/// Heap slope Phi from straight-line fits h = a + b x to each flank. A column belongs to a
/// flank when its height lies in [foot_fraction H, (1 - tip_fraction) H], H being the
/// tip height: the rounded tip and the foot (where the heap meets the plane or spills
/// over the platform edge) are excluded. Each flank needs 3 columns.
SlopeFit heap_slope(const HeapProfile& profile, double tip_fraction = 0.2, double foot_fraction = 0.2);

// ---- avalanches on a finite platform ----
struct Avalanche {
  double start = 0.0;   ///< time of its first loss (unit: T)
  double end = 0.0;     ///< time of its last loss (unit: T)
  std::int64_t grains = 0;  ///< N_A, grains lost
  double mass = 0.0;    ///< mass lost (unit: M)
};
/// Splits a time-ordered sequence of grain losses (over the platform edges) into
/// avalanches: an avalanche is a maximal run of losses in which no two consecutive losses
/// are more than `quiet` apart (unit: T). A gap longer than `quiet` closes it; a gap of
/// exactly `quiet` does not. Losses at the same time belong to the same avalanche. Plain
/// data, so a checkpoint stores it field by field.
struct AvalancheDetector {
  double quiet = 0.0;
  bool open = false;
  Avalanche current;

  /// Closes the open avalanche if the time since its last loss exceeds `quiet`.
  std::optional<Avalanche> poll(double t) {
    if (open && t - current.end > quiet) return flush();
    return std::nullopt;
  }
  /// One grain of mass m lost at time t (t not before the previous loss). Returns the
  /// avalanche this loss closed (the previous one, when the gap exceeds `quiet`).
  std::optional<Avalanche> loss(double t, double m) {
    auto closed = poll(t);
    if (!open) {
      open = true;
      current = Avalanche{t, t, 0, 0.0};
    }
    current.end = t;
    ++current.grains;
    current.mass += m;
    return closed;
  }
  /// Closes the open avalanche regardless of the time (end of the run).
  std::optional<Avalanche> flush() {
    if (!open) return std::nullopt;
    open = false;
    return current;
  }
};

// ---- power laws h(N) ~ N^m of discrete sizes N >= 1 ----
struct PowerLawFit {
  bool ok = false;
  double exponent = 0.0;   ///< m (negative for a decaying distribution)
  double error = 0.0;      ///< one standard error of m
  double x_min = 1.0;      ///< lower cut-off used
  std::size_t n_tail = 0;  ///< samples >= x_min
  double log10_at_1 = 0.0; ///< LSQ: the fitted line's log10 density at size 1 (its intercept)
  double ks = 0.0;         ///< Kolmogorov-Smirnov distance of the fit (MLE)
  std::string reason;
};
/// Discrete maximum likelihood (Clauset, Shalizi & Newman, SIAM Rev. 51, 661 (2009)):
/// maximises -n ln zeta(alpha, x_min) - alpha sum ln x over alpha; error from the observed
/// Fisher information. x_min <= 0 chooses the cut-off minimising the KS distance over the
/// distinct values that leave at least `min_tail` samples.
PowerLawFit fit_power_law_mle(std::span<const double> sizes, double x_min = 0.0, std::size_t min_tail = 10);

struct LogBin {
  double lo = 0.0, hi = 0.0;  ///< integer sizes lo <= N < hi
  double centre = 0.0;        ///< geometric centre
  double count = 0.0;
  double density = 0.0;       ///< count / (number of integers in the bin) / total
};
/// Logarithmic bins (edges b^k, b = 10^(1/bins_per_decade), rounded up to integers).
std::vector<LogBin> log_histogram(std::span<const double> sizes, int bins_per_decade = 5);
/// Least squares of log10(density) on log10(centre) over the non-empty bins, each weighted
/// by its count (a bin of n events has a Poisson variance of log10 density of about
/// 1/(n ln^2 10)); error is the standard error of the slope. Needs 3 non-empty bins.
PowerLawFit fit_power_law_lsq(std::span<const double> sizes, int bins_per_decade = 5);
/// Decades spanned by the sizes: log10(max/min).
double decades_spanned(std::span<const double> sizes);

// ---- Omega ~ (Theta - Theta_c)^m ----
struct CriticalFit {
  bool ok = false;
  double theta_c = 0.0, theta_c_err = 0.0;  ///< same unit as the input Theta
  double m = 0.0, m_err = 0.0;
  double amplitude = 0.0;  ///< B in Theta = Theta_c + B Omega^(1/m)
  double chi2 = 0.0;
  int dof = 0;
  std::string reason;
};
/// Fits Theta_i = Theta_c + B Omega_i^(1/m) (Theta is the measured, noisy variable) by
/// weighted least squares (weights 1/theta_err^2; unit weights when empty). Parameter
/// errors from the covariance (J^T W J)^-1, scaled by chi2/dof when dof > 0 (so noisy
/// points widen the errors even when theta_err understates the scatter). Needs 4 points.
CriticalFit fit_critical(std::span<const double> omega, std::span<const double> theta,
                         std::span<const double> theta_err);
/// The range of 1/m (and so of m) that fit_critical scans: an optimum on its edge is no minimum.
inline constexpr double kCriticalScanLo = 0.02, kCriticalScanHi = 50.0;

// ---- small statistics ----
struct LineFit {
  bool ok = false;
  double intercept = 0.0, slope = 0.0, slope_err = 0.0, intercept_err = 0.0;
};
/// Least squares of y on x; with `w` (one per point) weighted least squares, the weights
/// relative (the residual scatter sets the errors, as without weights).
LineFit fit_line(std::span<const double> x, std::span<const double> y, std::span<const double> w = {});
struct MeanSd {
  double mean = 0.0, sd = 0.0, sem = 0.0;
  std::size_t n = 0;
};
MeanSd mean_sd(std::span<const double> v);

}  // namespace granular::scenes
