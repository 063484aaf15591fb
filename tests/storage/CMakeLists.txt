# Storage tests: unit tests of the store, migrations, and the SIGKILL crash test.
add_executable(storage_tests store_test.cpp frames_test.cpp event_types_test.cpp migration_test.cpp crash_test.cpp)
target_link_libraries(storage_tests PRIVATE granular::storage granular::options SQLite::SQLite3 Threads::Threads GTest::gtest_main)
gtest_discover_tests(storage_tests PROPERTIES LABELS "storage")
