// The silo's pure analysis: the steady discharge rate with its block error, the clog rule,
// Beverloo's law fitted with its exponent fixed, and the mean grain width it is scaled by.
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace granular::scenes {

/// Mass flow rate over a window of a discharge record, with the error of its mean from
/// block means: the window is cut into `blocks` equal blocks, the rate of each is its
/// discharged mass over its length, and the error is their standard deviation over
/// sqrt(blocks) (valid while a block is much longer than the time over which the flow
/// stays correlated; docs/scenes.md says how long that is in the silo).
struct FlowRate {
  bool ok = false;
  double rate = 0.0;        ///< total mass in the window over its length (unit: M/T)
  double error = 0.0;       ///< standard error of the mean of the block rates (unit: M/T)
  double start = 0.0, end = 0.0;  ///< the window (unit: T)
  double mass = 0.0;        ///< discharged in the window (unit: M)
  std::size_t grains = 0;   ///< discharged in the window
  std::vector<double> block_rates;  ///< unit: M/T
  std::string reason;       ///< why not ok
};
/// `t` (ascending) and `mass` are the times (unit: T) and masses (unit: M) of the grains
/// that left; grains at t in [start, end) count. Needs end > start and blocks >= 2.
FlowRate flow_rate(std::span<const double> t, std::span<const double> mass, double start, double end, int blocks);

/// Clogging: the flow has stopped when no grain has left for longer than `clog_time`
/// (unit: T). Plain data, so it is part of the checkpoint.
struct ClogDetector {
  double clog_time = 0.0;
  double last_discharge = 0.0;  ///< time of the last grain that left (or the gate opening)
  bool clogged = false;
  double clog_start = 0.0;      ///< last_discharge when the clog was detected

  /// The flow starts (the gate opens) at t.
  void start(double t) { last_discharge = t, clogged = false; }
  /// A grain left at t; returns the duration of the clog it ends (T), if one was on.
  std::optional<double> discharge(double t);
  /// At a check at time t: true once, when the flow has just been found stopped.
  bool poll(double t);
};

/// W = C (D_o - k d)^n fitted to flow rates W_i (unit: M/T) at orifice widths D_i (unit:
/// L) by weighted least squares (weights 1/err_i^2), n fixed (3/2 in 2D). C (unit:
/// M/T/L^n) and k (dimensionless, in units of the grain width d) with errors from the
/// covariance (J^T W J)^-1 of the given errors, not rescaled by chi2; chi2 and the
/// normalised residuals (W_i - fit)/err_i say whether the law holds within the errors.
struct BeverlooFit {
  bool ok = false;
  double C = 0.0, C_err = 0.0;
  double k = 0.0, k_err = 0.0;
  double exponent = 1.5;
  double chi2 = 0.0;
  int dof = 0;
  std::vector<double> residuals;  ///< (W_i - C (D_i - k d)^n) / err_i
  std::string reason;
};
BeverlooFit fit_beverloo(std::span<const double> D, std::span<const double> W, std::span<const double> err, double d,
                         double exponent = 1.5);

/// Mean and mean square of a normal distribution (mean, sd) truncated to [lo, hi] (the
/// grain sizes are drawn from it by redrawing). With sd = 0: the mean clamped to [lo, hi].
struct Moments {
  double mean = 0.0, mean_square = 0.0;
};
Moments truncated_normal_moments(double mean, double sd, double lo, double hi);

}  // namespace granular::scenes
