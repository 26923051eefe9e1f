# An example plugin: a counting agent and a controller, loaded by `plugins` in an experiment file.
add_library(maf_example_plugin MODULE counter_plugin.cpp)
target_link_libraries(maf_example_plugin PRIVATE maf::core maf_warnings)
