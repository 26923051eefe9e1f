#include "builtins.hpp"

#include <dlfcn.h>

#include <atomic>
#include <filesystem>
#include <stdexcept>

#include "comm/classes.hpp"
#include "crazyflie/cf_drone.hpp"
#include "hello/hello_world.hpp"
#include "record/loggers.hpp"
#include "swarm/classes.hpp"
#include "viewer/web_viewer.hpp"

#if defined(__SANITIZE_ADDRESS__)
namespace {
// Whether this process opened libtorch: the one process-wide fact the sanitizer's hook below can read.
std::atomic<bool> torch_opened{false};  // NOLINT(cppcoreguidelines-avoid-non-const-global-variables)
}  // namespace

// LeakSanitizer's check at exit crashes (its tracer faults) in a process that opened libtorch by dlopen; the
// ASan runtime asks this hook whether to check, and such a process is not checked for leaks. Its memory
// errors are still caught.
extern "C" int __lsan_is_turned_off() {  // NOLINT(bugprone-reserved-identifier)
    return torch_opened.load() ? 1 : 0;
}
#endif

namespace maf {

const learning::api& learning_library::api() {
    std::call_once(opened_, [this] {
        // Installed: beside the maf binary's lib folder; in the build tree: where CMake built it.
        const auto exe = std::filesystem::read_symlink("/proc/self/exe");
        const auto installed = exe.parent_path().parent_path() / MAF_INSTALL_LIBDIR / MAF_LEARNING_LIBRARY_NAME;
        std::string errors;
        for (const auto& file : {installed, std::filesystem::path(MAF_LEARNING_LIBRARY_BUILT)}) {
            void* handle = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);  // never closed: its objects outlive calls
            if (handle == nullptr) {
                errors += std::string("\n  ") + dlerror();
                continue;
            }
            using entry = const learning::api* (*)();
            if (auto* f = reinterpret_cast<entry>(dlsym(handle, "maf_learning_api"))) {
#if defined(__SANITIZE_ADDRESS__)
                torch_opened.store(true);
#endif
                api_ = f();
                return;
            }
            errors += "\n  " + file.string() + " has no maf_learning_api";
        }
        throw std::runtime_error("cannot open maf's learning library (DQNController, maf train, maf eval):" + errors);
    });
    if (api_ == nullptr) {
        throw std::runtime_error("maf's learning library could not be opened (see the first error)");
    }
    return *api_;
}

void register_builtins(registry& r, const std::shared_ptr<learning_library>& learning) {
    register_communicators(r);
    hello_world::register_classes(r);
    swarm::register_classes(r);
    record::register_classes(r);
    viewer::register_classes(r);
    crazyflie::register_classes(r);
    r.add(kind::controller, "DQNController", "flies a drone with a TorchScript Q-network (pooled values or fields)",
          controller_factory(
              [learning](config_reader& c, shared_values& s) { return learning->api().make_dqn_controller(c, s); }));
}

}  // namespace maf
