# physics: the thread and needle model of the seed paper. Depends on Eigen only (FCL privately).
lapknot_library(physics PUBLIC_DEPS lapknot::common Eigen3::Eigen PRIVATE_DEPS fcl)
# Unity builds (LAPKNOT_UNITY_BUILD): environment.cpp keeps a TU of its own. Its Impl holds types
# from its anonymous namespace, which GCC accepts only in the main file (-Wsubobject-linkage), and
# at about a minute of FCL templates it gains nothing from sharing a batch.
set_source_files_properties(src/environment.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
# pad_fem.cpp (Eigen's sparse solvers) keeps a TU of its own as well, so adding it leaves the other
# files' batches, and the thread's object code, as they were.
set_source_files_properties(src/pad_fem.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
