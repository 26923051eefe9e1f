#pragma once
// The composition root: the one place that knows every library of maf and registers their classes. The
// maf command, the Python module, the tests and any other front end fill their registry with it and hand
// it to the runtime.

#include <filesystem>
#include <memory>
#include <mutex>
#include <string>

#include "learning/api.hpp"
#include "maf/registry.hpp"
#include "python/api.hpp"

namespace maf {

/// A library of maf opened on first use (dlopen) instead of linked: libtorch takes most of a second to
/// start, and an embedded Python interpreter is only wanted by runs that fly Python code. A process that
/// names none of their classes never loads them; once opened, a library stays loaded for the process.
class optional_library {
public:
    /// `what` says what it offers (for errors), `built` is its file in the build tree, `file_name` its name
    /// in the installed lib folder, `symbol` its entry point (returning its table of functions).
    optional_library(std::string what, std::filesystem::path built, std::string file_name, std::string symbol);
    optional_library(const optional_library&) = delete;
    optional_library& operator=(const optional_library&) = delete;
    virtual ~optional_library() = default;

protected:
    /// The entry point's table; opens the library the first time. Throws std::runtime_error saying what is
    /// missing.
    [[nodiscard]] const void* table();

private:
    std::string what_;
    std::filesystem::path built_;
    std::string file_name_;
    std::string symbol_;
    std::once_flag opened_;
    const void* table_ = nullptr;
};

/// An optional library whose entry point returns an `Api`.
template <class Api>
class library_of final : public optional_library {
public:
    using optional_library::optional_library;
    [[nodiscard]] const Api& api() { return *static_cast<const Api*>(table()); }
};

using learning_library = library_of<learning::api>;  ///< maf_learning: DQNController, maf train, maf eval
using python_library = library_of<python::api>;      ///< maf_python: PythonController in an embedded interpreter

[[nodiscard]] std::shared_ptr<learning_library> make_learning_library();
[[nodiscard]] std::shared_ptr<python_library> make_python_library();

/// The optional libraries the built-in classes open on first use.
struct optional_libraries {
    std::shared_ptr<learning_library> learning = make_learning_library();
    /// None: PythonController is not registered (the Python module registers its own, which runs in the
    /// interpreter that imported it).
    std::shared_ptr<python_library> python = make_python_library();
};

/// Registers maf's own classes (explicitly, so no linker can drop them). DQNController's and
/// PythonController's factories open their library when an experiment first names them.
void register_builtins(registry& r, const optional_libraries& libraries = {});

}  // namespace maf
