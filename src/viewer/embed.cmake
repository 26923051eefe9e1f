# Writes the viewer's page into a C++ source, so that maf serves it without reading files at run time.
file(READ "${INPUT}" page)
file(WRITE "${OUTPUT}" "#include \"viewer/server.hpp\"\n\nnamespace maf::viewer {\n\nconst std::string& page() {\n    static const std::string text = R\"maf_page(${page})maf_page\";\n    return text;\n}\n\n}  // namespace maf::viewer\n")
