# granular::storage: the SQLite event store.
add_library(granular_storage
  src/placeholder.cpp
)
add_library(granular::storage ALIAS granular_storage)
target_include_directories(granular_storage PUBLIC include)
target_link_libraries(granular_storage PUBLIC granular::options PRIVATE SQLite::SQLite3 Threads::Threads)
