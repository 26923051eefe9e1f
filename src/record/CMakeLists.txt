# maf_record: the loggers (positions, fields), the recording reader, metrics and plots. It reads what the
# swarm publishes through the SDK's swarm states only.
maf_library(record
  SOURCES field_png.cpp figure_files.cpp loggers.cpp metrics.cpp npy.cpp plot.cpp recording.cpp sweep.cpp compare.cpp
  PUBLIC maf::sdk
  PRIVATE PkgConfig::cairo)
