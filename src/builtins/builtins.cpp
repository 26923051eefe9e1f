#include "builtins.hpp"

#include <dlfcn.h>

#include <atomic>
#include <filesystem>
#include <stdexcept>

#include <fmt/format.h>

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

namespace {

/// The folder of the binary this code is linked into: the maf command, or the Python extension.
std::filesystem::path own_folder() {
    Dl_info info{};
    if (dladdr(reinterpret_cast<const void*>(&own_folder), &info) == 0 || info.dli_fname == nullptr) {
        return {};
    }
    std::error_code ec;
    const auto file = std::filesystem::canonical(info.dli_fname, ec);
    return ec ? std::filesystem::path() : file.parent_path();
}

}  // namespace

optional_library::optional_library(std::string what, std::filesystem::path built, std::string file_name,
                                   std::string symbol)
    : what_(std::move(what)), built_(std::move(built)), file_name_(std::move(file_name)), symbol_(std::move(symbol)) {}

const void* optional_library::table() {
    std::call_once(opened_, [this] {
        // Installed: in the lib folder beside the maf command's bin, or the one the Python package's folder is
        // below; in the build tree: where CMake built it.
        const auto here = own_folder();
        std::string errors;
        for (const auto& file : {here.parent_path() / MAF_INSTALL_LIBDIR / file_name_,
                                 (here / MAF_PYTHON_TO_LIBDIR / file_name_).lexically_normal(), built_}) {
            void* handle = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);  // never closed: its objects outlive calls
            if (handle == nullptr) {
                errors += std::string("\n  ") + dlerror();
                continue;
            }
            using entry = const void* (*)();
            if (auto* f = reinterpret_cast<entry>(dlsym(handle, symbol_.c_str()))) {
#if defined(__SANITIZE_ADDRESS__)
                if (symbol_ == "maf_learning_api") {
                    torch_opened.store(true);
                }
#endif
                table_ = f();
                return;
            }
            errors += "\n  " + file.string() + " has no " + symbol_;
        }
        throw std::runtime_error(fmt::format("cannot open maf's library for {}:{}", what_, errors));
    });
    if (table_ == nullptr) {
        throw std::runtime_error(fmt::format("maf's library for {} could not be opened (see the first error)", what_));
    }
    return table_;
}

std::shared_ptr<learning_library> make_learning_library() {
    return std::make_shared<learning_library>("DQNController, ActorController, maf train and maf eval",
                                              MAF_LEARNING_LIBRARY_BUILT, MAF_LEARNING_LIBRARY_NAME,
                                              "maf_learning_api");
}

std::shared_ptr<python_library> make_python_library() {
    return std::make_shared<python_library>("PythonController", MAF_PYTHON_LIBRARY_BUILT, MAF_PYTHON_LIBRARY_NAME,
                                            "maf_python_api");
}

void register_builtins(registry& r, const optional_libraries& libraries) {
    register_communicators(r);
    hello_world::register_classes(r);
    swarm::register_classes(r);
    record::register_classes(r);
    viewer::register_classes(r);
    crazyflie::register_classes(r);
    r.add(kind::controller, "DQNController", "flies a drone with a TorchScript Q-network (pooled values or fields)",
          controller_factory([learning = libraries.learning](config_reader& c, shared_values& s) {
              return learning->api().make_dqn_controller(c, s);
          }),
          1000, std::make_shared<const config_keys>(learning::dqn_controller_keys()));
    r.add(kind::controller, "ActorController",
          "flies a drone with a TorchScript actor that outputs a velocity (continuous actions, maf train's td3)",
          controller_factory([learning = libraries.learning](config_reader& c, shared_values& s) {
              return learning->api().make_actor_controller(c, s);
          }),
          1000, std::make_shared<const config_keys>(learning::actor_controller_keys()));
    if (libraries.python) {
        r.add(kind::controller, "PythonController", python::controller_description,
              controller_factory([python = libraries.python](config_reader& c, shared_values& s) {
                  return python->api().make_controller(c, s);
              }));
    }
}

}  // namespace maf
