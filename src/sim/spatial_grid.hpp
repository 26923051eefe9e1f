#pragma once
// A uniform grid over points in the plane, so that finding the points near one agent costs O(nearby),
// not O(swarm): the neighbour lookup of large swarms.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "field/field.hpp"

namespace maf::swarm {

class spatial_grid {
public:
    /// Indexes `points` (kept by index) in square cells of `cell` metres.
    spatial_grid(const std::vector<field::vec2>& points, double cell) : cell_(cell) {
        keyed_.reserve(points.size());
        for (std::size_t i = 0; i < points.size(); ++i) {
            keyed_.push_back({key(column(points[i].x), row(points[i].y)), static_cast<std::uint32_t>(i)});
        }
        std::sort(keyed_.begin(), keyed_.end());
    }

    /// Calls `visit(index)` for every point in a cell that meets the rectangle [lo, hi] (a superset of the
    /// points inside it), in a fixed order.
    template <class F>
    void query(field::vec2 lo, field::vec2 hi, F&& visit) const {
        const std::int64_t r_lo = row(lo.y);
        const std::int64_t r_hi = row(hi.y);
        for (std::int64_t c = column(lo.x); c <= column(hi.x); ++c) {
            const auto first = std::lower_bound(keyed_.begin(), keyed_.end(), std::pair{key(c, r_lo), std::uint32_t{0}});
            for (auto it = first; it != keyed_.end() && it->first <= key(c, r_hi); ++it) {
                visit(it->second);
            }
        }
    }

private:
    [[nodiscard]] std::int64_t column(double x) const { return static_cast<std::int64_t>(std::floor(x / cell_)); }
    [[nodiscard]] std::int64_t row(double y) const { return static_cast<std::int64_t>(std::floor(y / cell_)); }
    /// Cells of one column are contiguous, in row order.
    static std::int64_t key(std::int64_t c, std::int64_t r) {
        constexpr std::int64_t span = std::int64_t{1} << 31;
        return c * (2 * span) + (std::clamp(r, -span + 1, span - 1) + span);
    }

    double cell_;
    std::vector<std::pair<std::int64_t, std::uint32_t>> keyed_;
};

}  // namespace maf::swarm
