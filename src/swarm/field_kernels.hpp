#pragma once
// The steps that the 2D and 3D perceptions share (docs/perception.md, docs/perception-3d.md): the cell of a
// coordinate, the taps of the aligned-corners resize, the reward function over a pooled block, and the
// outer-product kernel of the full field.

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "maf/swarm/controller.hpp"

namespace maf::field::kernels {

/// One pooled block reduced by the reward function, value by value in the order they come.
class block_reduction {
public:
    explicit block_reduction(swarm::reward r) noexcept
        : r_(r),
          acc_(r == swarm::reward::min   ? inf
               : r == swarm::reward::max ? -inf
                                         : 0.0) {}
    void add(double v) noexcept {
        acc_ = r_ == swarm::reward::min ? std::min(acc_, v) : r_ == swarm::reward::max ? std::max(acc_, v) : acc_ + v;
    }
    /// The block's value; `cells` divides it for avg.
    [[nodiscard]] double result(int cells) const noexcept { return r_ == swarm::reward::avg ? acc_ / cells : acc_; }

private:
    static constexpr double inf = std::numeric_limits<double>::infinity();
    swarm::reward r_;
    double acc_;
};

/// Step 3: the cell of a coordinate; std::nearbyint rounds half to even in the default rounding mode.
[[nodiscard]] inline int cell(double coordinate, double low, double span, int n) {
    const double index = std::nearbyint((coordinate - low) / span * (n - 1));
    return static_cast<int>(std::clamp(index, 0.0, static_cast<double>(n - 1)));
}

/// Input coordinate of output index o in an aligned-corners resize from `in` to `out` cells: the cell below
/// and the weight of the one above.
[[nodiscard]] inline std::pair<int, double> resize_source(int o, int in, int out) {
    const double position = static_cast<double>(o) * (in - 1) / (out - 1);
    const int lower = static_cast<int>(std::floor(position));
    if (lower >= in - 1) {
        return {in - 1, 0.0};
    }
    return {lower, position - lower};
}

/// out[r][q] = wall * (1 - wall_rows[r] * wall_cols[q]) + sum_k rows[k][r] * cols[k][q] for an n x n plane:
/// the hot loop of every full field. `cols` and `wall_cols` have a stride of `padded`, a multiple of 8.
void outer_products(float* out, const float* rows, const float* cols, int terms, int n, int padded, float wall,
                    const float* wall_rows, const float* wall_cols);

}  // namespace maf::field::kernels
