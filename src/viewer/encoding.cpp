#include "viewer/encoding.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "maf/swarm/action.hpp"
#include "swarm/field.hpp"
#include "swarm/field_3d.hpp"

namespace maf::viewer {

namespace {

std::string base64(std::span<const unsigned char> bytes) {
    static constexpr std::string_view alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((bytes.size() + 2) / 3 * 4);
    for (std::size_t i = 0; i < bytes.size(); i += 3) {
        const std::size_t left = std::min<std::size_t>(3, bytes.size() - i);
        std::uint32_t v = static_cast<std::uint32_t>(bytes[i]) << 16U;
        if (left > 1) {
            v |= static_cast<std::uint32_t>(bytes[i + 1]) << 8U;
        }
        if (left > 2) {
            v |= bytes[i + 2];
        }
        out += alphabet[(v >> 18U) & 63U];
        out += alphabet[(v >> 12U) & 63U];
        out += left > 1 ? alphabet[(v >> 6U) & 63U] : '=';
        out += left > 2 ? alphabet[v & 63U] : '=';
    }
    return out;
}

/// A plugin's agent may publish anything: a coordinate past the limit is drawn at it (std::lround of 1e311 is
/// undefined), and one that is not a number at 0.
long whole_millimetres(double v) {
    return std::isnan(v) ? 0L : std::lround(std::clamp(v, -swarm::max_coordinate_m, swarm::max_coordinate_m) * 1000);
}

/// `values` as bytes, `min` at 0 and `min + 255 / scale` at 255.
std::vector<unsigned char> scaled_bytes(std::span<const float> values, float min, float scale) {
    std::vector<unsigned char> bytes(values.size());
    std::transform(values.begin(), values.end(), bytes.begin(),
                   [&](float v) { return static_cast<unsigned char>(std::lround((v - min) * scale)); });
    return bytes;
}

/// The range of `values` and the scale that maps it onto 0 to 255.
struct value_range {
    float min = 0;
    float max = 0;
    float scale = 0;
};

value_range range_of(std::span<const float> values) {
    const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
    value_range r;
    r.min = lo == values.end() ? 0.0F : *lo;
    r.max = hi == values.end() ? 0.0F : *hi;
    r.scale = r.max > r.min ? 255.0F / (r.max - r.min) : 0.0F;
    return r;
}

}  // namespace

json millimetres(std::span<const swarm::vec2> points) {
    json out = json::array();
    out.get_ref<json::array_t&>().reserve(points.size() * 2);
    for (const auto& p : points) {
        out.push_back(whole_millimetres(p.x));
        out.push_back(whole_millimetres(p.y));
    }
    return out;
}

json millimetres(std::span<const double> values) {
    json out = json::array();
    out.get_ref<json::array_t&>().reserve(values.size());
    for (const double v : values) {
        out.push_back(whole_millimetres(v));
    }
    return out;
}

namespace {

// The nine 2D actions keep their digits '0' to '8'; the 3D table's others follow from '9' on.
constexpr std::array<std::string_view, swarm::spatial_actions.size()> known_actions = [] {
    std::array<std::string_view, swarm::spatial_actions.size()> out{};
    std::size_t n = 0;
    for (const auto& a : swarm::planar_actions) {
        out[n++] = a.name;
    }
    for (const auto& a : swarm::spatial_actions) {
        if (!swarm::planar_table.find(a.name)) {
            out[n++] = a.name;
        }
    }
    return out;
}();

}  // namespace

std::span<const std::string_view> viewer_actions() noexcept {
    return known_actions;
}

char action_digit(std::string_view action) {
    const auto names = viewer_actions();
    const auto found = std::find(names.begin(), names.end(), action);
    const auto k =
        found == names.end() ? swarm::index_of(swarm::action::stop) : static_cast<std::size_t>(found - names.begin());
    return static_cast<char>('0' + k);
}

json action_names() {
    json out = json::array();
    for (const auto name : viewer_actions()) {
        out.push_back(name);
    }
    return out;
}

json spatial_action_names() {
    json out = json::array();
    for (const auto name : swarm::spatial_table.names()) {
        out.push_back(name);
    }
    return out;
}

json limits_json(const swarm::limits& l) {
    return {{"x_min", l.x_min}, {"x_max", l.x_max}, {"y_min", l.y_min}, {"y_max", l.y_max}};
}

json limits_json(const swarm::box& b) {
    json out = limits_json(swarm::limits{b.x_min, b.x_max, b.y_min, b.y_max});
    out["z_min"] = b.z_min;
    out["z_max"] = b.z_max;
    return out;
}

std::string field_frame(std::string_view agent, double t, std::span<const float> field, int n,
                        std::string_view action) {
    const auto r = range_of(field);
    const swarm::pooled pooled = field::pool<float>(field, n, swarm::reward::sum);
    return json{{"agent", agent},   {"t", t},          {"n", n},
                {"min", r.min},     {"max", r.max},    {"data", base64(scaled_bytes(field, r.min, r.scale))},
                {"pooled", pooled}, {"action", action}}
        .dump();
}

std::string field_frame_3d(std::string_view agent, double t, std::span<const float> cube, int n,
                           std::string_view action) {
    const auto r = range_of(cube);
    const auto side = static_cast<std::size_t>(n);
    const std::size_t mid = side / 2;
    const auto at = [&](std::size_t s, std::size_t row, std::size_t q) { return cube[(s * side + row) * side + q]; };
    std::vector<float> xy(side * side), xz(side * side), yz(side * side);
    for (std::size_t a = 0; a < side; ++a) {
        for (std::size_t b = 0; b < side; ++b) {
            xy[a * side + b] = at(mid, a, b);  // row a along y, column b along x
            xz[a * side + b] = at(a, mid, b);  // row a along z, column b along x
            yz[a * side + b] = at(a, b, mid);  // row a along z, column b along y
        }
    }
    const json slices{{"xy", base64(scaled_bytes(xy, r.min, r.scale))},
                      {"xz", base64(scaled_bytes(xz, r.min, r.scale))},
                      {"yz", base64(scaled_bytes(yz, r.min, r.scale))}};
    return json{{"agent", agent},   {"t", t},
                {"n", n},           {"dimensions", 3},
                {"min", r.min},     {"max", r.max},
                {"slices", slices}, {"pooled", field::pool_3d<float>(cube, n, swarm::reward::sum)},
                {"action", action}}
        .dump();
}

}  // namespace maf::viewer
