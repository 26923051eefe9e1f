// _maf: the extension module behind the `maf` Python package (python/maf). It links maf's libraries, not
// the command's internals, and runs Python controllers in the interpreter that imported it.

#include <dlfcn.h>

#include <cmath>
#include <csignal>
#include <fstream>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "builtins.hpp"
#include "env.hpp"
#include "python/api.hpp"
#include "python_controller.hpp"
#include "runtime/experiment.hpp"
#include "runtime/runtime.hpp"

namespace py = pybind11;

namespace maf::python {
namespace {

/// maf's classes, with PythonController running here and the environment's controller.
std::unique_ptr<registry> make_registry() {
    auto reg = std::make_unique<registry>();
    optional_libraries libraries;
    libraries.python = nullptr;
    register_builtins(*reg, libraries);
    reg->add<python_controller>("PythonController", controller_description);
    reg->add<env_controller>(env_controller::class_name, "takes the actions a maf.ParallelEnv is given");
    return reg;
}

std::atomic<int> interrupted{0};  // NOLINT: what a POSIX signal handler may write

extern "C" void on_interrupt(int sig) {
    interrupted.store(sig);
}

/// SIGINT and SIGTERM stop the run (records flushed) instead of killing Python; the handlers Python had are
/// put back afterwards.
class scoped_interrupt {
public:
    scoped_interrupt() {
        interrupted.store(0);
        struct sigaction action {};
        action.sa_handler = on_interrupt;
        sigemptyset(&action.sa_mask);
        sigaction(SIGINT, &action, &old_int_);
        sigaction(SIGTERM, &action, &old_term_);
    }
    scoped_interrupt(const scoped_interrupt&) = delete;
    scoped_interrupt& operator=(const scoped_interrupt&) = delete;
    ~scoped_interrupt() {
        sigaction(SIGINT, &old_int_, nullptr);
        sigaction(SIGTERM, &old_term_, nullptr);
    }

private:
    struct sigaction old_int_ {};
    struct sigaction old_term_ {};
};

/// The maf command that Process workers run: MAF_EXECUTABLE, else the installed one beside this package, else
/// the build tree's.
std::filesystem::path maf_executable() {
    if (const char* e = std::getenv("MAF_EXECUTABLE")) {
        return e;
    }
    Dl_info info{};
    if (dladdr(reinterpret_cast<const void*>(&maf_executable), &info) != 0 && info.dli_fname != nullptr) {
        const auto installed = (std::filesystem::path(info.dli_fname).parent_path() / MAF_PYTHON_TO_BINDIR / "maf");
        if (std::filesystem::exists(installed)) {
            return installed.lexically_normal();
        }
    }
    return MAF_BUILT_EXECUTABLE;
}

/// Runs an experiment as `maf run` does; returns its run directory and whether Ctrl-C stopped it.
std::pair<std::string, bool> run(registry& reg, const std::string& document, const std::filesystem::path& source,
                                 const run_overrides& overrides, const std::string& log_level) {
    experiment ex = load_experiment(parse_json_text(document, source.string()), source, overrides, reg);
    std::filesystem::path dir;
    int status = 0;
    {
        const scoped_interrupt handlers;
        const py::gil_scoped_release unlocked;  // the run's Python controllers take the lock themselves
        run_options o;
        o.log_level = log_level;
        o.executable = maf_executable();
        o.signal = &interrupted;
        o.run_dir = &dir;
        status = run_root(ex, reg, o);
    }
    if (status == exit_config_error) {
        throw config_error("", "the run did not start: see the messages above");
    }
    if (status != exit_ok) {
        std::string reason = "see the messages above";
        if (std::ifstream summary(dir / "summary.json"); summary) {
            reason = json::parse(summary, nullptr, false).value("reason", reason);
        }
        throw std::runtime_error(fmt::format("the run failed: {}; its log is {}", reason, (dir / "maf.log").string()));
    }
    return {dir.string(), interrupted.load() == SIGINT};
}

template <class T>
py::array_t<T> to_numpy(std::unique_ptr<std::vector<T>> data, std::vector<py::ssize_t> shape) {
    auto* raw = data.release();
    const py::capsule owner(raw, [](void* p) { delete static_cast<std::vector<T>*>(p); });
    return py::array_t<T>(shape, raw->data(), owner);
}

/// Points as an (n, 2) array of x, y, or in 3D an (n, 3) array of x, y, z.
py::array_t<double> coordinates(const std::vector<swarm::vec3>& p, int dimensions) {
    py::array_t<double> out({static_cast<py::ssize_t>(p.size()), py::ssize_t{dimensions}});
    auto v = out.mutable_unchecked<2>();
    for (std::size_t i = 0; i < p.size(); ++i) {
        const auto row = static_cast<py::ssize_t>(i);
        v(row, 0) = p[i].x;
        v(row, 1) = p[i].y;
        if (dimensions == 3) {
            v(row, 2) = p[i].z;
        }
    }
    return out;
}

template <class T>
py::array_t<T> to_numpy(std::vector<T> data) {
    const auto n = static_cast<py::ssize_t>(data.size());
    return to_numpy(std::make_unique<std::vector<T>>(std::move(data)), {n});
}

class env_binding {
public:
    env_binding(registry& reg, const std::string& document, const std::filesystem::path& source,
                const env_options& options)
        : core_(std::make_unique<env_core>(parse_json_text(document, source.string()), source, options, reg)),
          kind_(options.observation) {}
    env_binding(const env_binding&) = delete;
    env_binding& operator=(const env_binding&) = delete;
    /// Python drops the object holding the GIL, and the run's threads may need it to end.
    ~env_binding() {
        const py::gil_scoped_release unlocked;
        core_.reset();
    }

    py::array_t<float> reset(std::optional<std::uint64_t> seed) {
        std::unique_ptr<std::vector<float>> obs;
        {
            const py::gil_scoped_release unlocked;
            obs = core_->reset(seed);
        }
        return observations(std::move(obs));
    }

    py::tuple step(const py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>& actions) {
        if (actions.ndim() != 1) {
            throw std::invalid_argument("actions: a one-dimensional array of action indices, one per agent");
        }
        std::vector<swarm::action_id> a;
        const auto* in = actions.data();
        const auto count = static_cast<std::int64_t>(core_->actions().size());
        for (py::ssize_t i = 0; i < actions.shape(0); ++i) {
            if (in[i] < 0 || in[i] >= count) {
                throw std::invalid_argument(fmt::format("actions[{}] = {}: an action is 0 to {}", i, in[i], count - 1));
            }
            a.push_back(swarm::action_id::at(static_cast<std::size_t>(in[i])));
        }
        return advance(a);
    }

    /// Continuous actions, an (agents, 3) array (the caller has checked and clipped them): velocities vx, vy, vz
    /// in m/s, or with `polar` speed, heading and elevation, as action_id::velocity and action_id::polar take them.
    py::tuple step_continuous(const py::array_t<double, py::array::c_style | py::array::forcecast>& actions,
                              bool polar) {
        if (actions.ndim() != 2 || actions.shape(1) != 3) {
            throw std::invalid_argument("actions: an (agents, 3) array of continuous actions");
        }
        std::vector<swarm::action_id> a;
        const auto* in = actions.data();
        for (py::ssize_t i = 0; i < actions.shape(0); ++i) {
            const double* row = in + 3 * i;
            if (!std::isfinite(row[0]) || !std::isfinite(row[1]) || !std::isfinite(row[2])) {
                throw std::invalid_argument(fmt::format("actions[{}]: not a finite action", i));
            }
            a.push_back(polar ? swarm::action_id::polar(row[0], row[1], row[2])
                              : swarm::action_id::velocity({row[0], row[1], row[2]}));
        }
        return advance(a);
    }

    [[nodiscard]] int dimensions() const { return core_->actions().dimensions(); }
    [[nodiscard]] py::array_t<double> positions() const { return coordinates(core_->positions(), dimensions()); }
    [[nodiscard]] py::array_t<double> points() const { return coordinates(core_->world().points, dimensions()); }

    env_core& core() { return *core_; }

private:
    py::tuple advance(const std::vector<swarm::action_id>& a) {
        step_result r;
        {
            const py::gil_scoped_release unlocked;
            r = core_->step(a);
        }
        std::vector<bool> outside(r.outside.begin(), r.outside.end());
        py::array_t<bool> terminated(static_cast<py::ssize_t>(outside.size()));
        std::copy(outside.begin(), outside.end(), terminated.mutable_data());
        return py::make_tuple(observations(std::move(r.observations)), to_numpy(std::move(r.rewards)), terminated,
                              r.truncated);
    }

    py::array_t<float> observations(std::unique_ptr<std::vector<float>> obs) const {
        const auto n = static_cast<py::ssize_t>(core_->agents().size());
        if (kind_ == observation_kind::pooled) {
            return to_numpy(std::move(obs), {n, static_cast<py::ssize_t>(core_->actions().size())});
        }
        constexpr py::ssize_t side = action_board::field_side;
        return dimensions() == 3 ? to_numpy(std::move(obs), {n, side, side, side})
                                 : to_numpy(std::move(obs), {n, side, side});
    }

    std::unique_ptr<env_core> core_;
    observation_kind kind_;
};

}  // namespace
}  // namespace maf::python

PYBIND11_MODULE(_maf, m) {
    using namespace maf;
    using namespace maf::python;
    m.doc() = "maf's runtime (use the maf package)";
    m.attr("version") = MAF_VERSION;
    const auto names = swarm::planar_table.names();
    m.attr("action_names") = std::vector<std::string>(names.begin(), names.end());
    const auto spatial = swarm::spatial_table.names();
    m.attr("action_names_3d") = std::vector<std::string>(spatial.begin(), spatial.end());
    py::register_exception<config_error>(m, "ConfigError", PyExc_ValueError);
    py::class_<registry, std::shared_ptr<registry>>(m, "Registry", "maf's classes (built-in and plugins)")
        .def(py::init(&make_registry));

    m.def(
        "read_json_file", [](const std::filesystem::path& file) { return read_json_file(file).dump(); },
        py::arg("file"), "a JSON file's text as maf reads it: at most 64 MiB and 64 levels deep");
    m.def(
        "validate",
        [](registry& reg, const std::string& document, const std::filesystem::path& source) {
            static_cast<void>(load_experiment(parse_json_text(document, source.string()), source, {}, reg));
        },
        py::arg("registry"), py::arg("document"), py::arg("source"));
    m.def(
        "run",
        [](registry& reg, const std::string& document, const std::filesystem::path& source,
           std::optional<std::string> clock, std::optional<double> duration, std::optional<std::uint64_t> seed,
           std::optional<std::filesystem::path> out, std::optional<unsigned> threads, const std::string& log_level) {
            return run(reg, document, source, {std::move(clock), duration, seed, std::move(out), threads, {}, {}},
                       log_level);
        },
        py::arg("registry"), py::arg("document"), py::arg("source"), py::arg("clock"), py::arg("duration"),
        py::arg("seed"), py::arg("out"), py::arg("threads"), py::arg("log_level"));

    py::class_<env_binding>(m, "Env", "the lock-step core of maf.ParallelEnv")
        .def(py::init([](registry& reg, const std::string& document, const std::filesystem::path& source,
                         const std::string& observation, double duration, std::uint64_t seed, unsigned threads,
                         bool paced, std::optional<std::filesystem::path> out, const std::string& reward,
                         double jitter) {
                 env_options o;
                 o.observation = parse_observation(observation, "observation");
                 if (!(duration > 0)) {
                     throw config_error("duration", fmt::format("must be greater than 0 seconds, found {}", duration));
                 }
                 o.duration_s = duration;
                 o.seed = seed;
                 o.threads = threads;
                 o.paced = paced;
                 o.out = std::move(out);
                 const json weights = json::parse(reward);
                 config_reader r(weights, "reward");
                 o.reward = swarm::read_reward_weights(r);
                 r.finish();
                 o.jitter_m = jitter;
                 return std::make_unique<env_binding>(reg, document, source, o);
             }),
             py::arg("registry"), py::arg("document"), py::arg("source"), py::arg("observation"), py::arg("duration"),
             py::arg("seed"), py::arg("threads"), py::arg("paced"), py::arg("out"), py::arg("reward"),
             py::arg("jitter"), py::keep_alive<1, 2>())
        .def("reset", &env_binding::reset, py::arg("seed"))
        .def("step", &env_binding::step, py::arg("actions"))
        .def("step_continuous", &env_binding::step_continuous, py::arg("actions"), py::arg("polar"))
        .def("positions", &env_binding::positions)
        .def("points", &env_binding::points)
        .def("close",
             [](env_binding& e) {
                 const py::gil_scoped_release unlocked;
                 e.core().close();
             })
        .def_property_readonly("agents", [](env_binding& e) { return e.core().agents(); })
        .def_property_readonly("dimensions", &env_binding::dimensions)
        .def_property_readonly("action_names",
                               [](env_binding& e) {
                                   const auto table = e.core().actions().names();
                                   return std::vector<std::string>(table.begin(), table.end());
                               })
        .def_property_readonly("stop", [](env_binding& e) { return e.core().actions().stop(); })
        .def_property_readonly("max_speeds", [](env_binding& e) { return e.core().max_speeds(); })
        .def_property_readonly("arena",
                               [](env_binding& e) {
                                   const auto& a = e.core().world().arena;
                                   return e.dimensions() == 3
                                              ? py::make_tuple(a.x_min, a.x_max, a.y_min, a.y_max, a.z_min, a.z_max)
                                              : py::make_tuple(a.x_min, a.x_max, a.y_min, a.y_max);
                               })
        .def_property_readonly("period_s", [](env_binding& e) { return e.core().period_s(); })
        .def_property_readonly("now_s", [](env_binding& e) { return e.core().now_s(); })
        .def_property_readonly("late_ticks", [](env_binding& e) { return e.core().late_ticks(); })
        .def_property_readonly("episode_seed", [](env_binding& e) { return e.core().episode_seed(); });
}
