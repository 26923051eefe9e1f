# maf_hello: the paper's Hello World (agent, controller, logger).
maf_library(hello SOURCES hello_world.cpp PUBLIC maf::sdk)
