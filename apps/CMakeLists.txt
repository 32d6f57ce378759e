add_subdirectory(lapknot)
