#pragma once
// A small hand-made run directory, written as PositionLogger and FieldStateLogger write theirs, for the
// tests of the recording reader and the metrics.

#include <filesystem>
#include <fstream>
#include <string>

#include "support.hpp"

namespace maf::test {

/// Two agents, A and B, over three logger steps of 0.1 s in the paper's arena, one point of interest at
/// (1, 0), and B outside the walls at the last step:
///   t    A          B
///   0.0  (0, 0)     (0.5, 0)
///   0.1  (0.3, 0.4) (0.5, 0)     A moved 0.5 m
///   0.2  (0.3, 0.4) (2.0, 0)     B moved 1.5 m, beyond x_max 1.5
inline void write_small_run(const std::filesystem::path& dir) {
    std::filesystem::create_directories(dir);
    std::ofstream(dir / "config.json") << R"({"run": {"name": "small"}, "environments": [{"class_name":
        "FieldModulationEnvironment", "params": {"config": {"space_limit": {"x_min": -2.5, "x_max": 1.5,
        "y_min": -1.0, "y_max": 2.0}}}}]})";
    std::ofstream(dir / "positions.csv") << "time_s,agent_id,x,y,z,action\n"
                                            "0.000,B,0.5,0,0.55,STOP\n"
                                            "0.000,A,0,0,0.55,STOP\n"
                                            "0.100,A,0.3,0.4,0.55,FRONT_LEFT\n"
                                            "0.100,B,0.5,0,0.55,STOP\n"
                                            "0.200,A,0.3,0.4,0.55,STOP\n"
                                            "0.200,B,2.0,0,0.55,FRONT\n";
    std::ofstream(dir / "points_of_interest.csv") << "time_s,index,x,y\n"
                                                     "0.000,0,1,0\n"
                                                     "0.100,0,1,0\n"
                                                     "0.200,0,1,0\n";
}

}  // namespace maf::test
