// The control case of layering.runtime_cannot_include_a_domain: the same target setup, a runtime header.
#include "runtime/experiment.hpp"

int main() {
    return 0;
}
