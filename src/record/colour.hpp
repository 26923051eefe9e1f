#pragma once
// The colours of maf's figures: the agents' (plots, legends) and the fields' colour map.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <iterator>
#include <string>

#include <fmt/format.h>

namespace maf::record {

struct rgb {
    double r, g, b;
};

/// Ten well-separated colours (matplotlib's tab10), then evenly spaced hues.
inline rgb agent_colour(std::size_t i) {
    static constexpr rgb tab10[] = {{0.122, 0.467, 0.706}, {1.000, 0.498, 0.055}, {0.173, 0.627, 0.173},
                                    {0.839, 0.153, 0.157}, {0.580, 0.404, 0.741}, {0.549, 0.337, 0.294},
                                    {0.890, 0.467, 0.761}, {0.498, 0.498, 0.498}, {0.737, 0.741, 0.133},
                                    {0.090, 0.745, 0.812}};
    if (i < std::size(tab10)) {
        return tab10[i];
    }
    const double h = std::fmod(static_cast<double>(i) * 0.618034, 1.0) * 6;
    const double f = h - std::floor(h);
    const rgb wheel[] = {{1, f, 0}, {1 - f, 1, 0}, {0, 1, f}, {0, 1 - f, 1}, {f, 0, 1}, {1, 0, 1 - f}};
    const rgb c = wheel[static_cast<int>(h) % 6];
    return {0.15 + 0.7 * c.r, 0.15 + 0.7 * c.g, 0.15 + 0.7 * c.b};
}

inline std::string hex(const rgb& c) {
    const auto byte = [](double v) { return static_cast<int>(std::lround(std::clamp(v, 0.0, 1.0) * 255)); };
    return fmt::format("#{:02x}{:02x}{:02x}", byte(c.r), byte(c.g), byte(c.b));
}

/// A perceptually ordered colour map (viridis, by a few stops): low values dark blue, high values yellow.
inline rgb viridis(double t) {
    static constexpr std::array<rgb, 5> stops{{{0.267, 0.005, 0.329},
                                               {0.231, 0.322, 0.545},
                                               {0.129, 0.569, 0.549},
                                               {0.369, 0.788, 0.384},
                                               {0.993, 0.906, 0.144}}};
    t = std::clamp(t, 0.0, 1.0) * (stops.size() - 1);
    const auto i = std::min(static_cast<std::size_t>(t), stops.size() - 2);
    const double f = t - static_cast<double>(i);
    return {stops[i].r + f * (stops[i + 1].r - stops[i].r), stops[i].g + f * (stops[i + 1].g - stops[i].g),
            stops[i].b + f * (stops[i + 1].b - stops[i].b)};
}

}  // namespace maf::record
