#pragma once
// A recorded run read back: what PositionLogger and FieldStateLogger wrote, for `maf metrics`,
// `maf plot` and `maf view`.

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "maf/csv.hpp"
#include "maf/swarm/geometry.hpp"

namespace maf::record {

/// One agent at one logger step.
struct sample {
    std::size_t agent;  ///< index into recording::ids
    swarm::vec2 position;
    std::string action;
};

/// The samples of one logger step.
struct frame {
    double t;
    std::vector<sample> samples;
};

/// One agent's recorded fields: the frames of fields/<id>.npy with their times and actions.
struct field_record {
    std::filesystem::path npy;
    std::vector<double> times;
    std::vector<std::string> actions;
};

struct recording {
    std::filesystem::path dir;
    std::string experiment;
    std::vector<std::string> ids;                                     ///< sorted
    std::vector<frame> frames;                                        ///< in time order
    std::vector<std::pair<double, std::vector<swarm::vec2>>> points;  ///< points of interest, in time order
    std::optional<swarm::limits> limits;                              ///< the environment's space_limit
    std::map<std::string, field_record> fields;
};

using maf::file_stem;  // maf/csv.hpp: the loader checks that no two agents share one

/// Reads `dir` (positions.csv is required; points_of_interest.csv, config.json and fields/ are read when
/// there). Throws std::runtime_error naming the file and what is wrong with it.
[[nodiscard]] recording read_recording(const std::filesystem::path& dir);

/// Why the records of `dir` may end early, from its summary.json: the run failed, or it has not finished (it
/// runs, or was killed), or there is no summary; nullopt for a run that finished as planned.
[[nodiscard]] std::optional<std::string> unfinished_run(const std::filesystem::path& dir);

/// Frame `k` of a float32 .npy of shape (frames, n, n), as written by FieldStateLogger.
[[nodiscard]] std::vector<float> read_npy_frame(const std::filesystem::path& file, std::size_t k, int& n);

}  // namespace maf::record
