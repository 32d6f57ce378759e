# web: `lapknot serve`, the browser pages over the progress database (cpp-httplib), with logins
# (libsodium's Argon2id), sessions, CSRF tokens, roles and the audit log. Uses db and common only.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
lapknot_library(web PUBLIC_DEPS lapknot::db lapknot::common
                PRIVATE_DEPS PkgConfig::HTTPLIB PkgConfig::SODIUM Threads::Threads)
