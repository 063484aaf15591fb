# granular::engine: the MD engine. Eigen and the standard library only.
add_library(granular_engine
  src/codec.cpp
  src/integrator.cpp
  src/error_model.cpp
  src/neighbor.cpp
  src/registry.cpp
  src/simulation.cpp
)
add_library(granular::engine ALIAS granular_engine)
target_include_directories(granular_engine PUBLIC include)
target_link_libraries(granular_engine PUBLIC granular::options PRIVATE Eigen3::Eigen OpenMP::OpenMP_CXX)
