# granular::service: the daemon wiring (scheduler, HTTP server) and the granulard binary.
add_library(granular_service
  src/event_types.cpp
  src/scheduler.cpp
  src/daemon.cpp
  src/options.cpp
  src/cmd_serve.cpp
  src/cmd_run.cpp
  src/cmd_rebuild.cpp
  src/cmd_reproduce.cpp
)
add_library(granular::service ALIAS granular_service)
target_include_directories(granular_service PUBLIC src)
target_link_libraries(granular_service PUBLIC granular::api granular::scenes granular::storage granular::engine granular::options Threads::Threads)

add_executable(granulard src/main.cpp)
target_link_libraries(granulard PRIVATE granular::service granular::bench granular::options)

# `granulard bench api` runs an in-process daemon: the bench library needs this one.
target_link_libraries(granular_bench PUBLIC granular::service)
