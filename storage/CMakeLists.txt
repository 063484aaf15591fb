# granular::storage: the SQLite event store.

# Embed the numbered migrations (migrations/NNN_name.sql) as string literals, so the
# binary carries its schema; editing a .sql file re-runs configure.
file(GLOB _migrations CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/migrations/[0-9][0-9][0-9]_*.sql)
list(SORT _migrations)
set(_inc "// Generated from storage/migrations by storage/CMakeLists.txt; do not edit.\n")
foreach(_m IN LISTS _migrations)
  get_filename_component(_name ${_m} NAME)
  string(SUBSTRING ${_name} 0 3 _num)
  math(EXPR _num "${_num} + 0")
  file(READ ${_m} _sql)
  string(APPEND _inc "{${_num}, \"${_name}\", R\"granular_sql(${_sql})granular_sql\"},\n")
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/migrations.inc CONTENT "${_inc}")

add_library(granular_storage
  src/sqlite.cpp
  src/migrations.cpp
  src/projection.cpp
  src/event_types.cpp
  src/store.cpp
  src/store_events.cpp
  src/store_runs.cpp
  src/store_samples.cpp
  src/store_checkpoints.cpp
  src/store_frames.cpp
  src/inspect.cpp
)
add_library(granular::storage ALIAS granular_storage)
target_include_directories(granular_storage PUBLIC include PRIVATE src ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(granular_storage PUBLIC granular::options PRIVATE SQLite::SQLite3 Threads::Threads)
