# curriculum: JSON-defined graded exercises, rubrics and proficiency rules.
lapknot_library(curriculum PUBLIC_DEPS lapknot::assess nlohmann_json::nlohmann_json)
