#pragma once
// A uniform grid over points in the plane, so that finding the points near one agent costs O(nearby),
// not O(swarm): the neighbour lookup of large swarms, the reward's nearest point of interest, and the
// metrics of recorded runs.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "maf/swarm/geometry.hpp"

namespace maf::swarm {

/// Points bucketed in square cells over their bounding box, stored column by column, so that a
/// rectangle query reads one contiguous run of points per column of cells.
class spatial_grid {
public:
    /// Indexes `points` (kept by index) in square cells of `cell` metres.
    spatial_grid(const std::vector<swarm::vec2>& points, double cell) : cell_(cell) {
        if (points.empty()) {
            return;
        }
        lo_ = hi_ = points.front();
        for (const auto& p : points) {
            lo_ = {std::min(lo_.x, p.x), std::min(lo_.y, p.y)};
            hi_ = {std::max(hi_.x, p.x), std::max(hi_.y, p.y)};
        }
        columns_ = index(hi_.x, lo_.x) + 1;
        rows_ = index(hi_.y, lo_.y) + 1;
        start_.assign(static_cast<std::size_t>(columns_) * rows_ + 1, 0);
        for (const auto& p : points) {
            ++start_[cell_of(p) + 1];
        }
        for (std::size_t c = 1; c < start_.size(); ++c) {
            start_[c] += start_[c - 1];
        }
        order_.resize(points.size());
        sorted_.resize(points.size());
        std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
        for (std::size_t i = 0; i < points.size(); ++i) {
            const auto at = fill[cell_of(points[i])]++;  // keeps index order within a cell
            order_[at] = static_cast<std::uint32_t>(i);
            sorted_[at] = points[i];
        }
    }

    /// Calls `visit(index, point)` for every point in a cell that meets the rectangle [lo, hi] (a superset
    /// of the points inside it), in a fixed order. The points of a column of cells are read in sequence.
    template <class F>
    void query(swarm::vec2 lo, swarm::vec2 hi, F&& visit) const {
        if (order_.empty() || hi.x < lo_.x || hi.y < lo_.y || lo.x > hi_.x || lo.y > hi_.y) {
            return;
        }
        const auto c_lo = index(std::max(lo.x, lo_.x), lo_.x);
        const auto c_hi = index(std::min(hi.x, hi_.x), lo_.x);
        const auto r_lo = index(std::max(lo.y, lo_.y), lo_.y);
        const auto r_hi = index(std::min(hi.y, hi_.y), lo_.y);
        for (auto c = c_lo; c <= c_hi; ++c) {
            const std::size_t base = static_cast<std::size_t>(c) * rows_;
            for (auto k = start_[base + r_lo]; k < start_[base + r_hi + 1]; ++k) {
                visit(order_[k], sorted_[k]);
            }
        }
    }

    /// The index of the indexed point nearest to `at` whose index is not `skip` (ties: the lower index), or
    /// -1 when there is none; searched in squares that double from one cell, so it costs O(nearby) in a
    /// swarm of even density. Compares squared distances.
    [[nodiscard]] std::int64_t nearest(swarm::vec2 at, std::int64_t skip = -1) const {
        std::int64_t best = -1;
        double best_d2 = 0;
        const auto consider = [&](std::size_t i, const swarm::vec2& p) {
            const auto k = static_cast<std::int64_t>(i);
            const double dx = p.x - at.x;
            const double dy = p.y - at.y;
            const double d2 = dx * dx + dy * dy;
            if (k != skip && (best < 0 || d2 < best_d2 || (d2 == best_d2 && k < best))) {
                best = k;
                best_d2 = d2;
            }
        };
        if (order_.empty()) {
            return -1;
        }
        const double span = std::max({hi_.x - lo_.x, hi_.y - lo_.y, std::abs(at.x - lo_.x), std::abs(at.y - lo_.y),
                                      std::abs(at.x - hi_.x), std::abs(at.y - hi_.y)});
        for (double r = cell_;; r *= 2) {
            query({at.x - r, at.y - r}, {at.x + r, at.y + r}, consider);
            if ((best >= 0 && best_d2 <= r * r) || r > span) {  // nothing outside the square can be nearer
                return best;
            }
        }
    }

private:
    [[nodiscard]] std::int64_t index(double v, double origin) const {
        return static_cast<std::int64_t>(std::floor((v - origin) / cell_));
    }
    [[nodiscard]] std::size_t cell_of(const swarm::vec2& p) const {
        return static_cast<std::size_t>(index(p.x, lo_.x)) * rows_ + static_cast<std::size_t>(index(p.y, lo_.y));
    }

    double cell_;
    swarm::vec2 lo_{};
    swarm::vec2 hi_{};
    std::int64_t columns_ = 0;
    std::int64_t rows_ = 0;
    std::vector<std::uint32_t> start_;  // per cell, column-major: first position in order_
    std::vector<std::uint32_t> order_;  // point indices grouped by cell
    std::vector<swarm::vec2> sorted_;   // the points in the same order
};

}  // namespace maf::swarm
