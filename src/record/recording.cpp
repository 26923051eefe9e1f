#include "record/recording.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <regex>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

namespace maf::record {

using nlohmann::json;

csv_reader::csv_reader(const std::filesystem::path& file, std::span<const std::string_view> headers)
    : file_(file), in_(file) {
    if (!in_) {
        const auto name = file.filename().string();
        if (std::filesystem::exists(file.parent_path() / "summary.json") &&
            (name == "positions.csv" || name == "points_of_interest.csv")) {
            throw std::runtime_error(fmt::format(
                "{} has no {}: the run recorded no positions. Add {{\"class_name\": \"PositionLogger\"}} to the "
                "experiment's log_handlers and run it again",
                file.parent_path().string(), name));
        }
        throw std::runtime_error(fmt::format("cannot read {}: is this the directory of a run?", file.string()));
    }
    std::getline(in_, line_);
    const auto found = std::find(headers.begin(), headers.end(), line_);
    if (found == headers.end()) {
        throw std::runtime_error(fmt::format("{} starts with \"{}\", expected \"{}\"", file.string(), printable(line_),
                                             fmt::join(headers, "\" or \"")));
    }
    columns_ = static_cast<std::size_t>(std::count(found->begin(), found->end(), ',')) + 1;
}

bool csv_reader::next(std::vector<std::string_view>& fields) {
    while (std::getline(in_, line_)) {
        ++number_;
        if (line_.empty()) {
            continue;
        }
        split(fields);
        if (fields.size() == columns_) {
            return true;
        }
        if (in_.peek() == std::ifstream::traits_type::eof()) {
            return false;  // a killed run's last line
        }
        fail(fmt::format("{} fields, expected {}", fields.size(), columns_));
    }
    return false;
}

double csv_reader::number(std::string_view text, std::string_view column) const {
    double v = 0;
    const auto* end = text.data() + text.size();
    const auto [ptr, ec] = std::from_chars(text.data(), end, v);
    if (ec != std::errc() || ptr != end || !std::isfinite(v)) {
        fail(fmt::format("{} \"{}\" is not a finite number", column, printable(text)));
    }
    return v;
}

double csv_reader::coordinate(std::string_view text, std::string_view column) const {
    const double v = number(text, column);
    if (std::abs(v) > swarm::max_coordinate_m) {
        fail(fmt::format("{} {} is beyond {:g} m: not a position of a run", column, v, swarm::max_coordinate_m));
    }
    return v;
}

double csv_reader::time(std::string_view text) const {
    const double t = number(text, "time_s");
    if (t < 0 || t > 1e9) {
        fail(fmt::format("time_s {} is not a time of a run (0 to 1e9 s)", t));
    }
    return t;
}

void csv_reader::fail(std::string_view what) const {
    throw std::runtime_error(fmt::format("{} line {}: {}", file_.string(), number_, what));
}

void csv_reader::split(std::vector<std::string_view>& fields) {
    fields.clear();
    if (line_.find('"') == std::string::npos) {  // the common case: no quoting, views into the line
        std::string_view rest(line_);
        for (auto comma = rest.find(','); comma != std::string_view::npos; comma = rest.find(',')) {
            fields.push_back(rest.substr(0, comma));
            rest.remove_prefix(comma + 1);
        }
        fields.push_back(rest);
        return;
    }
    quoted_.assign(1, std::string());
    bool quoted = false;
    for (std::size_t i = 0; i < line_.size(); ++i) {
        const char c = line_[i];
        if (quoted && c == '"' && i + 1 < line_.size() && line_[i + 1] == '"') {
            quoted_.back() += '"';
            ++i;
        } else if (c == '"') {
            quoted = !quoted;
        } else if (c == ',' && !quoted) {
            quoted_.emplace_back();
        } else {
            quoted_.back() += c;
        }
    }
    fields.assign(quoted_.begin(), quoted_.end());
}

namespace {

constexpr std::string_view positions_header = "time_s,agent_id,x,y,z,action";

/// The row of positions.csv: its time and position, checked.
struct position_row {
    double t = 0;
    swarm::vec2 p;
    double z = 0;
};

position_row read_position(const csv_reader& in, const std::vector<std::string_view>& row) {
    return {in.time(row[0]), {in.coordinate(row[2], "x"), in.coordinate(row[3], "y")}, in.coordinate(row[4], "z")};
}

}  // namespace

std::string printable(std::string_view text) {
    constexpr std::size_t most = 40;
    std::string out;
    for (const char c : text.substr(0, most)) {
        const auto u = static_cast<unsigned char>(c);
        out += u >= 0x20 && u < 0x7f ? std::string(1, c) : fmt::format("\\x{:02x}", u);
    }
    return text.size() > most ? out + "..." : out;
}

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
                    if (l.contains("z_min") || l.contains("z_max")) {  // as FieldModulationEnvironment reads it
                        r.floor_and_ceiling = {l.value("z_min", swarm::box{}.z_min),
                                               l.value("z_max", swarm::box{}.z_max)};
                    }
                    break;
                }
            }
        }
    }

    // One pass that checks every row and keeps the ids only.
    csv_reader positions(dir / "positions.csv", positions_header);
    std::vector<std::string_view> row;
    std::unordered_set<std::string> ids;
    std::optional<double> last;
    std::string id;
    while (positions.next(row)) {
        const double t = read_position(positions, row).t;
        if (last && t < *last) {
            positions.fail(
                fmt::format("time_s {} comes after {}: times go backwards (two runs in one file, or rows "
                            "moved by hand)",
                            t, *last));
        }
        if (last != t) {
            ++r.frame_count;
            last = t;
        }
        id.assign(row[1]);
        ids.insert(id);  // copies the id only when it is new
    }
    r.ids.assign(ids.begin(), ids.end());
    std::sort(r.ids.begin(), r.ids.end());

    const auto fields = dir / "fields";
    if (std::filesystem::is_directory(fields)) {
        for (const auto& entry : std::filesystem::directory_iterator(fields)) {
            if (entry.path().extension() != ".csv") {
                continue;
            }
            field_record fr;
            fr.npy = std::filesystem::path(entry.path()).replace_extension(".npy");
            csv_reader index(entry.path(), "frame,time_s,action");
            while (index.next(row)) {
                fr.times.push_back(index.time(row[1]));
                fr.actions.emplace_back(row[2]);
            }
            const std::string stem = entry.path().stem().string();
            const auto found =
                std::find_if(r.ids.begin(), r.ids.end(), [&](const auto& i) { return file_stem(i) == stem; });
            r.fields.emplace(found == r.ids.end() ? stem : *found, std::move(fr));
        }
    }
    return r;
}

void for_each_frame(const recording& r, const std::function<void(const frame&)>& visit) {
    if (!r.frames.empty()) {
        std::for_each(r.frames.begin(), r.frames.end(), visit);
        return;
    }
    std::unordered_map<std::string_view, std::size_t> index;
    for (std::size_t i = 0; i < r.ids.size(); ++i) {
        index.emplace(r.ids[i], i);
    }
    csv_reader positions(r.dir / "positions.csv", positions_header);
    std::vector<std::string_view> row;
    frame f{0, {}};
    std::size_t frames = 0;
    while (positions.next(row)) {
        const auto [t, p, z] = read_position(positions, row);
        if (!f.samples.empty() && t != f.t) {
            visit(f);
            f.samples.clear();
        }
        if (f.samples.empty() && ++frames > r.frame_count) {
            return;  // the run still writes: what was indexed is what is read
        }
        f.t = t;
        const auto agent = index.find(row[1]);
        if (agent == index.end()) {
            positions.fail(fmt::format("agent \"{}\" is new since the file was indexed", printable(row[1])));
        }
        f.samples.push_back({agent->second, p, std::string(row[5]), z});
    }
    if (!f.samples.empty()) {
        visit(f);
    }
}

class points_reader::impl {
public:
    // A 3D world's points carry z (PositionLogger); the 2D readers of the records use x and y.
    explicit impl(const std::filesystem::path& file) : in_(file, headers) {}

    std::optional<std::pair<double, std::vector<swarm::vec2>>> next() {
        std::optional<std::pair<double, std::vector<swarm::vec2>>> out;
        heights_.clear();
        if (pending_) {
            out.emplace(pending_->t, std::vector{pending_->p});
            keep_height(*pending_);
            pending_.reset();
        }
        std::vector<std::string_view> row;
        while (in_.next(row)) {
            const point p{in_.time(row[0]),
                          {in_.number(row[2], "x"), in_.number(row[3], "y")},
                          row.size() > 4 ? std::optional(in_.number(row[4], "z")) : std::nullopt};
            if (out && p.t != out->first) {
                pending_ = p;
                break;
            }
            if (!out) {
                out.emplace(p.t, std::vector<swarm::vec2>{});
            }
            out->second.push_back(p.p);
            keep_height(p);
        }
        return out;
    }
    [[nodiscard]] const std::vector<double>& heights() const noexcept { return heights_; }

private:
    struct point {
        double t;
        swarm::vec2 p;
        std::optional<double> z;  // a 3D world's
    };
    void keep_height(const point& p) {
        if (p.z) {
            heights_.push_back(*p.z);
        }
    }
    static constexpr std::array<std::string_view, 2> headers{points_header, points_header_3d};
    csv_reader in_;
    std::optional<point> pending_;
    std::vector<double> heights_;
};

points_reader::points_reader(const recording& r) {
    if (const auto file = r.dir / "points_of_interest.csv"; std::filesystem::exists(file)) {
        impl_ = std::make_unique<impl>(file);
    }
}

points_reader::~points_reader() = default;

std::optional<std::pair<double, std::vector<swarm::vec2>>> points_reader::next() {
    return impl_ ? impl_->next() : std::nullopt;
}

std::span<const double> points_reader::heights() const noexcept {
    return impl_ ? std::span<const double>(impl_->heights()) : std::span<const double>();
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

namespace {

/// Where a FieldStateLogger .npy's frames are: their count, their side, the byte of the first, and whether they
/// are a 3D drone's cubes (frames x n x n x n) rather than planes.
struct npy_layout {
    std::size_t frames = 0;
    int n = 0;
    std::size_t data = 0;
    bool cubes = false;
};

npy_layout read_npy_layout(std::ifstream& in, const std::filesystem::path& file) {
    npy_layout l;
    char preamble[10];
    if (!in.read(preamble, sizeof preamble) || std::string_view(preamble, 6) != "\x93NUMPY") {
        throw std::runtime_error(fmt::format("{} is not a .npy file", file.string()));
    }
    const auto header_len = static_cast<std::size_t>(static_cast<unsigned char>(preamble[8])) |
                            static_cast<std::size_t>(static_cast<unsigned char>(preamble[9])) << 8U;
    std::string header(header_len, '\0');
    if (!in.read(header.data(), static_cast<std::streamsize>(header_len))) {
        throw std::runtime_error(fmt::format("{}: the header is cut short", file.string()));
    }
    std::smatch m;
    static const std::regex shape(R"('shape': \((\d{1,12}), (\d{1,5}), (\d{1,5})(, (\d{1,5}))?\))");
    if (header.find("'<f4'") == std::string::npos || !std::regex_search(header, m, shape) || m[2] != m[3] ||
        (m[5].matched && m[5] != m[3])) {
        throw std::runtime_error(fmt::format("{}: expected float32 frames of n x n (or n x n x n), found \"{}\"",
                                             file.string(), printable(header)));
    }
    l.frames = std::stoull(m[1]);
    l.n = std::stoi(m[2]);
    l.cubes = m[5].matched;
    const std::size_t count =
        static_cast<std::size_t>(l.n) * static_cast<std::size_t>(l.n) * (l.cubes ? static_cast<std::size_t>(l.n) : 1);
    // The header is checked against the file's size before anything is allocated from it.
    const auto size = std::filesystem::file_size(file);
    l.data = 10 + header_len;
    if (l.n == 0 || (size - l.data) / sizeof(float) / count < l.frames) {
        throw std::runtime_error(fmt::format("{}: the header says {} frames of {} cells, the file holds {} bytes",
                                             file.string(), l.frames, count, size));
    }
    return l;
}

}  // namespace

std::size_t npy_frame_count(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    return read_npy_layout(in, file).frames;
}

namespace {

/// Frame `k` of `file`, whole or (`plane_only`) a cube's central plane z = n / 2.
std::vector<float> read_npy_cells(const std::filesystem::path& file, std::size_t k, bool plane_only, int& n,
                                  int& dimensions) {
    std::ifstream in(file, std::ios::binary);
    const auto [frames, side, data, cubes] = read_npy_layout(in, file);
    n = side;
    dimensions = cubes ? 3 : 2;
    const std::size_t plane = static_cast<std::size_t>(n) * static_cast<std::size_t>(n);
    if (k >= frames) {
        throw std::out_of_range(fmt::format("{} has {} frames, asked for frame {}", file.string(), frames, k));
    }
    const std::size_t frame_cells = cubes ? plane * static_cast<std::size_t>(n) : plane;
    const std::size_t offset = cubes && plane_only ? static_cast<std::size_t>(n / 2) * plane : 0;
    std::vector<float> out(plane_only ? plane : frame_cells);
    in.seekg(static_cast<std::streamoff>(data + (k * frame_cells + offset) * sizeof(float)));
    if (!in.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(out.size() * sizeof(float)))) {
        throw std::runtime_error(fmt::format("{}: frame {} is cut short", file.string(), k));
    }
    return out;
}

}  // namespace

std::vector<float> read_npy_frame(const std::filesystem::path& file, std::size_t k, int& n) {
    int dimensions = 0;
    // A cube's frame is shown and plotted by its central plane (z = n / 2).
    return read_npy_cells(file, k, true, n, dimensions);
}

std::vector<float> read_npy_volume(const std::filesystem::path& file, std::size_t k, int& n, int& dimensions) {
    return read_npy_cells(file, k, false, n, dimensions);
}

}  // namespace maf::record
