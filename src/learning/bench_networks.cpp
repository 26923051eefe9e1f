// `maf bench dqn`, the networks' part: updates and batched inference of the default Q-networks and TD3's actor.

#include <algorithm>
#include <random>

#include "learning/train.hpp"
#include "maf/timing.hpp"
#include "training.hpp"

namespace maf::learning {

namespace {

/// Microseconds per agent-step of `model`'s batched inference (greedy actions, or an actor's outputs) over 1, 100
/// and 1,000 drones.
json inference(const q_model& model, const input_spec& input, std::mt19937_64& rng) {
    std::normal_distribution<float> noise(0, 0.3F);
    json out = json::object();
    for (const std::size_t batch : {1, 100, 1000}) {
        std::vector<float> inputs(batch * input.values());
        for (auto& v : inputs) {
            v = noise(rng);
        }
        const int calls =
            std::max<int>(1, static_cast<int>((input.what == input_spec::kind::pooled ? 20000 : 200) / batch));
        const double t = median_seconds(5, [&] {
            for (int i = 0; i < calls; ++i) {
                if (model.head() == model_head::q_values) {
                    static_cast<void>(model.greedy(inputs, batch));
                } else {
                    static_cast<void>(model.q_values(inputs, batch));
                }
            }
        });
        out[std::to_string(batch)] = t / calls / static_cast<double>(batch) * 1e6;
    }
    return out;
}

}  // namespace

json bench_networks(unsigned threads) {
    torch::set_num_threads(static_cast<int>(std::max(1U, threads)));
    json out = json::array();
    input_spec field;
    field.what = input_spec::kind::field;
    input_spec spatial;  // the 27 pooled values of 3D drones
    spatial.dimensions = 3;
    for (const auto& input : {input_spec{}, spatial, field}) {
        q_model online = q_model::create(json::object(), input, 1);
        q_model target = online.clone();
        torch::optim::Adam adam(online.internals().parameters(), torch::optim::AdamOptions(1e-3));
        online_settings s;
        replay_buffer replay(1024, input.values());
        std::mt19937_64 rng(1);
        std::normal_distribution<float> noise(0, 0.3F);
        std::vector<float> x(input.values());
        for (int i = 0; i < 1024; ++i) {
            for (auto& v : x) {
                v = noise(rng);
            }
            replay.add(x, static_cast<std::size_t>(i % 9), noise(rng), x, i % 50 == 0);
        }
        const int updates = input.what == input_spec::kind::pooled ? 200 : 10;
        const double update_s = median_seconds(5, [&] {
            for (int i = 0; i < updates; ++i) {
                static_cast<void>(ddqn_update(online.internals(), target.internals(), adam,
                                              replay.draw(s.batch_size, rng, input), s));
            }
        });
        out.push_back({{"method", "dqn"},
                       {"input", input.describe()},
                       {"parameters", online.parameter_count()},
                       {"batch_size", s.batch_size},
                       {"updates_per_s", updates / update_s},
                       {"inference_us_per_agent_step", inference(online, input, rng)}});
    }
    // TD3 on the pooled input: an actor and two critics per update; inference is the actor's.
    for (const auto& input : {input_spec{}, spatial}) {
        online_settings s;
        common_settings c;
        c.input = input;
        c.network = json::object();
        auto td3 = make_td3_learner(s, c);
        const auto d = static_cast<std::size_t>(input.dimensions);
        replay_buffer replay(1024, input.values(), d);
        std::mt19937_64 rng(1);
        std::normal_distribution<float> noise(0, 0.3F);
        std::vector<float> x(input.values());
        std::vector<float> a(d);
        for (int i = 0; i < 1024; ++i) {
            for (auto& v : x) {
                v = noise(rng);
            }
            for (auto& v : a) {
                v = std::clamp(noise(rng), -1.0F, 1.0F);
            }
            replay.add(x, a, noise(rng), x, i % 50 == 0);
        }
        constexpr int updates = 200;
        const double update_s = median_seconds(5, [&] {
            for (int i = 0; i < updates; ++i) {
                static_cast<void>(td3->update(replay.draw(s.batch_size, rng, input)));
            }
        });
        out.push_back({{"method", "td3"},
                       {"input", input.describe()},
                       {"parameters", td3->policy()->parameter_count()},
                       {"batch_size", s.batch_size},
                       {"updates_per_s", updates / update_s},
                       {"inference_us_per_agent_step", inference(*td3->policy(), input, rng)}});
    }
    return out;
}

}  // namespace maf::learning
