# topology: the knot mathematics of a polyline (projection, Gauss codes, the Jones polynomial, the
# prime-knot table, classification, throws and the crossing tracker; docs/knots.md). Reads points,
# never scenes, devices, metrics or scores. Physics only for its sphere tree (the tracker's broad
# phase); the JSON reading and writing of thread files stays private.
lapknot_library(topology PUBLIC_DEPS lapknot::physics lapknot::common Eigen3::Eigen
                PRIVATE_DEPS nlohmann_json::nlohmann_json)
