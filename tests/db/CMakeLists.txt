# Tests for lapknot::db: one file per source file, all in one executable. Tests named .../postgres
# (a TEST_P instantiated on both engines) or Postgres* need the throwaway PostgreSQL cluster that
# the ctest fixture "postgres" starts before them and stops after them (pg_cluster.sh); the others
# are discovered apart, so that a SQLite test never waits for a server.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT sources)
  return()
endif()
set(name test_db)
add_executable(${name} ${sources})
target_link_libraries(${name} PRIVATE lapknot::db nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_compile_definitions(${name} PRIVATE LAPKNOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

set(postgres_tests "*/postgres:Postgres*")
gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 TEST_FILTER "-${postgres_tests}"
                     PROPERTIES ENVIRONMENT "LAPKNOT_SOURCE_DIR=${PROJECT_SOURCE_DIR}")

# The cluster's state file (its socket directory) lives in the build tree; the cluster itself in a
# fresh /tmp directory (a short socket path, owned by the server's non-root user).
set(pg_state ${CMAKE_CURRENT_BINARY_DIR}/postgres-cluster.state)
add_test(NAME db_postgres_cluster_start COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pg_cluster.sh start ${pg_state})
add_test(NAME db_postgres_cluster_stop COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pg_cluster.sh stop ${pg_state})
set_tests_properties(db_postgres_cluster_start PROPERTIES FIXTURES_SETUP postgres TIMEOUT 120)
set_tests_properties(db_postgres_cluster_stop PROPERTIES FIXTURES_CLEANUP postgres TIMEOUT 60)
gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 TEST_FILTER "${postgres_tests}"
                     PROPERTIES ENVIRONMENT "LAPKNOT_TEST_PG_STATE=${pg_state}" FIXTURES_REQUIRED postgres)

# The program against the central database (cli_central.sh): not in the sanitizer build, which does
# not build the program (tests/apps says why). demo_same_report runs the demo on PostgreSQL (about a
# minute) and compares its report with the SQLite one of tests/apps' cli.demo, which runs first.
if(NOT LAPKNOT_SANITIZE)
  foreach(case migrate_twice password_refused server_unreachable concurrent_trains recordings_from_another_machine
               demo_same_report)
    add_test(NAME cli.central.${case}
             COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli_central.sh $<TARGET_FILE:lapknot> ${PROJECT_SOURCE_DIR}/data
                     ${CMAKE_CURRENT_BINARY_DIR}/cli-work ${pg_state} ${case})
    set_tests_properties(cli.central.${case} PROPERTIES FIXTURES_REQUIRED postgres TIMEOUT 300)
  endforeach()
  get_property(cli_demo GLOBAL PROPERTY lapknot_cli_demo)
  list(GET cli_demo 0 cli_demo_dir)
  list(GET cli_demo 1 cli_demo_args)
  set_tests_properties(cli.central.demo_same_report PROPERTIES LABELS slow TIMEOUT 900 COST 60
                       FIXTURES_REQUIRED "postgres;cli_demo"
                       ENVIRONMENT "LAPKNOT_CLI_DEMO_DIR=${cli_demo_dir};LAPKNOT_CLI_DEMO_ARGS=${cli_demo_args}")
endif()
