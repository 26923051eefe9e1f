add_subdirectory(maf)
