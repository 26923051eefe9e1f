#include "status.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "maf/status.hpp"
#include "maf/timing.hpp"

namespace maf {

namespace {
constexpr auto status_period = std::chrono::milliseconds(500);
}  // namespace

void to_json(json& j, const component_stats& s) {
    j = json{{"component", s.component},
             {"steps", s.steps},
             {"overruns", s.overruns},
             {"skipped", s.skipped},
             {"longest_step_ms", s.longest_step_ms}};
    if (!s.notes.empty()) {
        j["notes"] = s.notes;
    }
}

void from_json(const json& j, component_stats& s) {
    j.at("component").get_to(s.component);
    j.at("steps").get_to(s.steps);
    j.at("overruns").get_to(s.overruns);
    j.at("skipped").get_to(s.skipped);
    s.notes = j.value("notes", std::vector<std::string>{});
    j.at("longest_step_ms").get_to(s.longest_step_ms);
}

void to_json(json& j, const start_signal& s) {
    j = json{{"process", s.process}};
}

void from_json(const json& j, start_signal& s) {
    j.at("process").get_to(s.process);
}

component_stats stats_of(const task& t, const context& who) {
    return {
        who.name(), t.steps, t.overruns, t.skipped, std::chrono::duration<double, std::milli>(t.longest_step).count(),
        who.notes()};
}

void log_stats(spdlog::logger& log, const std::vector<component_stats>& stats) {
    constexpr std::size_t listed = 50;
    if (stats.size() <= listed) {
        for (const auto& s : stats) {
            log.info("{}: {} steps, {} overruns ({} periods skipped), longest step {:.3f} ms", s.component, s.steps,
                     s.overruns, s.skipped, s.longest_step_ms);
        }
        return;
    }
    component_stats all;
    all.component = fmt::format("{} components", stats.size());
    for (const auto& s : stats) {
        all.steps += s.steps;
        all.overruns += s.overruns;
        all.skipped += s.skipped;
        all.longest_step_ms = std::max(all.longest_step_ms, s.longest_step_ms);
    }
    log.info("{}: {} steps, {} overruns ({} periods skipped), longest step {:.3f} ms; each in summary.json",
             all.component, all.steps, all.overruns, all.skipped, all.longest_step_ms);
}

status_publisher::status_publisher(std::string experiment, std::string id, std::size_t components,
                                   const run_control& control, std::vector<communicator*> comms, spdlog::logger& log)
    : experiment_(std::move(experiment)),
      id_(std::move(id)),
      components_(components),
      control_(control),
      comms_(std::move(comms)),
      log_(log),
      start_(std::chrono::steady_clock::now()),
      next_(start_) {}

void status_publisher::poll() {
    if (std::chrono::steady_clock::now() >= next_) {
        next_ += status_period;
        publish(true);
    }
}

void status_publisher::publish(bool running) {
    const run_status status{experiment_, running,          seconds_since(start_),
                            components_, control_.steps(), control_.overruns()};
    for (auto* c : comms_) {
        try {
            c->publish(status_channel, id_, status);
        } catch (const communicator_error& e) {
            log_.warn("could not publish the run's status: {}", e.what());
        }
    }
}

}  // namespace maf
