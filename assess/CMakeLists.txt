# assess: motion, force and error metrics of an attempt's trace, and rubric scores. The knot
# mathematics is topology's. Physics for the instruments' shapes only (the collision gap); no
# devices, no SQL.
lapknot_library(assess PUBLIC_DEPS lapknot::physics Eigen3::Eigen PRIVATE_DEPS nlohmann_json::nlohmann_json)
