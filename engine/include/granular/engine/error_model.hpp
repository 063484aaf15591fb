// Tolerance-driven time step: the measured error model of the accuracy study
// (`granulard bench accuracy`, docs/accuracy.md).
//
// Model: the relative error of a binary contact's restitution coefficient and contact
// time (the larger of the two, worst case over the phase of the step grid against the
// contact start) is
//     err(dt) = C_w (omega_max dt)^p_w + C_g (gamma_max dt)^p_g
// with omega_max, gamma_max the rates of StabilityInfo. The stiffness term is fitted on an
// undamped collision, the damping term on the residual of an underdamped one (zeta =
// 0.125), per scheme and corrector. Both exponents are near 2 (1 for some damped cases),
// not the schemes' smooth-problem orders: the contact force switches on and off between
// steps (and, with damping, jumps at contact start), which caps every scheme's order on
// collisions. Constants and their source run are in error_model.cpp.
#pragma once

#include <string_view>

#include "granular/engine/simulation.hpp"

namespace granular::engine {

struct ErrorTerm {
  double C = 0.0;  ///< prefactor (dimensionless)
  double p = 1.0;  ///< exponent (dimensionless)
};

struct ErrorModel {
  Scheme scheme = Scheme::gear6;
  Corrector corrector = Corrector::velocity_dependent;
  ErrorTerm stiffness;  ///< in omega_max * dt
  ErrorTerm damping;    ///< in gamma_max * dt
  std::string_view source;  ///< the study run the constants come from
};

/// The fitted model of a scheme (vv, gear3 and gear4 ignore the corrector).
ErrorModel error_model(Scheme scheme, Corrector corrector);

/// Predicted relative error of restitution / contact time at dt (unit: T); the rates in 1/T.
double predicted_error(const ErrorModel& model, double omega_max, double gamma_max, double dt);

struct ToleranceChoice {
  double dt = 0.0;               ///< chosen time step (unit: T)
  double predicted_error = 0.0;  ///< model error at dt
  double dt_limit = 0.0;         ///< the stability limit (unit: T)
  double dt_default = 0.0;       ///< the scheme's default dt = safety x limit (unit: T)
  /// True when the tolerance would allow more than the default dt: dt is then the default,
  /// never above it (the default's safety factor covers many-contact modes the binary
  /// collision model does not see), and the predicted error is below the tolerance.
  bool limited_by_stability = false;
};

/// Largest dt whose predicted error is at most 0.8 x `tolerance` (relative, > 0; the margin
/// covers phases of the step grid the fit did not sample), capped at the scheme's default
/// dt of `stability` (itself below its stability limit).
ToleranceChoice dt_for_tolerance(Scheme scheme, Corrector corrector, const StabilityInfo& stability,
                                 double tolerance);

}  // namespace granular::engine
