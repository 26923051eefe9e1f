#include "local.hpp"

#include <set>

#include <fmt/format.h>

#include "common.hpp"

namespace maf {

struct local_components::local {
    std::unique_ptr<component> target;
    std::unique_ptr<context> ctx;
    task t;
    cohort_publisher* cohort = nullptr;  ///< the cohort it publishes with
};

local_components::local_components(const settings& s)
    : control_(*s.control), values_(s.shared != nullptr ? *s.shared : own_values_.emplace()) {
    for (const component_spec* spec : s.specs) {
        const auto period = s.virtual_clock ? std::chrono::nanoseconds(0) : spec->period;
        auto& p = cohorts_[{period, spec->communicator}];
        if (!p) {
            p = std::make_unique<cohort_publisher>(*s.comms.at(spec->communicator));
        }
        auto l = std::make_unique<local>();
        l->cohort = p.get();
        l->ctx = std::make_unique<context>(p->add_member(), s.dir, s.log, identity_of(*s.ex, *spec), services_,
                                           s.request_stop);
        l->target = build_component(*spec, *s.reg, values_, s.ex->run.seed);
        l->t = task{l->target.get(), l->ctx.get(), spec->period};
        locals_.push_back(std::move(l));
    }
    if (s.prepare) {
        s.prepare(services_);
    }
    // The run's emergency stop and the components' are one: whichever is pulled pulls the other, once.
    control_.on_emergency([this](const std::string& why) { services_.emergency().pull(why); });
    services_.emergency().on_pull([this](const std::string& why) { control_.emergency(why); });
}

local_components::~local_components() {
    control_.on_emergency({});
}

void local_components::init() {
    for (auto& l : locals_) {
        try {
            l->target->init(*l->ctx);
            tasks_.push_back(&l->t);
        } catch (const std::exception& e) {
            control_.fail(l->ctx->name(), fmt::format("init: {}", e.what()));
            break;
        }
    }
}

std::vector<cohort> local_components::realtime_cohorts() {
    std::map<cohort_publisher*, cohort> by_publisher;
    for (std::size_t i = 0; i < tasks_.size(); ++i) {  // they are the first locals: init stops at a failure
        auto& l = *locals_[i];
        auto& c = by_publisher[l.cohort];
        if (c.members.empty()) {
            c.commit = [p = l.cohort] { p->commit(); };
            c.begin = [p = l.cohort] { p->begin(); };
        }
        c.members.push_back(&l.t);
    }
    std::vector<cohort> out;
    for (auto& [publisher, c] : by_publisher) {
        try {
            publisher->commit();
        } catch (const communicator_error& e) {
            control_.fail(c.members.front()->ctx->name(), fmt::format("publishing what init published: {}", e.what()));
        }
        out.push_back(std::move(c));
    }
    return out;
}

void local_components::commit() {
    for (auto& [key, publisher] : cohorts_) {
        publisher->commit();
    }
}

void local_components::invalidate_reads() noexcept {
    for (auto& [key, publisher] : cohorts_) {
        publisher->begin();
    }
}

void local_components::shutdown() {
    for (auto* t : tasks_) {
        try {
            t->target->shutdown(*t->ctx);
        } catch (const std::exception& e) {
            control_.fail(t->ctx->name(), fmt::format("shutdown: {}", e.what()));
        }
    }
}

std::vector<component_stats> local_components::stats() const {
    std::vector<component_stats> out;
    out.reserve(tasks_.size());
    for (const auto* t : tasks_) {
        out.push_back(stats_of(*t));
    }
    return out;
}

std::function<void()> tick_commit(local_components& locals, tick_barrier* barrier, run_control& control,
                                  std::function<bool()> keep_waiting) {
    return
        [&locals, barrier, &control, keep_waiting = std::move(keep_waiting), generation = std::uint64_t{0}]() mutable {
            const auto in_step = [&] {
                if (barrier == nullptr || barrier->arrive_and_wait(generation++, keep_waiting)) {
                    return true;
                }
                control.request_stop("another process of the run stopped");
                return false;
            };
            try {
                if (!in_step()) {  // every process has stepped the tick
                    return;
                }
                locals.commit();
                if (!in_step()) {  // every process has committed it
                    return;
                }
            } catch (const communicator_error& e) {
                control.fail(barrier != nullptr ? "the tick barrier" : "the tick's commit", e.what());
                return;
            }
            locals.invalidate_reads();
        };
}

void run_virtual_clock(const experiment& ex, local_components& locals, tick_barrier* barrier, run_control& control,
                       const std::function<bool()>& interrupted, const std::function<bool()>& keep_waiting,
                       std::optional<double> speed) {
    std::vector<task*> tasks = locals.tasks();
    std::vector<task> everyone;  // without a component: when the components of the other processes are due
    if (barrier != nullptr) {
        std::set<std::chrono::nanoseconds> periods;
        for (const auto& spec : ex.components) {
            periods.insert(spec.period);
        }
        for (const auto period : periods) {
            everyone.push_back(task{nullptr, nullptr, period});
        }
        for (auto& t : everyone) {
            tasks.push_back(&t);
        }
    }
    run_virtual(tasks, pool_size(ex.run), control,
                std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(*ex.run.duration_s)),
                tick_commit(locals, barrier, control, keep_waiting), interrupted, speed);
}

}  // namespace maf
