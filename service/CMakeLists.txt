# granular::service: the daemon as a library (scheduler, HTTP server, declared event types;
# public headers in include/granular/service) and the granulard binary (subcommands; the
# headers left in src/ are private to it).
add_library(granular_service
  src/event_types.cpp
  src/scheduler.cpp
  src/frames.cpp
  src/daemon.cpp
  src/run_driver.cpp
  src/slurm.cpp
  src/slurm_executor.cpp
  src/shared_files.cpp
  src/worker_endpoint.cpp
)
add_library(granular::service ALIAS granular_service)
target_include_directories(granular_service PUBLIC include)
target_link_libraries(granular_service PUBLIC granular::api granular::scenes granular::storage granular::engine granular::options Threads::Threads)

add_executable(granulard
  src/main.cpp
  src/options.cpp
  src/cmd_serve.cpp
  src/cmd_run.cpp
  src/cmd_rebuild.cpp
  src/cmd_reproduce.cpp
  src/reproduce_dispatch.cpp
  src/cmd_worker.cpp
)
target_link_libraries(granulard PRIVATE granular::service granular::studies granular::bench granular::options)
