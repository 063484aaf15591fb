// Steady-state statistics of a sampled series (the drum's slope Theta(t)): where the
// transient ends (block means without drift), the mean with its error from the integrated
// autocorrelation time, and slip events (drops of the series). Pure functions on plain data.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace granular::scenes {

/// Slip events: the series is cut at its turning points (a maximum is confirmed once the
/// series has fallen `reversal` below it, a minimum once it has risen `reversal` above it);
/// a fall from a turning maximum to the next turning minimum is a slip event when it drops
/// by at least `drop` within at most `max_duration` (unit: T). An open fall at the end of
/// the series counts when it meets both.
struct SlipRule {
  double drop = 2.0;       ///< unit of the series (the drum: deg)
  double reversal = 0.5;   ///< unit of the series
  double max_duration = 0.0;  ///< unit: T; 0 = no bound
};
struct SlipEvents {
  std::vector<double> start, size, duration;  ///< time of the maximum (T), drop, fall time (T)
};

/// The stationarity test: a window of length `window` (unit: T) is cut into `blocks` equal
/// blocks, and their means are taken as independent with the scatter of the means as their
/// error (blocks much longer than the series' correlation time). The window is stationary
/// when both
///  - the first block's mean lies within t_crit errors of the mean of the others (a transient
///    still in the window's first block: a ramp's end, a first avalanche), the error being
///    the sd s of the other block means times sqrt(1 + 1/(blocks - 1)), and
///  - the straight line fitted to the block means against the block centres drifts over
///    the window, |slope| window, by at most t_crit times its standard error (from the
///    means' scatter about the line);
/// each with blocks - 2 degrees of freedom. A difference or drift of at most drift_floor
/// (unit of the series) passes however precisely it is measured.
/// With `gated`, no window starts before the end of the series' first fall (`first_fall`,
/// a slip event of any duration when its max_duration is 0, confirmed by a rise of its
/// reversal): a drum's pile turns rigidly with the drum until it first avalanches, and no
/// block test on a window that holds the end of that ramp is trusted (docs/scenes.md).
struct StationarityRule {
  double window = 0.0;
  int blocks = 8;
  double t_crit = 2.447;     ///< Student t, 6 degrees of freedom, two-sided 95 %
  double drift_floor = 0.5;  ///< unit of the series (the drum: deg)
  std::size_t min_block_samples = 4;
  bool gated = true;
  SlipRule first_fall{};  ///< defaults: a fall of 2 deg, at any speed
};

struct WindowTest {
  bool testable = false;   ///< every block has min_block_samples samples
  bool stationary = false;
  double drift = 0.0;      ///< slope x window (unit of the series)
  double drift_err = 0.0;  ///< its standard error
  double first_offset = 0.0;      ///< first block mean minus the others' mean
  double first_offset_err = 0.0;  ///< its standard error
};
/// The test on the samples (t, v) with start <= t < start + rule.window; t ascending.
WindowTest test_window(std::span<const double> t, std::span<const double> v, double start, const StationarityRule& rule);

/// The end of the first fall (time of its confirmed minimum) among the samples with
/// t0 <= t <= t_now; negative when there is none yet. Causal: a later t_now never moves it.
double first_fall_end(std::span<const double> t, std::span<const double> v, double t0, double t_now, const SlipRule& rule);

/// The end of the transient: the start t0 + k window/blocks (k = 0, 1, ...) of the first
/// window that is stationary, among the windows that end at or before `t_now` (and, when
/// gated, start at or after first_fall_end). Negative when none is. `tested` (in/out) is the number of candidates already found not
/// stationary, so a caller that asks again as data arrive tests each window once.
double transient_end(std::span<const double> t, std::span<const double> v, double t0, double t_now,
                     const StationarityRule& rule, std::size_t& tested);

/// Mean of a correlated series with its standard error sd sqrt(2 tau / n), tau the
/// integrated autocorrelation time in samples, 1/2 + sum_{k=1..M} rho(k), summed up to the
/// first M >= c tau(M) (Sokal's automatic window, c = 5; Madras & Sokal, J. Stat. Phys. 50,
/// 109 (1988)), and at most n/4.
struct CorrelatedMean {
  double mean = 0.0, sd = 0.0, sem = 0.0;
  double tau_samples = 0.5;  ///< integrated autocorrelation time (unit: samples; 0.5 = uncorrelated)
  std::size_t n = 0;
};
CorrelatedMean correlated_mean(std::span<const double> v, double c = 5.0);

SlipEvents slip_events(std::span<const double> t, std::span<const double> v, const SlipRule& rule);

}  // namespace granular::scenes
