#pragma once
// A recorded run read back: what PositionLogger and FieldStateLogger wrote, for `maf metrics`,
// `maf plot`, `maf view` and `maf compare`, streamed so that memory does not grow with the run.

#include <array>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "maf/csv.hpp"
#include "maf/swarm/geometry.hpp"

namespace maf::record {

/// One agent at one logger step.
struct sample {
    std::size_t agent;  ///< index into recording::ids
    swarm::vec2 position;
    std::string action;
    double z = 0;  ///< the height positions.csv holds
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

/// What a run's records hold, without the records: the frames and points of interest stay on disk and are
/// read one at a time (`for_each_frame`, `points_reader`), so a run of any size is read in the memory of
/// one frame.
struct recording {
    std::filesystem::path dir;
    std::string experiment;
    std::vector<std::string> ids;         ///< sorted
    std::size_t frame_count = 0;          ///< logger steps in positions.csv
    std::optional<swarm::limits> limits;  ///< the environment's space_limit
    /// A 3D world's floor and ceiling (its space_limit's z_min and z_max); none in a 2D world.
    std::optional<std::array<double, 2>> floor_and_ceiling;
    std::map<std::string, field_record> fields;
    /// Empty for a recording read from disk. Code that builds a recording (maf compare's overlay) puts its
    /// frames here, and for_each_frame then gives these.
    std::vector<frame> frames;
};

using maf::file_stem;  // maf/csv.hpp: the loader checks that no two agents share one

/// Reads `dir`'s index: the ids and frames of positions.csv (required, checked throughout: times and
/// coordinates must be finite numbers), config.json and fields/ when there. Throws std::runtime_error naming
/// the file, the line and what is wrong with it.
[[nodiscard]] recording read_recording(const std::filesystem::path& dir);

/// Calls `visit` with each frame of `r` in the order of positions.csv (rows of one time make one frame).
void for_each_frame(const recording& r, const std::function<void(const frame&)>& visit);

/// The points of interest of points_of_interest.csv, one time at a time; none when the file is missing.
class points_reader {
public:
    explicit points_reader(const recording& r);
    points_reader(const points_reader&) = delete;
    points_reader& operator=(const points_reader&) = delete;
    ~points_reader();
    /// The next time's points, or nullopt at the end.
    [[nodiscard]] std::optional<std::pair<double, std::vector<swarm::vec2>>> next();
    /// The heights of the points the last `next` gave, in a 3D world's file (points_header_3d); else empty.
    [[nodiscard]] std::span<const double> heights() const noexcept;

private:
    class impl;
    std::unique_ptr<impl> impl_;
};

/// The headers of points_of_interest.csv: a 2D world's, and a 3D world's (its points' heights too).
inline constexpr std::string_view points_header = "time_s,index,x,y";
inline constexpr std::string_view points_header_3d = "time_s,index,x,y,z";

/// A CSV record read a row at a time (RFC 4180 quoting), its header checked; errors name the file and line.
class csv_reader {
public:
    /// Opens `file`, whose first line must be `header`.
    csv_reader(const std::filesystem::path& file, std::string_view header)
        : csv_reader(file, std::span<const std::string_view>(&header, 1)) {}
    /// Opens `file`, whose first line must be one of `headers`.
    csv_reader(const std::filesystem::path& file, std::span<const std::string_view> headers);
    /// The next row's fields, views valid until the next call; false at the end. A last line with another
    /// number of fields than the header (a killed run's) ends the file; such a line inside it is an error.
    bool next(std::vector<std::string_view>& fields);
    /// The field as a finite number, else an error naming the line and the column.
    [[nodiscard]] double number(std::string_view text, std::string_view column) const;
    /// A coordinate in metres: a finite number within +-swarm::max_coordinate_m.
    [[nodiscard]] double coordinate(std::string_view text, std::string_view column) const;
    /// A time in seconds: a finite number from 0 to 1e9 (a run lasts at most 1e8 s).
    [[nodiscard]] double time(std::string_view text) const;
    [[noreturn]] void fail(std::string_view what) const;

private:
    void split(std::vector<std::string_view>& fields);
    std::filesystem::path file_;
    std::ifstream in_;
    std::string line_;
    std::vector<std::string> quoted_;
    std::size_t columns_ = 0;
    std::size_t number_ = 1;
};

/// `text` from a file as it can be shown in a message: at most 40 characters, control and non-ASCII bytes
/// as \xNN.
[[nodiscard]] std::string printable(std::string_view text);

/// Why the records of `dir` may end early, from its summary.json: the run failed, or it has not finished (it
/// runs, or was killed), or there is no summary; nullopt for a run that finished as planned.
[[nodiscard]] std::optional<std::string> unfinished_run(const std::filesystem::path& dir);

/// The frames of a float32 .npy of shape (frames, n, n) or (frames, n, n, n), as its header says (checked
/// against its size).
[[nodiscard]] std::size_t npy_frame_count(const std::filesystem::path& file);
/// Frame `k` of a float32 .npy of shape (frames, n, n) as written by FieldStateLogger; of a 3D drone's
/// (frames, n, n, n), the central plane z = n / 2 of frame `k`.
[[nodiscard]] std::vector<float> read_npy_frame(const std::filesystem::path& file, std::size_t k, int& n);
/// Frame `k` whole: n x n floats, or n^3 ([z][y][x]) of a 3D drone's; `dimensions` says which (2 or 3).
[[nodiscard]] std::vector<float> read_npy_volume(const std::filesystem::path& file, std::size_t k, int& n,
                                                 int& dimensions);

}  // namespace maf::record
