// Must not compile: a source that links the runtime only (as every file of src/runtime does) including a
// communicator's header. The runtime asks communicators for what it needs through the SDK's interface; the test
// layering.runtime_cannot_include_a_communicator builds it and expects the build to fail.
#include "comm/redis_communicator.hpp"

int main() {
    return 0;
}
