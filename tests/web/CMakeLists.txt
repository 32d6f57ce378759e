# Tests for lapknot::web: the server on 127.0.0.1 at an ephemeral port, driven over HTTP
# (test_server.cpp) and by headless Chromium (test_pages.cpp, Debian's `chromium`).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
lapknot_test(test_web SOURCES test_server.cpp LIBS lapknot::web lapknot::assess PkgConfig::HTTPLIB Threads::Threads)
lapknot_test(test_lrs SOURCES test_lrs.cpp LIBS lapknot::web lapknot::assess PkgConfig::HTTPLIB Threads::Threads)
lapknot_test(test_web_pages SOURCES test_pages.cpp LIBS lapknot::web lapknot::assess PkgConfig::HTTPLIB Threads::Threads)
# The commands end to end (not in the sanitizer build, which does not build the program).
if(NOT LAPKNOT_SANITIZE)
  add_test(NAME cli.serve COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli_serve.sh $<TARGET_FILE:lapknot>
                                   ${PROJECT_SOURCE_DIR}/data ${CMAKE_CURRENT_BINARY_DIR}/cli-serve-work)
  set_tests_properties(cli.serve PROPERTIES TIMEOUT 120)
endif()
