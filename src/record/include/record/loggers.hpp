#pragma once
// Log handlers of the swarm experiments: positions and one agent's fields, for pandas and numpy.

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "maf/component.hpp"
#include "maf/record_file.hpp"
#include "maf/registry.hpp"
#include "record/npy.hpp"

namespace maf::record {

/// positions.csv (time_s,agent_id,x,y,z,action; a row per agent per step),
/// points_of_interest.csv (time_s,index,x,y; with z in a 3D world), and, in a run with drones that steer or limit
/// their acceleration, velocities.csv (time_s,agent_id,vx,vy,vz: a row per such drone per step, the velocity it flew).
class position_logger final : public log_handler {
public:
    static constexpr double default_delay_ms = 100;
    explicit position_logger(component_args& args);
    [[nodiscard]] static maf::config_keys config_keys();
    void init(context& ctx) override;
    void step(context& ctx, const tick& t) override;
    void shutdown(context& ctx) override;

private:
    std::optional<record_file> positions_;
    std::optional<record_file> points_;      // opened at the first world seen, whose kind (2D or 3D) it takes
    std::optional<record_file> velocities_;  // opened at the first velocity published
    std::filesystem::path points_file_;
    bool spatial_ = false;
};

/// fields/<agent_id>.npy (frames x size x size, float32) and fields/<agent_id>.csv (frame,time_s,action)
/// of one agent that publishes its field.
class field_state_logger final : public log_handler {
public:
    static constexpr double default_delay_ms = 100;
    explicit field_state_logger(component_args& args);
    [[nodiscard]] static maf::config_keys config_keys();
    void init(context& ctx) override;
    void step(context& ctx, const tick& t) override;
    void shutdown(context& ctx) override;

private:
    std::string agent_id_;
    std::unique_ptr<npy_writer> frames_;
    std::optional<record_file> index_;
};

void register_classes(registry& r);

}  // namespace maf::record
