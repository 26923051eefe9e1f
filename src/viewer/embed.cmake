# Writes a file of the viewer's page (or a script it loads) into a C++ source: `FUNCTION`() returns its text, so
# that maf serves it without reading files at run time.
file(READ "${INPUT}" text)
file(WRITE "${OUTPUT}" "#include \"viewer/server.hpp\"\n\nnamespace maf::viewer {\n\nconst std::string& ${FUNCTION}() {\n    static const std::string text = R\"maf_embedded(${text})maf_embedded\";\n    return text;\n}\n\n}  // namespace maf::viewer\n")
