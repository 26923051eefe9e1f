#include "local.hpp"

#include <set>

#include <fmt/format.h>

#include "common.hpp"

namespace maf {

struct local_components::local {
    std::unique_ptr<component> target;
    std::unique_ptr<context> ctx;
    task t;
    cohort_publisher* cohort = nullptr;  ///< in real time: the cohort it steps and publishes with
};

local_components::local_components(const settings& s) : control_(*s.control) {
    for (const component_spec* spec : s.specs) {
        communicator* comm = s.comms.at(spec->communicator);
        auto l = std::make_unique<local>();
        if (!s.virtual_clock) {
            auto& p = cohorts_[{spec->period, spec->communicator}];
            if (!p) {
                p = std::make_unique<cohort_publisher>(*comm);
            }
            l->cohort = p.get();
            comm = &p->add_member();
        } else if (comm->crosses_processes()) {
            auto& cache = caches_[spec->communicator];
            if (!cache) {
                cache = std::make_unique<read_cache>(*comm);
            }
            comm = cache.get();
        }
        l->ctx = std::make_unique<context>(*comm, s.dir, s.log, identity_of(*s.ex, *spec), services_, s.request_stop);
        l->target = build_component(*spec, *s.reg, values_, s.ex->run.seed);
        l->t = task{l->target.get(), l->ctx.get(), spec->period};
        locals_.push_back(std::move(l));
    }
}

local_components::~local_components() = default;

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

void local_components::invalidate_reads() noexcept {
    for (auto& [index, cache] : caches_) {
        cache->invalidate();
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

void run_virtual_clock(const experiment& ex, local_components& locals, const std::vector<communicator*>& comms,
                       tick_barrier* barrier, run_control& control, const std::function<bool()>& interrupted,
                       const std::function<bool()>& keep_waiting) {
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
    std::uint64_t generation = 0;
    const auto in_step = [&] {
        if (barrier == nullptr || barrier->arrive_and_wait(generation++, keep_waiting)) {
            return true;
        }
        control.request_stop("another process of the run stopped");
        return false;
    };
    const auto commit = [&] {
        try {
            if (!in_step()) {  // every process has stepped the tick
                return;
            }
            for (auto* c : comms) {
                c->commit();
            }
            if (!in_step()) {  // every process has committed it
                return;
            }
        } catch (const communicator_error& e) {
            control.fail("the tick barrier", e.what());
            return;
        }
        locals.invalidate_reads();
    };
    run_virtual(tasks, pool_size(ex.run), control,
                std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(*ex.run.duration_s)),
                commit, interrupted);
}

}  // namespace maf
