# engine: scenes, the real-time loop, recording and replay. Glues physics to hw.
lapknot_library(engine PUBLIC_DEPS lapknot::physics lapknot::hw nlohmann_json::nlohmann_json Threads::Threads)
