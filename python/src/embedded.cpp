// maf_python: PythonController for the maf command, in an interpreter embedded in the process.

#include <dlfcn.h>

#include <mutex>

#include <pybind11/embed.h>

#include "python/api.hpp"
#include "python_controller.hpp"

namespace {

/// Starts the interpreter the first time, without its signal handlers (Ctrl-C stays maf's), and releases
/// its lock so that any thread may take it. The interpreter lives as long as the process: Python cannot
/// be restarted in a process, and finalising it while drones' threads may still call in is unsafe.
void start_interpreter() {
    static std::once_flag started;  // the interpreter is one per process by nature
    std::call_once(started, [] {
        // This library was opened with RTLD_LOCAL, and so was libpython with it; extension modules (numpy's)
        // look Python's symbols up globally, so libpython is made global first.
        Dl_info python{};
        if (dladdr(reinterpret_cast<void*>(&Py_IsInitialized), &python) != 0 && python.dli_fname != nullptr) {
            static_cast<void>(dlopen(python.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL));
        }
        if (Py_IsInitialized() == 0) {
            pybind11::initialize_interpreter(false);
            static_cast<void>(PyEval_SaveThread());
        }
    });
}

std::unique_ptr<maf::controller> make_controller(maf::config_reader& config, maf::shared_values& /*shared*/) {
    start_interpreter();
    return std::make_unique<maf::python::python_controller>(config);
}

}  // namespace

extern "C" __attribute__((visibility("default"))) const maf::python::api* maf_python_api() {
    static const maf::python::api table{&make_controller};
    return &table;
}
