// Helpers shared by the scenes tests.
#pragma once

#include <gtest/gtest.h>

#include <stdexcept>
#include <utility>
#include <variant>

#include "granular/scenes/scenario.hpp"

namespace granular::scenes::testing {

/// The built run of `p`; a build error fails the test (naming the field) and throws.
inline ScenarioRun must_build(const ScenarioParams& p) {
  auto b = ScenarioRun::build(p);
  if (auto* e = std::get_if<BuildError>(&b)) {
    ADD_FAILURE() << "build failed: " << e->pointer << ": " << e->message;
    throw std::runtime_error("build");
  }
  return std::move(std::get<ScenarioRun>(b));
}

}  // namespace granular::scenes::testing
