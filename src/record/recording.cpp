#include "record/recording.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <regex>
#include <set>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace maf::record {

namespace {

using nlohmann::json;

/// The fields of one CSV line (RFC 4180 quoting).
std::vector<std::string> split_csv(const std::string& line) {
    std::vector<std::string> out(1);
    bool quoted = false;
    for (std::size_t i = 0; i < line.size(); ++i) {
        const char c = line[i];
        if (quoted) {
            if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
                out.back() += '"';
                ++i;
            } else if (c == '"') {
                quoted = false;
            } else {
                out.back() += c;
            }
        } else if (c == '"') {
            quoted = true;
        } else if (c == ',') {
            out.emplace_back();
        } else {
            out.back() += c;
        }
    }
    return out;
}

/// Rows of a CSV file with the expected header, each with as many fields as the header.
std::vector<std::vector<std::string>> read_csv(const std::filesystem::path& file, const std::string& header) {
    std::ifstream in(file);
    if (!in) {
        throw std::runtime_error(fmt::format("cannot read {}: is this the directory of a run?", file.string()));
    }
    std::string line;
    std::getline(in, line);
    if (line != header) {
        throw std::runtime_error(fmt::format("{} starts with \"{}\", expected \"{}\"", file.string(), line, header));
    }
    const std::size_t columns = split_csv(header).size();
    std::vector<std::vector<std::string>> rows;
    for (std::size_t number = 2; std::getline(in, line); ++number) {
        if (line.empty()) {
            continue;
        }
        auto row = split_csv(line);
        if (row.size() != columns) {
            if (in.peek() == std::ifstream::traits_type::eof()) {
                break;  // the last line of a killed run may be cut short
            }
            throw std::runtime_error(
                fmt::format("{} line {}: {} fields, expected {}", file.string(), number, row.size(), columns));
        }
        rows.push_back(std::move(row));
    }
    return rows;
}

double number(const std::string& text, const std::filesystem::path& file) {
    try {
        return std::stod(text);
    } catch (const std::exception&) {
        throw std::runtime_error(fmt::format("{}: \"{}\" is not a number", file.string(), text));
    }
}

}  // namespace

recording read_recording(const std::filesystem::path& dir) {
    recording r;
    r.dir = dir;
    r.experiment = dir.filename().string();
    if (std::ifstream in(dir / "config.json"); in) {
        const json config = json::parse(in, nullptr, false);
        if (config.is_object()) {
            r.experiment = config.value("/run/name"_json_pointer, r.experiment);
            for (const auto& env : config.value("environments", json::array())) {
                const auto& c = env.value("params", json::object()).value("config", json::object());
                if (c.contains("space_limit") && c["space_limit"].is_object()) {
                    const auto& l = c["space_limit"];
                    r.limits = swarm::limits{l.value("x_min", -2.5), l.value("x_max", 1.5), l.value("y_min", -1.0),
                                             l.value("y_max", 2.0)};
                    break;
                }
            }
        }
    }

    const auto positions = dir / "positions.csv";
    const auto rows = read_csv(positions, "time_s,agent_id,x,y,z,action");
    std::set<std::string> ids;
    for (const auto& row : rows) {
        ids.insert(row[1]);
    }
    r.ids.assign(ids.begin(), ids.end());
    std::map<double, frame> by_time;
    for (const auto& row : rows) {
        const double t = number(row[0], positions);
        auto& f = by_time.try_emplace(t, frame{t, {}}).first->second;
        const auto agent =
            static_cast<std::size_t>(std::lower_bound(r.ids.begin(), r.ids.end(), row[1]) - r.ids.begin());
        f.samples.push_back({agent, {number(row[2], positions), number(row[3], positions)}, row[5]});
    }
    for (auto& [t, f] : by_time) {
        r.frames.push_back(std::move(f));
    }

    const auto poi = dir / "points_of_interest.csv";
    if (std::filesystem::exists(poi)) {
        std::map<double, std::vector<swarm::vec2>> points;
        for (const auto& row : read_csv(poi, "time_s,index,x,y")) {
            points[number(row[0], poi)].push_back({number(row[2], poi), number(row[3], poi)});
        }
        r.points.assign(points.begin(), points.end());
    }

    const auto fields = dir / "fields";
    if (std::filesystem::is_directory(fields)) {
        for (const auto& entry : std::filesystem::directory_iterator(fields)) {
            if (entry.path().extension() != ".csv") {
                continue;
            }
            field_record fr;
            fr.npy = std::filesystem::path(entry.path()).replace_extension(".npy");
            for (const auto& row : read_csv(entry.path(), "frame,time_s,action")) {
                fr.times.push_back(number(row[1], entry.path()));
                fr.actions.push_back(row[2]);
            }
            const std::string stem = entry.path().stem().string();
            const auto id =
                std::find_if(r.ids.begin(), r.ids.end(), [&](const auto& i) { return file_stem(i) == stem; });
            r.fields.emplace(id == r.ids.end() ? stem : *id, std::move(fr));
        }
    }
    return r;
}

std::optional<std::string> unfinished_run(const std::filesystem::path& dir) {
    std::ifstream in(dir / "summary.json");
    if (!in) {
        return "it has no summary.json: it may not have finished";
    }
    const json summary = json::parse(in, nullptr, false);
    if (!summary.is_object()) {
        return "its summary.json is not JSON";
    }
    if (!summary.value("finished", true)) {  // older summaries have no "finished": they were written at the end
        return summary.value("reason", std::string("it has not finished"));
    }
    if (summary.value("failed", false)) {
        return fmt::format("it failed: {}", summary.value("reason", std::string("no reason given")));
    }
    return std::nullopt;
}

std::vector<float> read_npy_frame(const std::filesystem::path& file, std::size_t k, int& n) {
    std::ifstream in(file, std::ios::binary);
    char preamble[10];
    if (!in.read(preamble, sizeof preamble) || std::string_view(preamble, 6) != "\x93NUMPY") {
        throw std::runtime_error(fmt::format("{} is not a .npy file", file.string()));
    }
    const auto header_len = static_cast<std::size_t>(static_cast<unsigned char>(preamble[8])) |
                            static_cast<std::size_t>(static_cast<unsigned char>(preamble[9])) << 8U;
    std::string header(header_len, '\0');
    in.read(header.data(), static_cast<std::streamsize>(header_len));
    std::smatch m;
    static const std::regex shape(R"('shape': \((\d+), (\d+), (\d+)\))");
    if (header.find("'<f4'") == std::string::npos || !std::regex_search(header, m, shape) || m[2] != m[3]) {
        throw std::runtime_error(fmt::format("{}: expected float32 frames of n x n, found {}", file.string(), header));
    }
    const std::size_t frames = std::stoull(m[1]);
    n = std::stoi(m[2]);
    if (k >= frames) {
        throw std::out_of_range(fmt::format("{} has {} frames, asked for frame {}", file.string(), frames, k));
    }
    const std::size_t count = static_cast<std::size_t>(n) * static_cast<std::size_t>(n);
    std::vector<float> out(count);
    in.seekg(static_cast<std::streamoff>(10 + header_len + k * count * sizeof(float)));
    if (!in.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(count * sizeof(float)))) {
        throw std::runtime_error(fmt::format("{}: frame {} is cut short", file.string(), k));
    }
    return out;
}

}  // namespace maf::record
