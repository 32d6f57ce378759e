# hw: instrument devices (scripted, replay, OpenIGTLink, Xitact) and the recording format.
lapknot_library(hw PUBLIC_DEPS lapknot::common Eigen3::Eigen PRIVATE_DEPS nlohmann_json::nlohmann_json Threads::Threads)
