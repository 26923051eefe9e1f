// `maf train`: the training file's common keys, then the method's own (online.cpp, imitation.cpp).

#include "learning/train.hpp"

#include <fmt/format.h>

#include "maf/record_file.hpp"
#include "network.hpp"
#include "runtime/experiment.hpp"
#include "training.hpp"

namespace maf::learning {

void write_random_model(const std::filesystem::path& file, const input_spec& input, std::uint64_t seed,
                        model_head head) {
    q_model::create(json::object(), input, seed, head).save(file);
}

json train(const std::filesystem::path& training_file, const train_options& options, registry& reg) {
    const json doc = read_json_file(training_file);
    config_reader top(doc, "");
    common_settings c;
    c.base = std::filesystem::absolute(training_file).parent_path();
    const auto method = top.required<std::string>("method");
    top.check(method == "dqn" || method == "td3" || method == "imitation", "method",
              fmt::format("expected \"dqn\", \"td3\" or \"imitation\", found \"{}\"", method));
    c.dimensions_given = top.raw("dimensions") != nullptr;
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
    // Old and new models, checkpoints and train.csv rows would mix, as maf run refuses to mix runs.
    if (std::filesystem::is_directory(o.out) && !std::filesystem::is_empty(o.out)) {
        throw config_error("--out", fmt::format("{} already holds files (an earlier training?): choose another --out, "
                                                "or remove it",
                                                o.out.string()));
    }
    std::filesystem::create_directories(o.out);
    torch::set_num_threads(static_cast<int>(std::max(1U, o.threads)));
    json summary = method == "imitation"
                       ? train_imitation(top, c, o)
                       : train_online(top, c, o, reg, method == "td3" ? model_head::velocity : model_head::q_values);
    summary["training_file"] = std::filesystem::absolute(training_file).string();
    summary["input"] = c.input.describe();
    summary["seed"] = c.seed;
    summary["threads"] = o.threads;
    write_record(o.out / "summary.json", summary.dump(2) + '\n');
    return summary;
}

}  // namespace maf::learning
