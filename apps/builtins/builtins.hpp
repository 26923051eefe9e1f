#pragma once
// The composition root: the one place that knows every library of maf and registers their classes. The
// maf command, the tests and any other front end fill their registry with it and hand it to the runtime.

#include "maf/registry.hpp"

namespace maf {

/// Registers maf's own classes (explicitly, so no linker can drop them).
void register_builtins(registry& r);

}  // namespace maf
