#include "hello/hello_world.hpp"

#include <fmt/format.h>

#include "maf/csv.hpp"

namespace maf::hello_world {

void to_json(json& j, const state& s) {
    j = json{{"counter", s.counter}, {"message", s.message}};
}

void from_json(const json& j, state& s) {
    j.at("counter").get_to(s.counter);
    j.at("message").get_to(s.message);
}

controller::controller(config_reader& config) {
    static_cast<void>(config);
}

std::string controller::predict(const state& input) {
    static_cast<void>(input);
    return fmt::format("[HelloWorldController says hello {}]", ++counter_);
}

maf::config_keys agent::config_keys() {
    return {required_key<std::string>("agent_id", "the agent's id, unique in the run")};
}

agent::agent(component_args& args)
    : controller_(args.take_controller<controller_of<state, std::string>>("a controller of HelloWorldState, such as "
                                                                          "HelloWorldController")),
      agent_id_(args.config.required<std::string>("agent_id")) {
    args.config.check(!agent_id_.empty(), "agent_id", "must not be empty");
}

void agent::step(context& ctx, const tick& t) {
    static_cast<void>(t);
    const std::string said = controller_->predict(state_);
    ++state_.counter;
    state_.message = fmt::format("[{} | [HelloWorldAgent says hello {}]]", said, state_.counter);
    ctx.comm().publish(agents_channel, agent_id_, state_);
}

environment::environment(component_args& args) {
    static_cast<void>(args);
}

void environment::step(context& ctx, const tick& t) {
    static_cast<void>(t);
    ++state_.counter;
    std::string message;
    for (const auto& e : ctx.comm().read_all<state>(agents_channel)) {
        message += e.state->message + " | ";
    }
    state_.message = fmt::format("{}[HelloWorldEnvironment says hello {}]", message, state_.counter);
    ctx.comm().publish(environments_channel, ctx.id(), state_);
}

maf::config_keys logger::config_keys() {
    return {
        key_of<std::string>("experiment_dir", "", "accepted for the reference's files; the run directory is maf's")};
}

logger::logger(component_args& args) {
    // The reference's key; maf names the run directory after the experiment instead.
    static_cast<void>(args.config.optional<std::string>("experiment_dir", ""));
}

void logger::init(context& ctx) {
    const auto file = ctx.run_dir() / "hello_world.csv";
    out_.open(file, std::ios::app);
    if (!out_) {
        throw std::runtime_error(fmt::format("cannot write {}", file.string()));
    }
    if (out_.tellp() == 0) {
        out_ << "time_s,environment,message\n";
    }
}

void logger::step(context& ctx, const tick& t) {
    for (const auto& e : ctx.comm().read_all<state>(environments_channel)) {
        context::print(e.state->message);
        out_ << fmt::format("{:.3f},{},{}\n", t.seconds(), csv_field(e.id), csv_field(e.state->message));
    }
    out_.flush();  // a killed run keeps every line written so far
}

void logger::shutdown(context& ctx) {
    static_cast<void>(ctx);
    out_.close();
}

void register_classes(registry& r) {
    r.add<controller>("HelloWorldController", "the paper's Hello World controller: says hello with a counter");
    r.add<agent>("HelloWorldAgent", "the paper's Hello World agent: adds its hello to its controller's");
    r.add<environment>("HelloWorldEnvironment", "the paper's Hello World environment: gathers the agents' hellos");
    r.add<logger>("HelloWorldLogger", "prints the environment's messages and records them in hello_world.csv");
}

}  // namespace maf::hello_world
