// `maf train` with `"method": "dqn"` or `"td3"`: online learning on lock-step episodes (docs/learning.md,
// docs/continuous-actions.md); the learners' updates are in dqn.cpp and td3.cpp.

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "learning/dqn_controller.hpp"
#include "maf/timing.hpp"
#include "q_batch.hpp"
#include "record/plot.hpp"
#include "runtime/experiment.hpp"
#include "runtime/lockstep.hpp"
#include "training.hpp"

namespace maf::learning {

namespace {

using clock_type = std::chrono::steady_clock;

/// What differs between the methods around their learner.
struct method_names {
    std::string section;      // of the training file
    std::string exploration;  // its schedule's section, and train.csv's column
    std::string title;        // of learning_curve.png
    std::string loss;
    std::string controller;  // the drones' class
};

method_names names_of(model_head head) {
    if (head == model_head::q_values) {
        return {"dqn", "epsilon", "Double DQN", "Huber loss", "DQNController"};
    }
    return {"td3", "noise", "TD3", "critic loss (MSE)", "ActorController"};
}

online_settings read_online(config_reader& top, const common_settings& common, model_head head) {
    const auto names = names_of(head);
    online_settings s;
    s.experiment = resolve(common.base, top.required<std::string>("experiment"));
    s.experiment_doc = read_json_file(s.experiment);
    config_reader reward = top.object("reward");
    s.reward = swarm::read_reward_weights(reward);
    config_reader episode = top.object("episode");
    s.episode_s = episode.positive("duration", s.episode_s);
    s.jitter_m = episode.optional<double>("jitter", 0);
    episode.check(s.jitter_m >= 0 && s.jitter_m < 10, "jitter", "must be between 0 and 10 metres");
    config_reader d = top.object(names.section);
    s.episodes = d.optional<unsigned>("episodes", s.episodes);
    d.check(s.episodes >= 1, "episodes", "must be at least 1");
    s.max_minutes = d.optional<double>("max_minutes", 0);
    d.check(s.max_minutes >= 0, "max_minutes", "must be >= 0 (0: no limit)");
    s.gamma = d.optional<double>("gamma", s.gamma);
    d.check(s.gamma >= 0 && s.gamma < 1, "gamma", fmt::format("must be in [0, 1), found {}", s.gamma));
    s.learning_rate = d.positive("learning_rate", s.learning_rate);
    s.batch_size = d.optional<std::size_t>("batch_size", s.batch_size);
    s.replay = d.optional<std::size_t>("replay", s.replay);
    s.warmup = d.optional<std::size_t>("warmup", s.warmup);
    d.check(s.batch_size >= 1 && s.batch_size <= 65536, "batch_size", "must be 1 to 65536");
    d.check(s.replay >= s.batch_size && s.replay <= 10'000'000, "replay", "must hold a batch, and at most 10 million");
    d.check(s.warmup >= s.batch_size, "warmup", "must be at least batch_size");
    s.train_every = d.optional<unsigned>("train_every", s.train_every);
    d.check(s.train_every >= 1, "train_every", "must be at least 1");
    s.grad_clip = d.positive("grad_clip", s.grad_clip);
    s.eval_every = d.optional<unsigned>("eval_every", s.eval_every);
    s.checkpoint_every = d.optional<unsigned>("checkpoint_every", s.checkpoint_every);
    if (auto init = d.maybe<std::string>("init")) {
        s.init = resolve(common.base, *init);
    }
    config_reader e = d.object(names.exploration);
    if (head == model_head::q_values) {
        s.target_update = d.optional<unsigned>("target_update", s.target_update);
        d.check(s.target_update >= 1, "target_update", "must be at least 1");
        s.huber_delta = d.positive("huber_delta", s.huber_delta);
    } else {
        auto& t = s.td3;
        t.actor_learning_rate = d.positive("actor_learning_rate", t.actor_learning_rate);
        t.tau = d.positive("tau", t.tau);
        d.check(t.tau <= 1, "tau", "must be in (0, 1]");
        t.policy_delay = d.optional<unsigned>("policy_delay", t.policy_delay);
        d.check(t.policy_delay >= 1, "policy_delay", "must be at least 1");
        t.target_noise = d.optional<double>("target_noise", t.target_noise);
        t.noise_clip = d.optional<double>("noise_clip", t.noise_clip);
        d.check(t.target_noise >= 0 && t.target_noise <= 2, "target_noise", "must be between 0 and 2");
        d.check(t.noise_clip >= 0 && t.noise_clip <= 2, "noise_clip", "must be between 0 and 2");
        t.max_speed = d.positive("max_speed", t.max_speed);
        if (const json* hidden = d.raw("critic_hidden")) {
            d.check(hidden->is_array() && !hidden->empty() &&
                        std::all_of(hidden->begin(), hidden->end(),
                                    [](const json& h) { return h.is_number_integer() && h.get<int>() >= 1; }),
                    "critic_hidden", "expected a non-empty array of positive integers, such as [64, 64]");
            t.critic_hidden = hidden->get<std::vector<int>>();
        }
    }
    // DQN's epsilon is a probability; TD3's noise a deviation of outputs in [-1, 1].
    const bool q = head == model_head::q_values;
    const double most = q ? 1 : 2;
    s.exploration_start = e.optional<double>("start", q ? s.exploration_start : 0.5);
    s.exploration_end = e.optional<double>("end", q ? s.exploration_end : 0.1);
    e.check(s.exploration_start >= 0 && s.exploration_start <= most, "start",
            fmt::format("must be between 0 and {}", most));
    e.check(s.exploration_end >= 0 && s.exploration_end <= most, "end", fmt::format("must be between 0 and {}", most));
    s.exploration_steps = e.positive("steps", s.exploration_steps);
    return s;
}

/// One episode of a lock-step run flown by `model`; with `learn`, every transition goes to `learn`.
struct episode_result {
    std::size_t steps = 0;
    double reward_sum = 0;  // over drones and steps
    std::size_t drone_steps = 0;
    bool left_arena = false;
};

class online_trainer {
public:
    online_trainer(const online_settings& s, const common_settings& c, const train_options& o, registry& reg,
                   model_head head)
        : s_(s),
          c_(c),
          o_(o),
          reg_(reg),
          head_(head),
          names_(names_of(head)),
          learner_(head == model_head::q_values ? make_dqn_learner(s, c) : make_td3_learner(s, c)),
          online_(learner_->policy()),
          replay_(s.replay, c.input.values(), head == model_head::q_values ? 0 : online_->outputs()),
          rng_(c.seed ^ 0x9e3779b97f4a7c15ULL) {
        model_file_ = o.out / "initial.pt";
        online_->save(model_file_);  // the file the drones' controller names; the batch is ours
    }

    json run() {
        const auto start = clock_type::now();
        csv_log log(o_.out / "train.csv", fmt::format("episode,steps,mean_reward,loss,{},updates,updates_per_s,"
                                                      "elapsed_s,eval_reward",
                                                      names_.exploration));
        std::vector<double> xs, rewards, losses, evals, eval_x;
        double best = -std::numeric_limits<double>::infinity();
        unsigned done = 0;
        std::string stopped = "episodes done";
        bool finished = true;
        for (unsigned ep = 1; ep <= s_.episodes; ++ep) {
            const auto updates_before = updates_;
            const auto t0 = clock_type::now();
            loss_sum_ = 0;
            loss_count_ = 0;
            const auto r = episode(ep, true);
            const double mean = r.drone_steps ? r.reward_sum / static_cast<double>(r.drone_steps) : 0.0;
            const double loss = loss_count_ ? loss_sum_ / static_cast<double>(loss_count_) : NAN;
            const double ups = static_cast<double>(updates_ - updates_before) / std::max(1e-9, seconds_since(t0));
            double eval_reward = NAN;
            if (s_.eval_every > 0 && (ep % s_.eval_every == 0 || ep == s_.episodes)) {
                const auto g = episode(1'000'000 + ep, false);
                eval_reward = g.drone_steps ? g.reward_sum / static_cast<double>(g.drone_steps) : 0.0;
                eval_x.push_back(ep);
                evals.push_back(eval_reward);
                if (eval_reward > best) {
                    best = eval_reward;
                    online_->save(o_.out / "best.pt");
                }
            }
            if (s_.checkpoint_every > 0 && ep % s_.checkpoint_every == 0) {
                online_->save(o_.out / "checkpoints" / fmt::format("episode-{:05}.pt", ep));
            }
            const double elapsed = seconds_since(start);
            log.row(fmt::format("{},{},{:.6f},{},{:.4f},{},{:.1f},{:.2f},{}", ep, r.steps, mean,
                                std::isnan(loss) ? std::string() : fmt::format("{:.6f}", loss), exploration(), updates_,
                                ups, elapsed,
                                std::isnan(eval_reward) ? std::string() : fmt::format("{:.6f}", eval_reward)));
            xs.push_back(ep);
            rewards.push_back(mean);
            losses.push_back(loss);
            done = ep;
            if (o_.progress) {
                const double left = elapsed / ep * (s_.episodes - ep);
                fmt::print(stderr,
                           "maf train: episode {}/{}  reward {:+.4f}{}  loss {:.5f}  {} {:.3f}  {:.0f} updates/s  "
                           "elapsed {}  left {}\n",
                           ep, s_.episodes, mean,
                           std::isnan(eval_reward) ? std::string() : fmt::format(" (greedy {:+.4f})", eval_reward),
                           std::isnan(loss) ? 0.0 : loss, names_.exploration, exploration(), ups, hms(elapsed),
                           hms(s_.max_minutes > 0 ? std::min(left, s_.max_minutes * 60 - elapsed) : left));
            }
            if (s_.max_minutes > 0 && elapsed >= s_.max_minutes * 60) {
                stopped = fmt::format("time limit of {} minutes", s_.max_minutes);
                break;
            }
            if (const auto by = stop_request(o_); !by.empty() && ep < s_.episodes) {
                stopped = fmt::format("stopped by {} after episode {}", by, ep);
                finished = false;
                break;
            }
        }
        online_->save(o_.out / "model.pt");
        if (!std::filesystem::exists(o_.out / "best.pt")) {
            online_->save(o_.out / "best.pt");
        }
        std::filesystem::remove(model_file_);
        std::filesystem::remove_all(o_.out / "episode");
        record::write_line_charts(o_.out / "learning_curve.png", "maf train: " + names_.title, "episode",
                                  {{"mean reward per drone-step (exploring)", xs, rewards},
                                   {"greedy evaluation: mean reward per drone-step", eval_x, evals},
                                   {names_.loss, xs, losses}});
        return {{"method", names_.section},
                {"episodes", done},
                {"stopped", stopped},
                {"finished", finished},
                {"steps", steps_},
                {"updates", updates_},
                {"best_eval_reward", std::isfinite(best) ? json(best) : json()},
                {"wall_s", seconds_since(start)},
                {"model", (o_.out / "model.pt").string()},
                {"best_model", (o_.out / "best.pt").string()},
                {"parameters", online_->parameter_count()}};
    }

private:
    [[nodiscard]] double exploration() const {
        const double f = std::min(1.0, static_cast<double>(steps_) / s_.exploration_steps);
        return s_.exploration_start + f * (s_.exploration_end - s_.exploration_start);
    }

    episode_result episode(unsigned number, bool learn) {
        session_settings ss;
        ss.model = model_file_;
        ss.head = head_;
        ss.max_speed = s_.td3.max_speed;
        ss.input = c_.input;
        ss.duration_s = s_.episode_s;
        ss.seed = c_.seed * 100'003 + number;
        ss.threads = o_.threads;
        ss.jitter_m = s_.jitter_m;
        const json doc = prepare_experiment(s_.experiment_doc, ss);
        const experiment ex = load_experiment(doc, s_.experiment, {}, reg_);
        static_cast<void>(agents_period(ex, names_.controller, "every drone that learns"));
        auto batch = std::make_shared<q_batch>(online_);
        lockstep_run run(ex, reg_,
                         {o_.out / "episode", nullptr, &shared_, [&](run_services& services) {
                              static_cast<void>(services.get<q_batch>(
                                  network_controller::batch_key(model_file_, c_.input), [&] { return batch; }));
                          }});
        batch->set_exploration(learn ? exploration() : 0.0);
        std::vector<std::string> ids;
        for (std::size_t i = 0; i < batch->size(); ++i) {
            ids.push_back(batch->id(i));
        }
        reward_tracker rewards(s_.reward);
        std::vector<std::vector<float>> previous(ids.size());
        episode_result r;
        while (run.step()) {
            ++r.steps;
            const auto got = rewards.update(run.comm(), ids);
            for (std::size_t i = 0; i < ids.size(); ++i) {
                const auto now = batch->input(i);
                if (got) {
                    r.reward_sum += got->reward[i];
                    ++r.drone_steps;
                    r.left_arena = r.left_arena || got->outside[i];
                    if (learn) {
                        replay_.add(previous[i], batch->last_action(i), got->reward[i], now, got->outside[i]);
                    }
                }
                previous[i].assign(now.begin(), now.end());
            }
            if (learn && got) {
                steps_ += 1;
                batch->set_exploration(exploration());
                if (replay_.size() >= s_.warmup && steps_ % s_.train_every == 0) {
                    update();
                }
            }
            if (r.left_arena) {
                break;  // the episode ends when a drone leaves the arena
            }
        }
        run.finish();
        return r;
    }

    /// Every drone that learns must step at every tick, or its transitions would span several.
    void update() {
        loss_sum_ += learner_->update(replay_.draw(s_.batch_size, rng_, c_.input));
        ++loss_count_;
        ++updates_;
    }

    const online_settings& s_;
    const common_settings& c_;
    const train_options& o_;
    registry& reg_;
    model_head head_;
    method_names names_;
    std::unique_ptr<learner> learner_;
    std::shared_ptr<q_model> online_;
    replay_buffer replay_;
    std::mt19937_64 rng_;
    std::filesystem::path model_file_;
    shared_values shared_;  // the perception's tables, made once for every episode
    std::uint64_t steps_ = 0;
    std::uint64_t updates_ = 0;
    double loss_sum_ = 0;
    std::size_t loss_count_ = 0;
};

}  // namespace

q_model initial_model(const online_settings& s, const common_settings& c, model_head head, std::string_view section) {
    if (!s.init) {
        return q_model::create(c.network, c.input, c.seed, head);
    }
    try {
        return q_model::load(*s.init, c.input, head);
    } catch (const model_error& e) {
        throw config_error(fmt::format("{}.init", section), e.what());
    }
}

json train_online(config_reader& top, common_settings& c, const train_options& o, registry& reg, model_head head) {
    const auto s = read_online(top, c, head);
    top.finish();
    session_settings ss;  // the drones that learn decide the network's dimensions
    ss.model = o.out / "initial.pt";
    ss.head = head;
    ss.input = c.input;
    settle_dimensions(c, learner_dimensions(s.experiment_doc, s.experiment, ss, reg),
                      fmt::format("the drones of {}", s.experiment.string()));
    online_trainer trainer(s, c, o, reg, head);
    return trainer.run();
}

}  // namespace maf::learning
