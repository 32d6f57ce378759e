# Tests for lapknot::web: the server on 127.0.0.1 at an ephemeral port, driven over HTTP
# (test_server.cpp) and by headless Chromium (test_pages.cpp, Debian's `chromium`).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
lapknot_test(test_web SOURCES test_server.cpp LIBS lapknot::web lapknot::topology PkgConfig::HTTPLIB Threads::Threads)
lapknot_test(test_lrs SOURCES test_lrs.cpp LIBS lapknot::web lapknot::topology PkgConfig::HTTPLIB Threads::Threads)
lapknot_test(test_web_pages SOURCES test_pages.cpp LIBS lapknot::web lapknot::topology PkgConfig::HTTPLIB Threads::Threads)
# lapknot serve on PostgreSQL: against the throwaway cluster that tests/db's fixture "postgres"
# starts (its state file is in tests/db's build directory).
add_executable(test_web_postgres test_server_postgres.cpp)
target_link_libraries(test_web_postgres PRIVATE lapknot::web lapknot::topology PkgConfig::HTTPLIB Threads::Threads
                                                GTest::gtest GTest::gtest_main)
gtest_discover_tests(test_web_postgres DISCOVERY_TIMEOUT 120
                     PROPERTIES ENVIRONMENT "LAPKNOT_TEST_PG_STATE=${CMAKE_BINARY_DIR}/tests/db/postgres-cluster.state"
                                FIXTURES_REQUIRED postgres)
# The commands end to end (not in the sanitizer build, which does not build the program).
if(NOT LAPKNOT_SANITIZE)
  add_test(NAME cli.serve COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli_serve.sh $<TARGET_FILE:lapknot>
                                   ${PROJECT_SOURCE_DIR}/data ${CMAKE_CURRENT_BINARY_DIR}/cli-serve-work)
  set_tests_properties(cli.serve PROPERTIES TIMEOUT 120)
endif()
