#include "viewer/encoding.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "maf/swarm/action.hpp"
#include "swarm/field.hpp"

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

}  // namespace

json millimetres(std::span<const swarm::vec2> points) {
    json out = json::array();
    out.get_ref<json::array_t&>().reserve(points.size() * 2);
    // A plugin's agent may publish anything: a coordinate past the limit is drawn at it (std::lround of 1e311
    // is undefined), and one that is not a number at 0.
    const auto mm = [](double v) {
        return std::isnan(v) ? 0L
                             : std::lround(std::clamp(v, -swarm::max_coordinate_m, swarm::max_coordinate_m) * 1000);
    };
    for (const auto& p : points) {
        out.push_back(mm(p.x));
        out.push_back(mm(p.y));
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

json limits_json(const swarm::limits& l) {
    return {{"x_min", l.x_min}, {"x_max", l.x_max}, {"y_min", l.y_min}, {"y_max", l.y_max}};
}

std::string field_frame(std::string_view agent, double t, std::span<const float> field, int n,
                        std::string_view action) {
    const auto [lo, hi] = std::minmax_element(field.begin(), field.end());
    const float min = lo == field.end() ? 0.0F : *lo;
    const float max = hi == field.end() ? 0.0F : *hi;
    const float scale = max > min ? 255.0F / (max - min) : 0.0F;
    std::vector<unsigned char> bytes(field.size());
    std::transform(field.begin(), field.end(), bytes.begin(),
                   [&](float v) { return static_cast<unsigned char>(std::lround((v - min) * scale)); });
    const swarm::pooled pooled = field::pool<float>(field, n, swarm::reward::sum);
    return json{{"agent", agent},        {"t", t},           {"n", n},          {"min", min}, {"max", max},
                {"data", base64(bytes)}, {"pooled", pooled}, {"action", action}}
        .dump();
}

}  // namespace maf::viewer
