# physics: the thread and needle model of the seed paper. Depends on Eigen only (FCL privately).
lapknot_library(physics PUBLIC_DEPS lapknot::common Eigen3::Eigen PRIVATE_DEPS fcl)
