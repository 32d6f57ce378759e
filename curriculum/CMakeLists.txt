# curriculum: JSON-defined graded exercises, rubrics, proficiency rules and guidance stages (their gains are
# hw's GuidanceGains, validated against hw's safe ranges).
lapknot_library(curriculum PUBLIC_DEPS lapknot::assess lapknot::hw nlohmann_json::nlohmann_json)
