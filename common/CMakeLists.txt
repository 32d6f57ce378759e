# common: the few types every layer shares (input errors). Header-only, no dependencies.
lapknot_library(common)
