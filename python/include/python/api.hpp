#pragma once
// The entry point of maf_python for front ends that load it only when an experiment names PythonController
// (apps/builtins' python_library): it links the Python runtime and starts an interpreter in the process.

#include <memory>

#include "maf/component.hpp"
#include "maf/config.hpp"

namespace maf::python {

/// How `maf plugins` describes PythonController, wherever it is registered.
inline constexpr const char* controller_description =
    "flies a drone with a Python class's predict(observation) (module and class from the config)";

/// What the library offers, as plain function pointers (the same compiler builds both sides).
struct api {
    /// Builds a PythonController (the registry's factory for it), starting the interpreter the first time.
    std::unique_ptr<controller> (*make_controller)(config_reader& config, shared_values& shared);
};

}  // namespace maf::python

/// The library's one exported symbol that front ends look up.
extern "C" const maf::python::api* maf_python_api();
