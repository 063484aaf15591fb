# granular::engine: the MD engine. Eigen and the standard library only.
add_library(granular_engine
  src/checkpoint.cpp
  src/codec.cpp
  src/contact_history.cpp
  src/energy.cpp
  src/error_model.cpp
  src/integrator.cpp
  src/laws.cpp
  src/neighbor.cpp
  src/pair_list.cpp
  src/particles.cpp
  src/registry.cpp
  src/reorder.cpp
  src/simulation.cpp
  src/stability.cpp
  src/stability_region.cpp
  src/stability_table.cpp
  src/step.cpp
  src/implicit_step.cpp
  src/walls.cpp
)
add_library(granular::engine ALIAS granular_engine)
target_include_directories(granular_engine PUBLIC include)
target_link_libraries(granular_engine PUBLIC granular::options PRIVATE Eigen3::Eigen OpenMP::OpenMP_CXX)
