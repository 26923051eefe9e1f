// `maf eval`: an experiment as written and flown by a model, side by side.

#include <fmt/format.h>

#include "learning/train.hpp"
#include "maf/experiment_document.hpp"
#include "maf/record_file.hpp"
#include "record/metrics.hpp"
#include "runtime/experiment.hpp"
#include "runtime/lockstep.hpp"
#include "session.hpp"

namespace maf::learning {

json evaluate(const std::filesystem::path& model, const std::filesystem::path& experiment_file,
              const eval_options& options, registry& reg) {
    const json reward = options.reward.is_null() ? json::object() : options.reward;  // the readers keep a reference
    config_reader rr(reward, "reward");
    const auto weights = swarm::read_reward_weights(rr);
    rr.finish();
    const json doc = read_json_file(experiment_file);
    const json input_config{{"input", options.input}, {"frames", options.frames}};
    config_reader in(input_config, "");
    auto input = read_input_spec(in);
    session_settings flown;
    flown.model = std::filesystem::absolute(model);
    input.dimensions = learner_dimensions(doc, experiment_file, flown, reg);
    try {
        flown.head = read_head(*flown.model, input);  // a Q-network or an actor, told by its outputs
    } catch (const model_error& e) {
        throw config_error("MODEL", e.what());
    }
    json sides = json::object();
    for (const bool with_model : {false, true}) {
        session_settings ss;
        if (with_model) {
            ss.model = flown.model;
            ss.head = flown.head;
        }
        ss.input = input;
        ss.exploration = options.epsilon;
        ss.max_speed = options.max_speed;
        ss.duration_s = options.duration_s;
        ss.seed = 1;
        ss.threads = options.threads;
        ss.records = true;
        // The metrics read positions.csv.
        json prepared =
            experiment_document(prepare_experiment(doc, ss)).add_log_handler({{"class_name", "PositionLogger"}}).take();
        const std::string name = !with_model ? "as_written" : flown.head == model_head::q_values ? "dqn" : "actor";
        const auto dir = options.out / name;
        if (std::filesystem::exists(dir / "config.json")) {
            throw std::runtime_error(fmt::format("{} already holds a run; choose another --out", dir.string()));
        }
        const experiment ex = load_experiment(prepared, experiment_file, {}, reg);
        std::filesystem::create_directories(dir);
        write_record(dir / "config.json", ex.document.dump(2) + '\n');
        lockstep_run run(ex, reg, {dir, nullptr, nullptr, {}});
        std::vector<std::string> ids;
        for (const auto& c : ex.components) {
            if (c.what == kind::agent) {
                ids.push_back(c.id);
            }
        }
        reward_tracker rewards(weights);
        double sum = 0;
        std::size_t count = 0;
        while (run.step()) {
            if (const auto got = rewards.update(run.comm(), ids)) {
                for (const double r : got->reward) {
                    sum += r;
                    ++count;
                }
            }
        }
        run.finish();
        json m = record::run_metrics(dir);
        m["mean_reward_per_drone_step"] = count ? sum / static_cast<double>(count) : 0.0;
        m["reward_per_drone_and_episode"] = ids.empty() ? 0.0 : sum / static_cast<double>(ids.size());
        sides[name] = m;
    }
    return sides;
}

}  // namespace maf::learning
