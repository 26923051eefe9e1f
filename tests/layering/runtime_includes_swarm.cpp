// Must not compile: a source that links the runtime only (as every file of src/runtime does) including a
// domain header. The test layering.runtime_cannot_include_a_domain builds it and expects the build to fail.
#include "swarm/field.hpp"

int main() {
    return 0;
}
