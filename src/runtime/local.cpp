#include "local.hpp"

#include <set>

#include <fmt/format.h>

#include "common.hpp"

namespace maf {

namespace {

/// Members of a block stepped per task: small enough that the pool's threads end a tick together, big enough that
/// what a range does once (its reads, its batch of publishes) is paid by many.
constexpr std::size_t range_members = 256;

}  // namespace

/// The task of a block's range: one step_block call for its members.
class local_components::block_range final : public component {
public:
    explicit block_range(block_steppable& first) : first_(first) {}
    void add(component& member, context& ctx) {
        members_.push_back(&member);
        contexts_.push_back(&ctx);
    }
    void step(context& ctx, const tick& t) override { first_.step_block(members_, contexts_, ctx, t); }
    [[nodiscard]] std::size_t size() const noexcept { return members_.size(); }
    [[nodiscard]] const block_steppable& first() const noexcept { return first_; }

private:
    block_steppable& first_;
    std::vector<component*> members_;
    std::vector<context*> contexts_;
};

struct local_components::local {
    std::unique_ptr<component> target;
    std::unique_ptr<context> ctx;
    task t;
    cohort_publisher* cohort = nullptr;  ///< the cohort it publishes with
    const component_spec* spec = nullptr;
    const task* stepped_by = &t;             ///< its own task, or its block range's
    const block_steppable* block = nullptr;  ///< the block it steps in, if any
};

struct local_components::range {
    std::unique_ptr<block_range> target;
    std::unique_ptr<context> ctx;
    task t;
    cohort_publisher* cohort = nullptr;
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
        l->spec = spec;
        l->ctx = std::make_unique<context>(p->add_member(), s.dir, s.log, identity_of(*s.ex, *spec), services_,
                                           s.request_stop);
        l->target = build_component(*spec, *s.reg, values_, s.ex->run.seed);
        l->t = task{l->target.get(), l->ctx.get(), spec->period};
        locals_.push_back(std::move(l));
    }
    if (s.ex->run.blocks) {
        make_blocks(s);
    }
    if (s.prepare) {
        s.prepare(services_);
    }
    // The run's emergency stop and the components' are one: whichever is pulled pulls the other, once.
    control_.on_emergency([this](const std::string& why) { services_.emergency().pull(why); });
    services_.emergency().on_pull([this](const std::string& why) { control_.emergency(why); });
}

void local_components::make_blocks(const settings& s) {
    for (std::size_t i = 0; i < locals_.size();) {
        local& first = *locals_[i];
        auto* block = dynamic_cast<block_steppable*>(first.target.get());
        std::size_t end = i + 1;
        if (block != nullptr && first.spec->copy.count > 1) {
            const auto same_block = [&](const local& l) {
                return l.spec->copy.entry == first.spec->copy.entry && l.cohort == first.cohort &&
                       l.spec->period == first.spec->period && block->joins(*l.target);
            };
            while (end < locals_.size() && same_block(*locals_[end])) {
                ++end;
            }
        }
        if (end - i > 1) {
            make_ranges(s, *block, i, end);
        }
        i = end;
    }
}

void local_components::make_ranges(const settings& s, block_steppable& block, std::size_t first, std::size_t end) {
    const auto& spec = *locals_[first]->spec;
    const std::size_t count = (end - first + range_members - 1) / range_members;
    for (std::size_t from = first; from < end; from += range_members) {
        auto r = std::make_unique<range>();
        r->cohort = locals_[first]->cohort;
        r->target = std::make_unique<block_range>(block);
        const std::size_t to = std::min(end, from + range_members);
        const component_identity who{
            spec.copy.entry,
            fmt::format("{} ({} copies {} to {}, range {} of {})", spec.copy.entry, spec.class_name,
                        locals_[from]->spec->copy.index, locals_[to - 1]->spec->copy.index,
                        (from - first) / range_members + 1, count),
            s.ex->run.name, spec.period, 0};
        r->ctx = std::make_unique<context>(r->cohort->add_member(), s.dir, s.log, who, services_, s.request_stop);
        r->t = task{r->target.get(), r->ctx.get(), spec.period};
        for (std::size_t k = from; k < to; ++k) {
            local& member = *locals_[k];
            r->target->add(*member.target, *member.ctx);
            member.stepped_by = &r->t;
            member.block = &block;
        }
        r->t.components = to - from;
        ranges_.push_back(std::move(r));
    }
}

local_components::~local_components() {
    control_.on_emergency({});
}

void local_components::init() {
    for (auto& l : locals_) {
        try {
            l->target->init(*l->ctx);
            ++initialised_;
        } catch (const std::exception& e) {
            control_.fail(l->ctx->name(), fmt::format("init: {}", e.what()));
            return;
        }
    }
    // What the clock steps: each component on its own, or its block's ranges where the block's first copy was.
    std::size_t listed_ranges = 0;
    for (auto& l : locals_) {
        if (l->stepped_by == &l->t) {
            tasks_.push_back(&l->t);
            task_cohorts_.push_back(l->cohort);
        } else {
            // The ranges are made block by block in config order: at a block's first copy, they are the next.
            for (; listed_ranges < ranges_.size() && &ranges_[listed_ranges]->target->first() == l->block;
                 ++listed_ranges) {
                tasks_.push_back(&ranges_[listed_ranges]->t);
                task_cohorts_.push_back(ranges_[listed_ranges]->cohort);
            }
        }
    }
}

std::vector<cohort> local_components::realtime_cohorts() {
    std::map<cohort_publisher*, cohort> by_publisher;
    for (std::size_t i = 0; i < tasks_.size(); ++i) {
        cohort_publisher* publisher = task_cohorts_[i];
        auto& c = by_publisher[publisher];
        if (c.members.empty()) {
            c.commit = [publisher] { publisher->commit(); };
            c.begin = [publisher] { publisher->begin(); };
        }
        c.members.push_back(tasks_[i]);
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
    for (std::size_t i = 0; i < initialised_; ++i) {
        auto& l = *locals_[i];
        try {
            l.target->shutdown(*l.ctx);
        } catch (const std::exception& e) {
            control_.fail(l.ctx->name(), fmt::format("shutdown: {}", e.what()));
        }
    }
}

std::vector<component_stats> local_components::stats() const {
    std::vector<component_stats> out;
    out.reserve(initialised_);
    for (std::size_t i = 0; i < initialised_; ++i) {
        const auto& l = *locals_[i];
        out.push_back(stats_of(*l.stepped_by, *l.ctx));  // a block's members: their range's figures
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
