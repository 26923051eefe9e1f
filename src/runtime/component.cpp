#include "maf/component.hpp"

#include <cstdio>
#include <mutex>

namespace maf {

context::context(communicator& comm, std::filesystem::path run_dir, std::shared_ptr<spdlog::logger> log,
                 std::uint64_t seed, std::string id, std::string name, stop_function stop)
    : comm_(&comm),
      run_dir_(std::move(run_dir)),
      log_(std::move(log)),
      seed_(seed),
      id_(std::move(id)),
      name_(std::move(name)),
      stop_(std::move(stop)) {}

void context::print(std::string_view line) {
    // One fwrite per line keeps lines whole; stdout is flushed so a piped or killed run shows every line.
    std::string buffer(line);
    buffer.push_back('\n');
    std::fwrite(buffer.data(), 1, buffer.size(), stdout);
    std::fflush(stdout);
}

component_args::component_args(config_reader& cfg, std::unique_ptr<controller> ctrl, std::string controller_path,
                               std::string controller_class, shared_values& values)
    : config(cfg),
      shared(values),
      controller_(std::move(ctrl)),
      controller_path_(std::move(controller_path)),
      controller_class_(std::move(controller_class)) {}

}  // namespace maf
