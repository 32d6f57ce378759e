# training: one attempt from end to end — run a session (devices, loop, recording), turn it into an
# assessment trace, judge the knot (topology and a security pull), score it under an exercise's
# rubric. The users' commands (train, assess, rescore, demo) stand on it.
lapknot_library(training PUBLIC_DEPS lapknot::engine lapknot::topology lapknot::assess lapknot::curriculum lapknot::db lapknot::hw
                nlohmann_json::nlohmann_json)
target_compile_definitions(lapknot_training PRIVATE LAPKNOT_PROGRAM_VERSION="${PROJECT_VERSION}")
