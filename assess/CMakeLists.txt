# assess: knot topology, motion/force metrics and scores. Reads physics states; no devices, no SQL.
lapknot_library(assess PUBLIC_DEPS lapknot::physics Eigen3::Eigen PRIVATE_DEPS nlohmann_json::nlohmann_json)
