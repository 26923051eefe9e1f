// An example maf plugin: CounterAgent counts with the step its CounterController chooses and records
// each value in counter_<agent_id>.csv; HomingController (homing_controller.cpp) flies a swarm drone home.
// Build it as a shared library (against an installed maf: find_package(maf), link maf::sdk) and list it
// in an experiment:
//   "plugins": ["path/to/libmaf_example_plugin.so"]

#include <cstdint>
#include <fstream>

#include <fmt/format.h>

#include <maf/plugin.hpp>

#include "example_plugin.hpp"

namespace {

struct counter_state {
    static constexpr std::string_view type_name = "example.CounterState";
    std::int64_t value = 0;
};
void to_json(maf::json& j, const counter_state& s) {
    j = maf::json{{"value", s.value}};
}
void from_json(const maf::json& j, counter_state& s) {
    j.at("value").get_to(s.value);
}

/// Decides how much to add: `increment` (default 1), until `limit` (optional) is reached.
class counter_controller final : public maf::controller_of<counter_state, std::int64_t> {
public:
    explicit counter_controller(maf::config_reader& config)
        : increment_(config.optional<std::int64_t>("increment", 1)),
          limit_(config.optional<std::int64_t>("limit", INT64_MAX)) {}

    /// What `maf plugins --details CounterController` lists; the reader checks the reads above against it.
    [[nodiscard]] static maf::config_keys config_keys() {
        return {maf::key_of<std::int64_t>("increment", 1, "how much to add each step"),
                maf::key_of<std::int64_t>("limit", INT64_MAX, "add nothing once the value reaches this")};
    }

    [[nodiscard]] std::int64_t predict(const counter_state& s) override { return s.value >= limit_ ? 0 : increment_; }

private:
    std::int64_t increment_;
    std::int64_t limit_;
};

class counter_agent final : public maf::agent {
public:
    explicit counter_agent(maf::component_args& args)
        : controller_(args.take_controller<maf::controller_of<counter_state, std::int64_t>>("CounterController")),
          id_(args.config.required<std::string>("agent_id")),
          state_{args.config.optional<std::int64_t>("start", 0)} {}

    [[nodiscard]] static maf::config_keys config_keys() {
        return {maf::required_key<std::string>("agent_id", "the agent's id; its records are counter_<id>.csv"),
                maf::key_of<std::int64_t>("start", 0, "the value it starts from")};
    }

    void init(maf::context& ctx) override {
        out_.open(ctx.run_dir() / fmt::format("counter_{}.csv", id_));
        out_ << "time_s,value\n";
    }

    void step(maf::context& ctx, const maf::tick& t) override {
        state_.value += controller_->predict(state_);
        ctx.comm().publish("agents", id_, state_);
        out_ << fmt::format("{:.3f},{}\n", t.seconds(), state_.value) << std::flush;
    }

private:
    std::unique_ptr<maf::controller_of<counter_state, std::int64_t>> controller_;
    std::string id_;
    counter_state state_;
    std::ofstream out_;
};

}  // namespace

MAF_PLUGIN(registry) {
    registry.add<counter_agent>("CounterAgent", "example plugin agent: counts by its controller's increments");
    registry.add<counter_controller>("CounterController", "example plugin controller: a fixed increment up to a limit");
    register_homing_controller(registry);
}
