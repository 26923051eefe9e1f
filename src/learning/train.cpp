// `maf train` (Double DQN and behaviour cloning) and `maf eval`, on libtorch.

#include "learning/train.hpp"

#include <chrono>
#include <cmath>
#include <random>

#include <fmt/chrono.h>
#include <fmt/format.h>

#include "learning/dqn_controller.hpp"
#include "maf/config.hpp"
#include "maf/record_file.hpp"
#include "network.hpp"
#include "q_batch.hpp"
#include "record/metrics.hpp"
#include "record/plot.hpp"
#include "record/recording.hpp"
#include "runtime/experiment.hpp"
#include "runtime/lockstep.hpp"
#include "session.hpp"

namespace maf::learning {

namespace {

using clock_type = std::chrono::steady_clock;

double seconds_since(clock_type::time_point t) {
    return std::chrono::duration<double>(clock_type::now() - t).count();
}

std::string hms(double s) {
    const auto total = static_cast<long>(std::max(0.0, s));
    return fmt::format("{}:{:02}:{:02}", total / 3600, total / 60 % 60, total % 60);
}

/// A CSV file written row by row and flushed, so that a stopped training keeps what it did.
class csv_log {
public:
    csv_log(const std::filesystem::path& file, const std::string& header) : out_(file) { row(header); }
    void row(const std::string& line) { out_.append(line + '\n'); }

private:
    record_file out_;
};

/// Uniform experience replay of fixed capacity.
class replay_buffer {
public:
    replay_buffer(std::size_t capacity, std::size_t values) : capacity_(capacity), values_(values) {
        states_.resize(capacity * values);
        next_.resize(capacity * values);
        actions_.resize(capacity);
        rewards_.resize(capacity);
        done_.resize(capacity);
    }
    void add(std::span<const float> s, swarm::action a, double r, std::span<const float> s2, bool done) {
        const std::size_t i = head_;
        std::copy(s.begin(), s.end(), states_.begin() + static_cast<std::ptrdiff_t>(i * values_));
        std::copy(s2.begin(), s2.end(), next_.begin() + static_cast<std::ptrdiff_t>(i * values_));
        actions_[i] = static_cast<std::int64_t>(a);
        rewards_[i] = static_cast<float>(r);
        done_[i] = done ? 1.0F : 0.0F;
        head_ = (head_ + 1) % capacity_;
        size_ = std::min(size_ + 1, capacity_);
    }
    [[nodiscard]] std::size_t size() const noexcept { return size_; }

    struct sample {
        torch::Tensor s, a, r, s2, done;
    };
    [[nodiscard]] sample draw(std::size_t n, std::mt19937_64& rng, const input_spec& input) const {
        std::vector<float> s(n * values_);
        std::vector<float> s2(n * values_);
        std::vector<std::int64_t> a(n);
        std::vector<float> r(n);
        std::vector<float> d(n);
        std::uniform_int_distribution<std::size_t> pick(0, size_ - 1);
        for (std::size_t k = 0; k < n; ++k) {
            const std::size_t i = pick(rng);
            std::copy_n(states_.begin() + static_cast<std::ptrdiff_t>(i * values_), values_,
                        s.begin() + static_cast<std::ptrdiff_t>(k * values_));
            std::copy_n(next_.begin() + static_cast<std::ptrdiff_t>(i * values_), values_,
                        s2.begin() + static_cast<std::ptrdiff_t>(k * values_));
            a[k] = actions_[i];
            r[k] = rewards_[i];
            d[k] = done_[i];
        }
        const auto b = static_cast<std::int64_t>(n);
        return {torch::from_blob(s.data(), input.shape(b), torch::kFloat32).clone(),
                torch::from_blob(a.data(), {b}, torch::kInt64).clone(),
                torch::from_blob(r.data(), {b}, torch::kFloat32).clone(),
                torch::from_blob(s2.data(), input.shape(b), torch::kFloat32).clone(),
                torch::from_blob(d.data(), {b}, torch::kFloat32).clone()};
    }

private:
    std::size_t capacity_;
    std::size_t values_;
    std::vector<float> states_;
    std::vector<float> next_;
    std::vector<std::int64_t> actions_;
    std::vector<float> rewards_;
    std::vector<float> done_;
    std::size_t head_ = 0;
    std::size_t size_ = 0;
};

/// The keys every training file shares.
struct common_settings {
    std::filesystem::path base;  ///< the training file's folder: relative paths start here
    input_spec input;
    json network;
    std::uint64_t seed = 1;
};

std::filesystem::path resolve(const std::filesystem::path& base, const std::string& p) {
    const std::filesystem::path path(p);
    return path.is_absolute() ? path : base / path;
}

// ---- Double DQN --------------------------------------------------------------------------------------

struct dqn_settings {
    std::filesystem::path experiment;
    json experiment_doc;
    swarm::reward_weights reward;
    double episode_s = 30;
    double jitter_m = 0;
    unsigned episodes = 100;
    double max_minutes = 0;  // 0: no limit
    double gamma = 0.95;
    double learning_rate = 1e-3;
    std::size_t batch_size = 64;
    std::size_t replay = 50000;
    std::size_t warmup = 1000;
    unsigned train_every = 1;
    unsigned target_update = 500;
    double epsilon_start = 1.0;
    double epsilon_end = 0.05;
    double epsilon_steps = 20000;
    double huber_delta = 1.0;
    double grad_clip = 10;
    unsigned eval_every = 10;
    unsigned checkpoint_every = 50;
    std::optional<std::filesystem::path> init;
};

dqn_settings read_dqn(config_reader& top, const common_settings& common) {
    dqn_settings s;
    s.experiment = resolve(common.base, top.required<std::string>("experiment"));
    s.experiment_doc = read_json_file(s.experiment);
    config_reader reward = top.object("reward");
    s.reward = swarm::read_reward_weights(reward);
    config_reader episode = top.object("episode");
    s.episode_s = episode.positive("duration", s.episode_s);
    s.jitter_m = episode.optional<double>("jitter", 0);
    episode.check(s.jitter_m >= 0 && s.jitter_m < 10, "jitter", "must be between 0 and 10 metres");
    config_reader d = top.object("dqn");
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
    s.target_update = d.optional<unsigned>("target_update", s.target_update);
    d.check(s.train_every >= 1, "train_every", "must be at least 1");
    d.check(s.target_update >= 1, "target_update", "must be at least 1");
    config_reader e = d.object("epsilon");
    s.epsilon_start = e.optional<double>("start", s.epsilon_start);
    s.epsilon_end = e.optional<double>("end", s.epsilon_end);
    s.epsilon_steps = e.positive("steps", s.epsilon_steps);
    e.check(s.epsilon_start >= 0 && s.epsilon_start <= 1, "start", "must be between 0 and 1");
    e.check(s.epsilon_end >= 0 && s.epsilon_end <= 1, "end", "must be between 0 and 1");
    s.huber_delta = d.positive("huber_delta", s.huber_delta);
    s.grad_clip = d.positive("grad_clip", s.grad_clip);
    s.eval_every = d.optional<unsigned>("eval_every", s.eval_every);
    s.checkpoint_every = d.optional<unsigned>("checkpoint_every", s.checkpoint_every);
    if (auto init = d.maybe<std::string>("init")) {
        s.init = resolve(common.base, *init);
    }
    return s;
}

/// One Double DQN step on a sampled batch: the online network picks the next action, the target network
/// values it; Huber loss, gradients clipped by norm, one optimiser step. Returns the loss.
double ddqn_update(q_model::impl& online, q_model::impl& target, torch::optim::Optimizer& optimiser,
                   const replay_buffer::sample& b, const dqn_settings& s) {
    const auto q = online.forward(b.s).gather(1, b.a.unsqueeze(1)).squeeze(1);
    torch::Tensor y;
    {
        const torch::NoGradGuard no_grad;
        const auto next = online.forward(b.s2).argmax(1, true);
        const auto q_next = target.forward(b.s2).gather(1, next).squeeze(1);
        y = b.r + s.gamma * (1 - b.done) * q_next;
    }
    const auto loss =
        torch::nn::functional::huber_loss(q, y, torch::nn::functional::HuberLossFuncOptions().delta(s.huber_delta));
    optimiser.zero_grad();
    loss.backward();
    torch::nn::utils::clip_grad_norm_(optimiser.param_groups().front().params(), s.grad_clip);
    optimiser.step();
    return loss.item<double>();
}

/// One episode of a lock-step run flown by `model`; with `learn`, every transition goes to `learn`.
struct episode_result {
    std::size_t steps = 0;
    double reward_sum = 0;  // over drones and steps
    std::size_t drone_steps = 0;
    bool left_arena = false;
};

class dqn_trainer {
public:
    dqn_trainer(const dqn_settings& s, const common_settings& c, const train_options& o, registry& reg)
        : s_(s),
          c_(c),
          o_(o),
          reg_(reg),
          online_(std::make_shared<q_model>(s.init ? q_model::load(*s.init, c.input)
                                                   : q_model::create(c.network, c.input, c.seed))),
          target_(online_->clone()),
          replay_(s.replay, c.input.values()),
          rng_(c.seed ^ 0x9e3779b97f4a7c15ULL) {
        auto params = online_->internals().parameters();
        optimiser_ = std::make_unique<torch::optim::Adam>(params, torch::optim::AdamOptions(s.learning_rate));
        model_file_ = o.out / "initial.pt";
        online_->save(model_file_);  // the file the drones' DQNController names; the batch is ours
    }

    json run() {
        const auto start = clock_type::now();
        csv_log log(o_.out / "train.csv",
                    "episode,steps,mean_reward,loss,epsilon,updates,updates_per_s,elapsed_s,eval_reward");
        std::vector<double> xs, rewards, losses, evals, eval_x;
        double best = -std::numeric_limits<double>::infinity();
        unsigned done = 0;
        std::string stopped = "episodes done";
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
                                std::isnan(loss) ? std::string() : fmt::format("{:.6f}", loss), epsilon(), updates_,
                                ups, elapsed,
                                std::isnan(eval_reward) ? std::string() : fmt::format("{:.6f}", eval_reward)));
            xs.push_back(ep);
            rewards.push_back(mean);
            losses.push_back(loss);
            done = ep;
            if (o_.progress) {
                const double left = elapsed / ep * (s_.episodes - ep);
                fmt::print(stderr,
                           "maf train: episode {}/{}  reward {:+.4f}{}  loss {:.5f}  epsilon {:.3f}  {:.0f} updates/s  "
                           "elapsed {}  left {}\n",
                           ep, s_.episodes, mean,
                           std::isnan(eval_reward) ? std::string() : fmt::format(" (greedy {:+.4f})", eval_reward),
                           std::isnan(loss) ? 0.0 : loss, epsilon(), ups, hms(elapsed),
                           hms(s_.max_minutes > 0 ? std::min(left, s_.max_minutes * 60 - elapsed) : left));
            }
            if (s_.max_minutes > 0 && elapsed >= s_.max_minutes * 60) {
                stopped = fmt::format("time limit of {} minutes", s_.max_minutes);
                break;
            }
        }
        online_->save(o_.out / "model.pt");
        if (!std::filesystem::exists(o_.out / "best.pt")) {
            online_->save(o_.out / "best.pt");
        }
        std::filesystem::remove(model_file_);
        std::filesystem::remove_all(o_.out / "episode");
        record::write_line_charts(o_.out / "learning_curve.png", "maf train: Double DQN", "episode",
                                  {{"mean reward per drone-step (exploring)", xs, rewards},
                                   {"greedy evaluation: mean reward per drone-step", eval_x, evals},
                                   {"Huber loss", xs, losses}});
        return {{"method", "dqn"},
                {"episodes", done},
                {"stopped", stopped},
                {"steps", steps_},
                {"updates", updates_},
                {"best_eval_reward", std::isfinite(best) ? json(best) : json()},
                {"wall_s", seconds_since(start)},
                {"model", (o_.out / "model.pt").string()},
                {"best_model", (o_.out / "best.pt").string()},
                {"parameters", online_->parameter_count()}};
    }

private:
    [[nodiscard]] double epsilon() const {
        const double f = std::min(1.0, static_cast<double>(steps_) / s_.epsilon_steps);
        return s_.epsilon_start + f * (s_.epsilon_end - s_.epsilon_start);
    }

    episode_result episode(unsigned number, bool learn) {
        session_settings ss;
        ss.model = model_file_;
        ss.input = c_.input;
        ss.duration_s = s_.episode_s;
        ss.seed = c_.seed * 100'003 + number;
        ss.threads = o_.threads;
        ss.jitter_m = s_.jitter_m;
        const json doc = prepare_experiment(s_.experiment_doc, ss);
        const experiment ex = load_experiment(doc, s_.experiment, {}, reg_);
        static_cast<void>(agents_period(ex, "DQNController", "every drone that learns"));
        auto batch = std::make_shared<q_batch>(online_);
        lockstep_run run(ex, reg_, {o_.out / "episode", nullptr, &shared_, [&](run_services& services) {
                                        static_cast<void>(services.get<q_batch>(
                                            dqn_controller::batch_key(model_file_, c_.input), [&] { return batch; }));
                                    }});
        batch->set_epsilon(learn ? epsilon() : 0.0);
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
                batch->set_epsilon(epsilon());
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

    /// Every DQN drone must step at every tick, or its transitions would span several.
    void update() {
        loss_sum_ += ddqn_update(online_->internals(), target_.internals(), *optimiser_,
                                 replay_.draw(s_.batch_size, rng_, c_.input), s_);
        ++loss_count_;
        ++updates_;
        if (updates_ % s_.target_update == 0) {
            sync_target();
        }
    }

    void sync_target() {
        const torch::NoGradGuard no_grad;
        auto from = online_->internals().parameters();
        auto to = target_.internals().parameters();
        for (std::size_t i = 0; i < from.size(); ++i) {
            to[i].copy_(from[i]);
        }
    }

    const dqn_settings& s_;
    const common_settings& c_;
    const train_options& o_;
    registry& reg_;
    std::shared_ptr<q_model> online_;
    q_model target_;
    replay_buffer replay_;
    std::mt19937_64 rng_;
    std::unique_ptr<torch::optim::Adam> optimiser_;
    std::filesystem::path model_file_;
    shared_values shared_;  // the perception's tables, made once for every episode
    std::uint64_t steps_ = 0;
    std::uint64_t updates_ = 0;
    double loss_sum_ = 0;
    std::size_t loss_count_ = 0;
};

// ---- Behaviour cloning -------------------------------------------------------------------------------

/// One agent's recorded fields: frames and the action its drone took after each.
struct recorded_sequence {
    std::vector<float> frames;     // n x size x size
    std::vector<int> next_action;  // per frame; -1: none (the last frame, an unknown name)
    int size = 0;
};

std::vector<recorded_sequence> read_sequences(const std::vector<std::filesystem::path>& runs) {
    std::vector<recorded_sequence> out;
    for (const auto& dir : runs) {
        const auto rec = record::read_recording(dir);
        if (rec.fields.empty()) {
            throw config_error("imitation.runs",
                               fmt::format("{} has no recorded fields: record them with FieldStateLogger "
                                           "(and the drones' publish_field true)",
                                           dir.string()));
        }
        for (const auto& [id, f] : rec.fields) {
            recorded_sequence seq;
            for (std::size_t k = 0; k < f.times.size(); ++k) {
                int n = 0;
                std::vector<float> frame;
                try {
                    frame = record::read_npy_frame(f.npy, k, n);
                } catch (const std::out_of_range&) {
                    break;  // a stopped run: the index has a row more than the frames
                }
                seq.size = n;
                seq.frames.insert(seq.frames.end(), frame.begin(), frame.end());
                seq.next_action.push_back(-1);
                if (k > 0) {
                    // The action in row k was chosen from the field of row k - 1.
                    const auto a = swarm::parse_action(f.actions[k]);
                    seq.next_action[k - 1] = a ? static_cast<int>(*a) : -1;
                }
            }
            out.push_back(std::move(seq));
        }
    }
    return out;
}

json train_imitation(config_reader& top, const common_settings& c, const train_options& o) {
    const auto start = clock_type::now();
    std::vector<std::filesystem::path> runs;
    config_reader im = top.object("imitation");
    for (const auto& r : im.required<std::vector<std::string>>("runs")) {
        runs.push_back(resolve(c.base, r));
    }
    im.check(!runs.empty(), "runs", "name at least one recorded run");
    std::vector<std::filesystem::path> holdout_runs;
    for (const auto& r : im.optional<std::vector<std::string>>("holdout_runs", {})) {
        holdout_runs.push_back(resolve(c.base, r));
    }
    const auto epochs = im.optional<unsigned>("epochs", 20);
    const auto batch_size = im.optional<std::size_t>("batch_size", 128);
    const double learning_rate = im.positive("learning_rate", 1e-3);
    const double holdout = im.optional<double>("holdout", 0.2);
    im.check(epochs >= 1, "epochs", "must be at least 1");
    im.check(batch_size >= 1 && batch_size <= 65536, "batch_size", "must be 1 to 65536");
    im.check(holdout > 0 && holdout < 1, "holdout", "must be between 0 and 1");
    top.finish();

    // Held out: the fields of `holdout_runs` (other situations than the training runs'), else a random
    // `holdout` share of the training runs' fields.
    auto sequences = read_sequences(runs);
    const std::size_t training_sequences = sequences.size();
    for (auto& seq : read_sequences(holdout_runs)) {
        sequences.push_back(std::move(seq));
    }
    struct sample_ref {
        std::size_t seq;
        std::size_t frame;
    };
    std::vector<sample_ref> samples;
    for (std::size_t s = 0; s < sequences.size(); ++s) {
        if (sequences[s].size != c.input.size) {
            throw config_error("imitation.runs", fmt::format("recorded fields are {0}x{0}, the network takes {1}x{1}",
                                                             sequences[s].size, c.input.size));
        }
        for (std::size_t k = 0; k < sequences[s].next_action.size(); ++k) {
            if (sequences[s].next_action[k] >= 0) {
                samples.push_back({s, k});
            }
        }
    }
    if (samples.size() < 10) {
        throw config_error("imitation.runs",
                           fmt::format("{} labelled fields are too few to learn from", samples.size()));
    }
    std::mt19937_64 rng(c.seed);
    std::vector<sample_ref> test;
    std::vector<sample_ref> train;
    if (holdout_runs.empty()) {
        std::shuffle(samples.begin(), samples.end(), rng);
        const auto held =
            std::max<std::size_t>(1, static_cast<std::size_t>(holdout * static_cast<double>(samples.size())));
        test.assign(samples.begin(), samples.begin() + static_cast<std::ptrdiff_t>(held));
        train.assign(samples.begin() + static_cast<std::ptrdiff_t>(held), samples.end());
    } else {
        for (const auto& ref : samples) {
            (ref.seq < training_sequences ? train : test).push_back(ref);
        }
        if (test.empty()) {
            throw config_error("imitation.holdout_runs", "the held-out runs have no labelled fields");
        }
    }

    const std::size_t n = static_cast<std::size_t>(c.input.size) * c.input.size;
    const std::size_t values = c.input.values();
    const auto fill = [&](const std::vector<sample_ref>& refs, std::size_t from, std::size_t count,
                          std::vector<float>& x, std::vector<std::int64_t>& y) {
        x.resize(count * values);
        y.resize(count);
        for (std::size_t b = 0; b < count; ++b) {
            const auto& ref = refs[from + b];
            const auto& seq = sequences[ref.seq];
            float* dst = x.data() + b * values;
            if (c.input.what == input_spec::kind::pooled) {
                encode_pooled(std::span<const float>(seq.frames).subspan(ref.frame * n, n), c.input.size,
                              std::span<float>(dst, values));
            } else {
                for (int f = 0; f < c.input.frames; ++f) {  // oldest first; the first frame repeats before the start
                    const auto k = static_cast<std::size_t>(
                        std::max<std::int64_t>(0, static_cast<std::int64_t>(ref.frame) - (c.input.frames - 1 - f)));
                    std::copy_n(seq.frames.begin() + static_cast<std::ptrdiff_t>(k * n), n,
                                dst + static_cast<std::size_t>(f) * n);
                }
            }
            y[b] = seq.next_action[ref.frame];
        }
    };
    q_model model = q_model::create(c.network, c.input, c.seed);
    auto& net = model.internals();
    torch::optim::Adam adam(net.parameters(), torch::optim::AdamOptions(learning_rate));
    const auto agreement = [&](const std::vector<sample_ref>& refs) {
        std::size_t same = 0;
        std::vector<float> x;
        std::vector<std::int64_t> y;
        for (std::size_t from = 0; from < refs.size(); from += 256) {
            const std::size_t count = std::min<std::size_t>(256, refs.size() - from);
            fill(refs, from, count, x, y);
            const auto a = model.greedy(x, count);
            for (std::size_t b = 0; b < count; ++b) {
                same += static_cast<std::int64_t>(a[b]) == y[b] ? 1 : 0;
            }
        }
        return static_cast<double>(same) / static_cast<double>(refs.size());
    };
    csv_log log(o.out / "train.csv", "epoch,loss,train_agreement,holdout_agreement,elapsed_s");
    std::vector<double> xs, losses, train_agree, test_agree;
    std::vector<float> x;
    std::vector<std::int64_t> y;
    double best = -1;
    for (unsigned epoch = 1; epoch <= epochs; ++epoch) {
        std::shuffle(train.begin(), train.end(), rng);
        double loss_sum = 0;
        std::size_t batches = 0;
        for (std::size_t from = 0; from < train.size(); from += batch_size) {
            const std::size_t count = std::min(batch_size, train.size() - from);
            fill(train, from, count, x, y);
            const auto logits = net.forward(net.view(x, count));
            const auto target = torch::from_blob(y.data(), {static_cast<std::int64_t>(count)}, torch::kInt64);
            const auto loss = torch::nn::functional::cross_entropy(logits, target);
            adam.zero_grad();
            loss.backward();
            adam.step();
            loss_sum += loss.item<double>();
            ++batches;
        }
        const double tr = agreement(train);
        const double te = agreement(test);
        const double loss = loss_sum / static_cast<double>(std::max<std::size_t>(batches, 1));
        log.row(fmt::format("{},{:.6f},{:.4f},{:.4f},{:.2f}", epoch, loss, tr, te, seconds_since(start)));
        xs.push_back(epoch);
        losses.push_back(loss);
        train_agree.push_back(tr);
        test_agree.push_back(te);
        if (te > best) {
            best = te;
            model.save(o.out / "best.pt");
        }
        if (o.progress) {
            const double elapsed = seconds_since(start);
            fmt::print(
                stderr,
                "maf train: epoch {}/{}  loss {:.4f}  agreement {:.1f}% (held out {:.1f}%)  elapsed {}  left {}\n",
                epoch, epochs, loss, 100 * tr, 100 * te, hms(elapsed), hms(elapsed / epoch * (epochs - epoch)));
        }
    }
    model.save(o.out / "model.pt");
    record::write_line_charts(o.out / "learning_curve.png", "maf train: imitation", "epoch",
                              {{"cross-entropy loss", xs, losses},
                               {"agreement with the recorded actions (training fields)", xs, train_agree},
                               {"agreement with the recorded actions (held-out fields)", xs, test_agree}});
    return {{"method", "imitation"},
            {"samples", samples.size()},
            {"held_out", test.size()},
            {"epochs", epochs},
            {"train_agreement", train_agree.back()},
            {"holdout_agreement", test_agree.back()},
            {"best_holdout_agreement", best},
            {"wall_s", seconds_since(start)},
            {"model", (o.out / "model.pt").string()},
            {"best_model", (o.out / "best.pt").string()},
            {"parameters", model.parameter_count()}};
}

/// Median of `repeats` timings of `f`, in seconds.
template <class F>
double median_s(int repeats, F&& f) {
    std::vector<double> t;
    for (int r = 0; r < repeats; ++r) {
        const auto t0 = clock_type::now();
        f();
        t.push_back(seconds_since(t0));
    }
    std::nth_element(t.begin(), t.begin() + static_cast<std::ptrdiff_t>(t.size() / 2), t.end());
    return t[t.size() / 2];
}

}  // namespace

json bench_networks(unsigned threads) {
    torch::set_num_threads(static_cast<int>(std::max(1U, threads)));
    json out = json::array();
    input_spec field;
    field.what = input_spec::kind::field;
    for (const auto& input : {input_spec{}, field}) {
        q_model online = q_model::create(json::object(), input, 1);
        q_model target = online.clone();
        torch::optim::Adam adam(online.internals().parameters(), torch::optim::AdamOptions(1e-3));
        dqn_settings s;
        replay_buffer replay(1024, input.values());
        std::mt19937_64 rng(1);
        std::normal_distribution<float> noise(0, 0.3F);
        std::vector<float> x(input.values());
        for (int i = 0; i < 1024; ++i) {
            for (auto& v : x) {
                v = noise(rng);
            }
            replay.add(x, static_cast<swarm::action>(i % 9), noise(rng), x, i % 50 == 0);
        }
        const int updates = input.what == input_spec::kind::pooled ? 200 : 10;
        const double update_s = median_s(5, [&] {
            for (int i = 0; i < updates; ++i) {
                static_cast<void>(ddqn_update(online.internals(), target.internals(), adam,
                                              replay.draw(s.batch_size, rng, input), s));
            }
        });
        json inference = json::object();
        for (const std::size_t batch : {1, 100, 1000}) {
            std::vector<float> inputs(batch * input.values());
            for (auto& v : inputs) {
                v = noise(rng);
            }
            const int calls =
                std::max<int>(1, static_cast<int>((input.what == input_spec::kind::pooled ? 20000 : 200) / batch));
            const double t = median_s(5, [&] {
                for (int i = 0; i < calls; ++i) {
                    static_cast<void>(online.greedy(inputs, batch));
                }
            });
            inference[std::to_string(batch)] = t / calls / static_cast<double>(batch) * 1e6;
        }
        out.push_back({{"input", input.describe()},
                       {"parameters", online.parameter_count()},
                       {"batch_size", s.batch_size},
                       {"updates_per_s", updates / update_s},
                       {"inference_us_per_agent_step", inference}});
    }
    return out;
}

void write_random_model(const std::filesystem::path& file, const input_spec& input, std::uint64_t seed) {
    q_model::create(json::object(), input, seed).save(file);
}

json train(const std::filesystem::path& training_file, const train_options& options, registry& reg) {
    const json doc = read_json_file(training_file);
    config_reader top(doc, "");
    common_settings c;
    c.base = std::filesystem::absolute(training_file).parent_path();
    const auto method = top.required<std::string>("method");
    top.check(method == "dqn" || method == "imitation", "method",
              fmt::format("expected \"dqn\" or \"imitation\", found \"{}\"", method));
    c.input = read_input_spec(top);
    c.seed = top.optional<std::uint64_t>("seed", 1);
    if (const json* net = top.raw("network")) {
        top.check(net->is_object(), "network", "expected an object such as {\"type\": \"mlp\", \"hidden\": [64, 64]}");
        c.network = *net;
    } else {
        c.network = json::object();
    }
    train_options o = options;
    if (o.out.empty()) {
        o.out = training_file.parent_path() / (training_file.stem().string() + "-out");
    }
    std::filesystem::create_directories(o.out);
    torch::set_num_threads(static_cast<int>(std::max(1U, o.threads)));
    json summary;
    if (method == "imitation") {
        summary = train_imitation(top, c, o);
    } else {
        const auto s = read_dqn(top, c);
        top.finish();
        dqn_trainer trainer(s, c, o, reg);
        summary = trainer.run();
    }
    summary["training_file"] = std::filesystem::absolute(training_file).string();
    summary["input"] = c.input.describe();
    summary["seed"] = c.seed;
    summary["threads"] = o.threads;
    write_record(o.out / "summary.json", summary.dump(2) + '\n');
    return summary;
}

json evaluate(const std::filesystem::path& model, const std::filesystem::path& experiment_file,
              const eval_options& options, registry& reg) {
    const json reward = options.reward.is_null() ? json::object() : options.reward;  // the readers keep a reference
    config_reader rr(reward, "reward");
    const auto weights = swarm::read_reward_weights(rr);
    rr.finish();
    const json doc = read_json_file(experiment_file);
    const json input_config{{"input", options.input}, {"frames", options.frames}};
    config_reader in(input_config, "");
    const auto input = read_input_spec(in);
    json sides = json::object();
    for (const bool with_model : {false, true}) {
        session_settings ss;
        if (with_model) {
            ss.model = std::filesystem::absolute(model);
        }
        ss.input = input;
        ss.epsilon = options.epsilon;
        ss.duration_s = options.duration_s;
        ss.seed = 1;
        ss.threads = options.threads;
        ss.records = true;
        json prepared = prepare_experiment(doc, ss);
        if (!prepared.contains("log_handlers") || prepared["log_handlers"].empty()) {
            prepared["log_handlers"] = json::array({{{"class_name", "PositionLogger"}}});
        }
        const std::string name = with_model ? "dqn" : "as_written";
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
