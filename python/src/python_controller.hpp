#pragma once
// PythonController: a drone controller written in Python (docs/python.md). The same code runs in the maf
// command's embedded interpreter (maf_python) and in the interpreter that imported the maf module.

#include <string>

#include <pybind11/pybind11.h>

#include "maf/config.hpp"
#include "maf/swarm/controller.hpp"

namespace maf::python {

/// Config: `module` and `class` name a Python class, built with the config's other keys as keyword
/// arguments; each step its `predict(observation)` returns an action by name ("FRONT", "STOP", ...) or by
/// index (0-8, action order). The observation has `position` (x, y), `pooled` (9 numbers, numpy) and
/// `field` (84x84 float32 numpy array, or None when the drone decides from pooled values only); on a 3D
/// drone (x, y, z), 27 numbers, 84x84x84, and the 27 actions' names or indices.
///
/// Modules are found in the experiment's folder first, then on PYTHONPATH and Python's own path. A module or
/// class that is missing, or a constructor that raises, is a config_error (so `maf validate` reports it); an
/// exception in `predict` fails the run with its traceback. Decisions hold the interpreter's lock (GIL):
/// Python drones of one process decide one at a time.
class python_controller final : public swarm::drone_controller {
public:
    /// The interpreter must be running; the caller need not hold the GIL.
    explicit python_controller(config_reader& config);
    python_controller(const python_controller&) = delete;
    python_controller& operator=(const python_controller&) = delete;
    ~python_controller() override;
    [[nodiscard]] swarm::action_id predict(const swarm::drone_observation& o) override;

private:
    std::string name_;  // module.class, for messages
    pybind11::object predict_;
    pybind11::object namespace_;  // types.SimpleNamespace, which observations are made of
};

/// The Python exception being handled, as Python prints it (type, message and traceback). Needs the GIL.
[[nodiscard]] std::string format_exception(pybind11::error_already_set& e);

}  // namespace maf::python
