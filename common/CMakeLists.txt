# common: the few things every layer shares (input errors, reading an input file, strict JSON text).
# Header-only, no dependencies of its own: json_text.hpp needs nlohmann_json from whoever includes it.
lapknot_library(common)
