#pragma once
// One typed editor of an experiment document, the JSON of an experiment file, for everything that changes one
// before it is loaded: the command line's overrides (`--clock`, `--viewer`, ...), the lock-step sessions of
// training, evaluation and Python, and the benchmarks.

#include <cstdint>
#include <filesystem>
#include <string_view>

#include <nlohmann/json.hpp>

namespace maf {

/// Edits an experiment document in place. What the document should hold and does not (a `run` that is not an
/// object, an `agents` that is not an array) is left as it is, for the loader to report with its JSON path.
class experiment_document {
public:
    using json = nlohmann::json;

    explicit experiment_document(json document) : doc_(std::move(document)) {}

    // The run's settings (`run`).
    experiment_document& set_clock(std::string_view clock);  ///< "realtime" or "virtual"
    experiment_document& set_duration(double seconds);
    experiment_document& set_seed(std::uint64_t seed);
    experiment_document& set_threads(unsigned threads);
    /// Under the virtual clock: simulated seconds per second of wall time (1: as fast as real time).
    experiment_document& set_speed(double speed);
    experiment_document& set_out(const std::filesystem::path& dir);
    experiment_document& clear_out();

    /// `entry` becomes the experiment's one communicator, and no component names another.
    experiment_document& use_only_communicator(json entry);
    /// Every component runs as a Thread worker of the root.
    experiment_document& run_as_threads();
    /// Adds the log handler `entry`, unless the experiment has one of its class already.
    experiment_document& add_log_handler(json entry);
    experiment_document& drop_log_handlers();
    /// Every agent that has a controller is flown by `controller` (`{"class_name", "params"}`) instead.
    experiment_document& replace_controllers(const json& controller);
    /// Calls `edit(entry)` for every agent entry (an object), in order.
    template <class F>
    experiment_document& each_agent(F&& edit) {
        if (json* agents = section("agents")) {
            for (auto& entry : *agents) {
                if (entry.is_object()) {
                    edit(entry);
                }
            }
        }
        return *this;
    }
    /// Agent entry `entry` makes `count` copies, in worker processes: `processes` shards of them, or with 0
    /// a process each.
    experiment_document& scale_agents(std::size_t entry, unsigned count, bool in_processes = false,
                                      unsigned processes = 0);

    [[nodiscard]] const json& document() const noexcept { return doc_; }
    /// The edited document; the editor is left empty.
    [[nodiscard]] json take() { return std::move(doc_); }

private:
    /// The `run` object, made if missing; null when `run` is something else.
    json* run();
    /// Sets `run.key` (when `run` is an object).
    experiment_document& set_run(std::string_view key, json value);
    /// The array `name` of component entries, or null.
    json* section(std::string_view name);

    json doc_;
};

}  // namespace maf
