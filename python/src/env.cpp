#include "env.hpp"

#include <stdlib.h>  // mkdtemp

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include <fmt/format.h>

#include "runtime/experiment.hpp"

namespace maf::python {

action_board::action_board(observation_kind kind, const swarm::action_table& table)
    : kind_(kind),
      table_(table),
      size_(kind == observation_kind::pooled ? table.size()
                                             : static_cast<std::size_t>(std::pow(field_side, table.dimensions()))) {}

std::size_t action_board::join(const std::string& id) {
    ids_.push_back(id);
    actions_.push_back(swarm::action_id::at(table_.stop()));
    positions_.emplace_back();
    buffer_->resize(ids_.size() * size_);
    return ids_.size() - 1;
}

void action_board::observe(std::size_t slot, const swarm::drone_observation& o) {
    if (o.actions->dimensions() != table_.dimensions()) {
        throw std::runtime_error(fmt::format("{}: the environment's drones move in {}D, and this one has {} actions",
                                             ids_[slot], table_.dimensions(), o.actions->size()));
    }
    positions_[slot] = o.position;
    float* out = buffer_->data() + slot * size_;
    if (kind_ == observation_kind::pooled) {
        const double cells = swarm::pooled_block_cells(field_side, table_.dimensions());
        for (std::size_t k = 0; k < table_.size(); ++k) {
            out[k] = static_cast<float>(o.pooled[k] / cells);
        }
        return;
    }
    if (o.field.size() != size_) {
        throw std::runtime_error(fmt::format(
            "{}: a field observation needs the drone's {}-value field ({}^{}), and the drone gave {} values",
            ids_[slot], size_, field_side, table_.dimensions(), o.field.size()));
    }
    std::copy(o.field.begin(), o.field.end(), out);
}

void action_board::set_actions(std::span<const swarm::action_id> actions) {
    std::copy(actions.begin(), actions.end(), actions_.begin());
}

std::unique_ptr<std::vector<float>> action_board::observations() {
    auto out = std::move(buffer_);
    // Drones that hold (past their total_time) do not observe again: they keep their last observation.
    buffer_ = std::make_unique<std::vector<float>>(*out);
    return out;
}

observation_kind parse_observation(const std::string& name, const std::string& path) {
    if (name == "pooled") {
        return observation_kind::pooled;
    }
    if (name == "field") {
        return observation_kind::field;
    }
    throw config_error(path, fmt::format("expected \"pooled\" or \"field\", found \"{}\"", name));
}

env_controller::env_controller(config_reader& config)
    : kind_(parse_observation(config.optional<std::string>("observation", "pooled"), config.path_of("observation"))) {}

void env_controller::init(context& ctx) {
    // The environment makes the board before the run (env_core::reset); an experiment that names this controller
    // itself gets a 2D one.
    board_ = ctx.services().get<action_board>(
        board_key, [&] { return std::make_shared<action_board>(kind_, swarm::planar_table); });
    slot_ = board_->join(ctx.id());
}

swarm::action_id env_controller::predict(const swarm::drone_observation& /*o*/) {
    return board_->action(slot_);
}

namespace {

/// A drone's `max_vel`: its config's, or its class's default; 0 if its class has no such key.
double max_vel_of(const component_spec& c, registry& reg) {
    if (c.config.contains("max_vel") && c.config["max_vel"].is_number()) {
        return c.config["max_vel"].get<double>();
    }
    if (const auto* r = reg.find(kind::agent, c.class_name); r != nullptr && r->keys) {
        for (const auto& k : *r->keys) {
            if (k.name == "max_vel" && k.fallback.is_number()) {
                return k.fallback.get<double>();
            }
        }
    }
    return 0;
}

}  // namespace

env_core::env_core(const nlohmann::json& doc, std::filesystem::path source, const env_options& options, registry& reg)
    : doc_(doc), source_(std::move(source)), options_(options), reg_(reg), rewards_(options.reward) {
    std::string pattern = (std::filesystem::temp_directory_path() / "maf-env-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) {
        throw std::runtime_error("cannot make a temporary directory for the environment's runs");
    }
    scratch_ = pattern;
    seed_ = options.seed;
    // The experiment is checked now, so that a wrong config fails here and the agents are known before the
    // first episode.
    const experiment ex = load_experiment(prepare(seed_), source_, {}, reg_);
    period_ = agents_period(ex, env_controller::class_name, "every drone of a ParallelEnv");
    table_ = &swarm::table_for(agents_dimensions(ex, env_controller::class_name, "the drones of a ParallelEnv"));
    for (const auto& c : ex.components) {
        if (c.controller_class == env_controller::class_name) {
            agents_.push_back(c.id);
            max_speeds_.push_back(max_vel_of(c, reg_));
        }
    }
    observation_size_ = action_board(options.observation, *table_).observation_size();
}

nlohmann::json env_core::prepare(std::uint64_t seed) const {
    swarm::session_settings s;
    const char* observation = options_.observation == observation_kind::pooled ? "pooled" : "field";
    s.controller = nlohmann::json{{"class_name", env_controller::class_name},
                                  {"params", {{"config", {{"observation", observation}}}}}};
    s.needs_field = options_.observation == observation_kind::field;
    s.duration_s = options_.duration_s;
    s.seed = seed;
    s.threads = options_.threads;
    s.records = options_.out.has_value();
    s.jitter_m = options_.jitter_m;
    return swarm::prepare_experiment(doc_, s);
}

env_core::~env_core() {
    run_.reset();  // errors of a shutdown are logged by the run
    std::error_code ignored;
    std::filesystem::remove_all(scratch_, ignored);
}

std::unique_ptr<std::vector<float>> env_core::reset(std::optional<std::uint64_t> seed) {
    close();
    seed_ = seed ? *seed : (episodes_ == 0 ? options_.seed : seed_ + 1);
    const experiment ex = load_experiment(prepare(seed_), source_, {}, reg_);
    auto board = std::make_shared<action_board>(options_.observation, *table_);
    lockstep_options lo;
    lo.run_dir = options_.out ? *options_.out / fmt::format("episode-{}", episodes_) : scratch_;
    lo.shared = &shared_;
    lo.prepare = [&](run_services& services) {
        static_cast<void>(services.get<action_board>(env_controller::board_key, [&] { return board; }));
    };
    lo.paced = options_.paced;
    run_ = std::make_unique<lockstep_run>(ex, reg_, lo);
    if (options_.out) {  // a run directory like maf run's, that maf.load_run and maf plot read
        std::ofstream(lo.run_dir / "config.json") << ex.document.dump(2) << '\n';
    }
    board_ = std::move(board);
    if (board_->ids() != agents_) {
        throw std::runtime_error("the drones that joined the environment are not the experiment's agents");
    }
    ++episodes_;
    // Two ticks in which every drone holds (STOP): what is published in a tick is seen in the next, so the
    // drones' first observations would be empty, and their second would not show the points of interest.
    static_cast<void>(advance() && advance());
    rewards_ = swarm::reward_tracker(options_.reward);
    static_cast<void>(rewards_.update(board_->positions(), run_->comm()));
    return board_->observations();
}

step_result env_core::step(std::span<const swarm::action_id> actions) {
    if (!run_) {
        throw std::logic_error("step() before reset(): call reset() to start an episode");
    }
    if (actions.size() != agents_.size()) {
        throw std::invalid_argument(
            fmt::format("step() takes one action per agent: {} agents, {} actions", agents_.size(), actions.size()));
    }
    board_->set_actions(actions);
    const bool stepped = advance();
    step_result r;
    const auto rewards = rewards_.update(board_->positions(), run_->comm());
    if (stepped && rewards) {
        r.rewards = rewards->reward;
        r.outside.assign(rewards->outside.begin(), rewards->outside.end());
    } else {
        r.rewards.assign(agents_.size(), 0.0);
        r.outside.assign(agents_.size(), 0);
    }
    const auto duration = std::chrono::duration<double>(options_.duration_s);
    r.truncated = !stepped || run_->now() + period_ >= duration;
    r.observations = board_->observations();
    return r;
}

bool env_core::advance() {
    // The drones step at every multiple of their period; other ticks are those of components with other
    // delays (an environment's), after which the drones' is next.
    bool stepped = false;
    while ((stepped = run_->step()) && run_->now() % period_ != std::chrono::nanoseconds::zero()) {
    }
    return stepped;
}

void env_core::close() {
    if (run_) {
        const auto run = std::move(run_);
        run->finish();
    }
}

double env_core::now_s() const {
    return run_ ? std::chrono::duration<double>(run_->now()).count() : 0.0;
}

}  // namespace maf::python
