# study: the integrator study (issue 8; docs/study.md): error against run time on reference scenes
# built in code, the stability map, and their CSV, Markdown and SVG writers. Runs physics alone;
# only `lapknot study` and its test link it.
lapknot_library(study PUBLIC_DEPS lapknot::physics lapknot::common)
