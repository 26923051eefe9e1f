// `maf train` with `"method": "imitation"`: behaviour cloning of recorded runs (docs/learning.md). The settings,
// the split of the labelled fields into training and held-out ones, the batches, the epochs.

#include <cmath>
#include <random>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "maf/timing.hpp"
#include "record/plot.hpp"
#include "record/recording.hpp"
#include "training.hpp"

namespace maf::learning {

namespace {

using clock_type = std::chrono::steady_clock;

/// The `imitation` section of a training file.
struct imitation_settings {
    std::vector<std::filesystem::path> runs;
    std::vector<std::filesystem::path> holdout_runs;  ///< empty: a random `holdout` share of `runs` is held out
    unsigned epochs = 20;
    std::size_t batch_size = 128;
    double learning_rate = 1e-3;
    double holdout = 0.2;
};

imitation_settings read_imitation(config_reader& top, const common_settings& c) {
    imitation_settings s;
    config_reader im = top.object("imitation");
    for (const auto& r : im.required<std::vector<std::string>>("runs")) {
        s.runs.push_back(resolve(c.base, r));
    }
    im.check(!s.runs.empty(), "runs", "name at least one recorded run");
    for (const auto& r : im.optional<std::vector<std::string>>("holdout_runs", {})) {
        s.holdout_runs.push_back(resolve(c.base, r));
    }
    s.epochs = im.optional<unsigned>("epochs", s.epochs);
    s.batch_size = im.optional<std::size_t>("batch_size", s.batch_size);
    s.learning_rate = im.positive("learning_rate", s.learning_rate);
    s.holdout = im.optional<double>("holdout", s.holdout);
    im.check(s.epochs >= 1, "epochs", "must be at least 1");
    im.check(s.batch_size >= 1 && s.batch_size <= 65536, "batch_size", "must be 1 to 65536");
    im.check(s.holdout > 0 && s.holdout < 1, "holdout", "must be between 0 and 1");
    top.finish();
    return s;
}

/// One agent's recorded fields: frames and the action its drone took after each.
struct recorded_sequence {
    std::vector<float> frames;     // n x size^dimensions
    std::vector<int> next_action;  // per frame, an index into the drone's table; -1: none (the last frame)
    int size = 0;
    int dimensions = 2;
    std::filesystem::path file;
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
            const auto index = std::filesystem::path(f.npy).replace_extension(".csv");
            if (const auto frames = record::npy_frame_count(f.npy); frames > f.times.size()) {
                throw config_error("imitation.runs",
                                   fmt::format("{} holds {} fields and its index {} {} rows: the fields past the "
                                               "index have no action, and the two may not belong together",
                                               f.npy.string(), frames, index.string(), f.times.size()));
            }
            recorded_sequence seq;
            seq.file = f.npy;
            for (std::size_t k = 0; k < f.times.size(); ++k) {
                std::vector<float> frame;
                try {
                    frame = record::read_npy_volume(f.npy, k, seq.size, seq.dimensions);
                } catch (const std::out_of_range&) {
                    break;  // a stopped run: the index has a row more than the frames
                }
                seq.frames.insert(seq.frames.end(), frame.begin(), frame.end());
                seq.next_action.push_back(-1);
                if (k > 0) {
                    // The action in row k was chosen from the field of row k - 1.
                    const auto& table = swarm::table_for(seq.dimensions);
                    const auto a = table.find(f.actions[k]);
                    if (!a) {
                        throw config_error(
                            "imitation.runs",
                            fmt::format("{} line {}: unknown action \"{}\" of a {}D drone (expected one of {})",
                                        index.string(), k + 2, record::printable(f.actions[k]), seq.dimensions,
                                        fmt::join(table.names(), ", ")));
                    }
                    seq.next_action[k - 1] = static_cast<int>(*a);
                }
            }
            out.push_back(std::move(seq));
        }
    }
    return out;
}

/// A labelled field: a frame of a sequence whose next action is known.
struct sample_ref {
    std::size_t seq;
    std::size_t frame;
};

/// The recorded fields, split into those trained on and those held out.
struct labelled_fields {
    std::vector<recorded_sequence> sequences;
    std::vector<sample_ref> train;
    std::vector<sample_ref> test;
    [[nodiscard]] std::size_t samples() const noexcept { return train.size() + test.size(); }
};

/// Held out: the fields of `holdout_runs` (other situations than the training runs'), else a random `holdout`
/// share of the training runs' fields. The recorded fields decide the network's dimensions: all 2D or all 3D.
labelled_fields split(const imitation_settings& s, common_settings& c, std::mt19937_64& rng) {
    labelled_fields out;
    out.sequences = read_sequences(s.runs);
    const std::size_t training_sequences = out.sequences.size();
    for (auto& seq : read_sequences(s.holdout_runs)) {
        out.sequences.push_back(std::move(seq));
    }
    settle_dimensions(c, out.sequences.front().dimensions,
                      fmt::format("the recorded fields of {}", out.sequences.front().file.string()));
    std::vector<sample_ref> samples;
    for (std::size_t q = 0; q < out.sequences.size(); ++q) {
        const auto& seq = out.sequences[q];
        if (seq.dimensions != c.input.dimensions) {
            throw config_error(
                "imitation.runs",
                fmt::format("{} holds {}D fields and {} {}D ones: one network learns one kind", seq.file.string(),
                            seq.dimensions, out.sequences.front().file.string(), c.input.dimensions));
        }
        if (seq.size != c.input.size) {
            throw config_error("imitation.runs", fmt::format("recorded fields are {0} a side, the network takes {1}",
                                                             seq.size, c.input.size));
        }
        for (std::size_t k = 0; k < seq.next_action.size(); ++k) {
            if (seq.next_action[k] >= 0) {
                samples.push_back({q, k});
            }
        }
    }
    if (samples.size() < 10) {
        throw config_error("imitation.runs",
                           fmt::format("{} labelled fields are too few to learn from", samples.size()));
    }
    if (s.holdout_runs.empty()) {
        std::shuffle(samples.begin(), samples.end(), rng);
        const auto held =
            std::max<std::size_t>(1, static_cast<std::size_t>(s.holdout * static_cast<double>(samples.size())));
        out.test.assign(samples.begin(), samples.begin() + static_cast<std::ptrdiff_t>(held));
        out.train.assign(samples.begin() + static_cast<std::ptrdiff_t>(held), samples.end());
    } else {
        for (const auto& ref : samples) {
            (ref.seq < training_sequences ? out.train : out.test).push_back(ref);
        }
        if (out.test.empty()) {
            throw config_error("imitation.holdout_runs", "the held-out runs have no labelled fields");
        }
    }
    return out;
}

/// The network's inputs `x` and the recorded actions `y` of `count` fields of `refs` from `from` on.
void fill_batch(const labelled_fields& data, const input_spec& input, const std::vector<sample_ref>& refs,
                std::size_t from, std::size_t count, std::vector<float>& x, std::vector<std::int64_t>& y) {
    const std::size_t values = input.values();
    const auto n = static_cast<std::size_t>(std::pow(input.size, input.dimensions));  // a field's cells
    x.resize(count * values);
    y.resize(count);
    for (std::size_t b = 0; b < count; ++b) {
        const auto& ref = refs[from + b];
        const auto& seq = data.sequences[ref.seq];
        float* dst = x.data() + b * values;
        if (input.what == input_spec::kind::pooled) {
            encode_pooled(std::span<const float>(seq.frames).subspan(ref.frame * n, n), input,
                          std::span<float>(dst, values));
        } else {
            for (int f = 0; f < input.frames; ++f) {  // oldest first; the first frame repeats before the start
                const auto k = static_cast<std::size_t>(
                    std::max<std::int64_t>(0, static_cast<std::int64_t>(ref.frame) - (input.frames - 1 - f)));
                std::copy_n(seq.frames.begin() + static_cast<std::ptrdiff_t>(k * n), n,
                            dst + static_cast<std::size_t>(f) * n);
            }
        }
        y[b] = seq.next_action[ref.frame];
    }
}

/// The share of `refs` whose recorded action is the model's greedy one.
double agreement(q_model& model, const labelled_fields& data, const input_spec& input,
                 const std::vector<sample_ref>& refs) {
    std::size_t same = 0;
    std::vector<float> x;
    std::vector<std::int64_t> y;
    for (std::size_t from = 0; from < refs.size(); from += 256) {
        const std::size_t count = std::min<std::size_t>(256, refs.size() - from);
        fill_batch(data, input, refs, from, count, x, y);
        const auto a = model.greedy(x, count);
        for (std::size_t b = 0; b < count; ++b) {
            same += static_cast<std::int64_t>(a[b]) == y[b] ? 1 : 0;
        }
    }
    return static_cast<double>(same) / static_cast<double>(refs.size());
}

/// One epoch over the training fields, shuffled, in batches; the mean cross-entropy loss.
double epoch(q_model& model, torch::optim::Optimizer& optimiser, labelled_fields& data, const input_spec& input,
             std::size_t batch_size, std::mt19937_64& rng) {
    auto& net = model.internals();
    std::shuffle(data.train.begin(), data.train.end(), rng);
    std::vector<float> x;
    std::vector<std::int64_t> y;
    double loss_sum = 0;
    std::size_t batches = 0;
    for (std::size_t from = 0; from < data.train.size(); from += batch_size) {
        const std::size_t count = std::min(batch_size, data.train.size() - from);
        fill_batch(data, input, data.train, from, count, x, y);
        const auto logits = net.forward(net.view(x, count));
        const auto target = torch::from_blob(y.data(), {static_cast<std::int64_t>(count)}, torch::kInt64);
        const auto loss = torch::nn::functional::cross_entropy(logits, target);
        loss_sum += finite_loss(loss, fmt::format("a batch of fields {} to {}", from, from + count));
        optimiser.zero_grad();
        loss.backward();
        optimiser.step();
        ++batches;
    }
    return loss_sum / static_cast<double>(std::max<std::size_t>(batches, 1));
}

}  // namespace

json train_imitation(config_reader& top, common_settings& c, const train_options& o) {
    const auto start = clock_type::now();
    const imitation_settings s = read_imitation(top, c);
    std::mt19937_64 rng(c.seed);
    labelled_fields data = split(s, c, rng);
    q_model model = q_model::create(c.network, c.input, c.seed);
    torch::optim::Adam adam(model.internals().parameters(), torch::optim::AdamOptions(s.learning_rate));
    csv_log log(o.out / "train.csv", "epoch,loss,train_agreement,holdout_agreement,elapsed_s");
    std::vector<double> xs, losses, train_agree, test_agree;
    double best = -1;
    std::string stopped = "epochs done";
    for (unsigned e = 1; e <= s.epochs; ++e) {
        const double loss = epoch(model, adam, data, c.input, s.batch_size, rng);
        const double tr = agreement(model, data, c.input, data.train);
        const double te = agreement(model, data, c.input, data.test);
        log.row(fmt::format("{},{:.6f},{:.4f},{:.4f},{:.2f}", e, loss, tr, te, seconds_since(start)));
        xs.push_back(e);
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
                "maf train: epoch {}/{}  loss {:.4f}  agreement {:.1f}% (held out {:.1f}%)  elapsed {}  left {}\n", e,
                s.epochs, loss, 100 * tr, 100 * te, hms(elapsed), hms(elapsed / e * (s.epochs - e)));
        }
        if (const auto by = stop_request(o); !by.empty() && e < s.epochs) {
            stopped = fmt::format("stopped by {} after epoch {}", by, e);
            break;
        }
    }
    model.save(o.out / "model.pt");
    record::write_line_charts(o.out / "learning_curve.png", "maf train: imitation", "epoch",
                              {{"cross-entropy loss", xs, losses},
                               {"agreement with the recorded actions (training fields)", xs, train_agree},
                               {"agreement with the recorded actions (held-out fields)", xs, test_agree}});
    return {{"method", "imitation"},
            {"samples", data.samples()},
            {"held_out", data.test.size()},
            {"epochs", xs.size()},
            {"stopped", stopped},
            {"finished", xs.size() == s.epochs},
            {"train_agreement", train_agree.back()},
            {"holdout_agreement", test_agree.back()},
            {"best_holdout_agreement", best},
            {"wall_s", seconds_since(start)},
            {"model", (o.out / "model.pt").string()},
            {"best_model", (o.out / "best.pt").string()},
            {"parameters", model.parameter_count()}};
}

}  // namespace maf::learning
