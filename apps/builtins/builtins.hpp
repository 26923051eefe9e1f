#pragma once
// The composition root: the one place that knows every library of maf and registers their classes. The
// maf command, the tests and any other front end fill their registry with it and hand it to the runtime.

#include <memory>
#include <mutex>

#include "learning/api.hpp"
#include "maf/registry.hpp"

namespace maf {

/// maf_learning, opened on first use: libtorch takes most of a second to start, so the commands and the
/// Process workers that fly no DQNController never load it. The library stays loaded for the process.
class learning_library {
public:
    /// Its entry points; opens the library the first time. Throws std::runtime_error saying what is missing.
    [[nodiscard]] const learning::api& api();

private:
    std::once_flag opened_;
    const learning::api* api_ = nullptr;
};

/// Registers maf's own classes (explicitly, so no linker can drop them). DQNController's factory opens
/// maf_learning through `learning` when an experiment first names it.
void register_builtins(registry& r,
                       const std::shared_ptr<learning_library>& learning = std::make_shared<learning_library>());

}  // namespace maf
