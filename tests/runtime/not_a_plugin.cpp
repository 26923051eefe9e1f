// A shared library that is not a maf plugin: it exports no maf entry point.
extern "C" int some_other_function() {
    return 42;
}
