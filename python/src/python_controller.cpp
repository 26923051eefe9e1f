#include "python_controller.hpp"

#include <optional>
#include <stdexcept>

#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "maf/swarm/drone.hpp"

namespace py = pybind11;

namespace maf::python {

std::string format_exception(py::error_already_set& e) {
    const auto or_none = [](const py::handle& h) { return h ? py::reinterpret_borrow<py::object>(h) : py::none(); };
    try {
        const py::list lines = py::module_::import("traceback")
                                   .attr("format_exception")(or_none(e.type()), or_none(e.value()), or_none(e.trace()));
        std::string text;
        for (const auto& line : lines) {
            text += line.cast<std::string>();
        }
        while (!text.empty() && text.back() == '\n') {
            text.pop_back();
        }
        return text;
    } catch (const std::exception&) {
        return e.what();  // the traceback module itself failed: pybind11's own summary
    }
}

namespace {

/// The experiment's folder first on sys.path, once.
void add_to_path(const std::filesystem::path& folder) {
    const std::string dir = (folder.empty() ? std::filesystem::current_path() : folder).string();
    py::list path = py::module_::import("sys").attr("path");
    for (const auto& p : path) {
        if (py::isinstance<py::str>(p) && p.cast<std::string>() == dir) {
            return;
        }
    }
    path.insert(0, dir);
}

/// A Python thread state kept for the life of each thread of maf's that decides (the pools' threads),
/// instead of one made and destroyed by every decision: 5.5 against 21 us a decision on two threads. It is
/// released when the thread ends, which takes the GIL: a thread that joins deciding threads must not hold
/// it. Threads that Python knows already (the main thread) keep theirs, which Python ends itself.
class thread_state {
public:
    thread_state() : state_(PyGILState_Ensure()), saved_(PyEval_SaveThread()) {}
    thread_state(const thread_state&) = delete;
    thread_state& operator=(const thread_state&) = delete;
    ~thread_state() {
        PyEval_RestoreThread(saved_);
        PyGILState_Release(state_);
    }

private:
    PyGILState_STATE state_;
    PyThreadState* saved_;
};

py::object to_python(const json& value) {
    return py::module_::import("json").attr("loads")(value.dump());
}

}  // namespace

python_controller::python_controller(config_reader& config) {
    const auto module_name = config.required<std::string>("module");
    const auto class_name = config.required<std::string>("class");
    json keywords = json::object();
    for (const auto& key : config.keys()) {
        if (key != "module" && key != "class") {
            keywords[key] = *config.raw(key);
        }
    }
    name_ = module_name + "." + class_name;
    const py::gil_scoped_acquire gil;
    add_to_path(config.directory());
    py::module_ module;
    try {
        module = py::module_::import(module_name.c_str());
    } catch (py::error_already_set& e) {
        throw config_error(config.path_of("module"),
                           fmt::format("cannot import Python module \"{}\" (looked in {}, then PYTHONPATH):\n{}",
                                       module_name, config.directory().string(), format_exception(e)));
    }
    if (!py::hasattr(module, class_name.c_str())) {
        throw config_error(config.path_of("class"),
                           fmt::format("Python module \"{}\" ({}) has no class \"{}\"", module_name,
                                       py::str(module.attr("__file__")).cast<std::string>(), class_name));
    }
    py::object policy;
    try {
        policy = module.attr(class_name.c_str())(**to_python(keywords));
    } catch (py::error_already_set& e) {
        throw config_error(config.path_of("class"),
                           fmt::format("{}({}) raised:\n{}", name_, keywords.dump(), format_exception(e)));
    }
    if (!py::hasattr(policy, "predict")) {
        throw config_error(config.path_of("class"), fmt::format("{} has no predict(observation) method", name_));
    }
    predict_ = policy.attr("predict");
    namespace_ = py::module_::import("types").attr("SimpleNamespace");
}

python_controller::~python_controller() {
    const py::gil_scoped_acquire gil;  // references are dropped under the lock
    predict_ = py::object();
    namespace_ = py::object();
}

swarm::action_id python_controller::predict(const swarm::drone_observation& o) {
    thread_local std::optional<thread_state> kept;
    if (!kept && PyGILState_GetThisThreadState() == nullptr) {
        kept.emplace();
    }
    const py::gil_scoped_acquire gil;
    py::object result;
    try {
        const bool spatial = o.actions->dimensions() == 3;
        py::object field = py::none();
        if (!o.field.empty()) {
            const auto side = static_cast<py::ssize_t>(swarm::field_side(o.field.size(), o.actions->dimensions()));
            // A copy: the drone reuses its buffer.
            field = spatial ? py::array_t<float>({side, side, side}, o.field.data())
                            : py::array_t<float>({side, side}, o.field.data());
        }
        py::object position = spatial ? py::make_tuple(o.position.x, o.position.y, o.position.z)
                                      : py::make_tuple(o.position.x, o.position.y);
        result = predict_(namespace_(
            py::arg("position") = position,
            py::arg("pooled") = py::array_t<double>(static_cast<py::ssize_t>(o.pooled.size()), o.pooled.data()),
            py::arg("field") = field));
    } catch (py::error_already_set& e) {
        throw std::runtime_error(fmt::format("{}.predict raised:\n{}", name_, format_exception(e)));
    }
    if (py::isinstance<py::str>(result)) {
        const auto name = result.cast<std::string>();
        if (const auto k = o.actions->find(name)) {
            return swarm::action_id::at(*k);
        }
        throw std::runtime_error(fmt::format("{}.predict returned \"{}\", which is no action: expected one of {}",
                                             name_, name, fmt::join(o.actions->names(), ", ")));
    }
    if (!py::isinstance<py::bool_>(result) && PyIndex_Check(result.ptr()) != 0) {  // int, numpy integers
        const auto index = py::reinterpret_steal<py::object>(PyNumber_Index(result.ptr()));
        if (!index) {  // an array of several values, say, or an __index__ that raises
            py::error_already_set e;
            throw std::runtime_error(fmt::format("{}.predict returned {}, whose __index__ raised:\n{}", name_,
                                                 py::repr(result).cast<std::string>(), format_exception(e)));
        }
        int overflow = 0;
        const long long value = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
        if (overflow == 0 && value >= 0 && value < static_cast<long long>(o.actions->size())) {
            return swarm::action_id::at(static_cast<std::size_t>(value));
        }
        throw std::runtime_error(fmt::format("{}.predict returned {}: an action index is 0 to {}", name_,
                                             py::str(index).cast<std::string>(), o.actions->size() - 1));
    }
    throw std::runtime_error(fmt::format("{}.predict returned {}: expected an action name or index", name_,
                                         py::repr(result).cast<std::string>()));
}

}  // namespace maf::python
