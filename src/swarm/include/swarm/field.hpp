#pragma once
// Field modulation perception (docs/perception.md): pure functions, no I/O.
//
// Two implementations of one algorithm:
//  - `reference_field`: the algorithm of docs/perception.md step by step (dense 84x84 in double); the readable
//  definition.
//  - `perception`: the fast paths. The field is a sum of separable terms (each gaussian, masked by the
//    walls, is an outer product of a column vector and a row vector; the walls add two more), and the
//    clip and bilinear resize act on each vector alone. So the full field costs K outer products of
//    84-vectors, and the 3x3 pooled sums cost O(K * 84) without materialising the field at all.
// Tests check the fast paths against the reference on the golden cases and on random scenes.

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "maf/swarm/action.hpp"
#include "maf/swarm/controller.hpp"
#include "maf/swarm/geometry.hpp"

namespace maf::field {

// The perception works in the swarm SDK's vocabulary.
using swarm::action;
using swarm::limits;
using swarm::pooled;
using swarm::pooled_index;
using swarm::reward;
using swarm::vec2;

/// Every constant of the algorithm, with the defaults of docs/perception.md.
struct params {
    vec2 vicinity{0.5, 0.5};            ///< half-width of the perceived square, metres
    int size = 84;                      ///< field is size x size
    double clip_size_factor = 2;        ///< the centre size/factor cells are kept and resized back
    double sigma = 10;                  ///< gaussian sigma, in cells
    double neighbour_amplitude = -1.5;  ///< added at each neighbour (negative: repulsive)
    double poi_amplitude = 1.0;         ///< added at each point of interest
    double wall_value = -1.0;           ///< written over every cell beyond a wall
    reward pooling = reward::sum;
};

/// What one agent perceives.
struct scene {
    vec2 center;
    std::span<const vec2> neighbours;
    std::span<const vec2> points_of_interest;
    limits space;
};

/// The algorithm of docs/perception.md step by step: the size x size field, row-major (`field[r * size + q]`, r along
/// y, q along x).
[[nodiscard]] std::vector<double> reference_field(const scene& s, const params& p);

/// Pools a row-major size x size field into 3x3 blocks of size/3 cells with the reward function.
template <class T>
[[nodiscard]] pooled pool(std::span<const T> field, int size, reward r);

/// Hill climbing over any number of pooled values: the middle one (STOP) when all are close to the first
/// (|g - g[0]| <= 1e-3 + 1e-5 |g[0]|), else the first maximum (values within 1e-6 relative of the maximum
/// are ties).
[[nodiscard]] std::size_t decide_index(std::span<const double> g) noexcept;
/// The 2D rule: `decide_index` over the nine values, as an action.
[[nodiscard]] action decide(const pooled& g) noexcept;

/// The clipped size c and first kept index of step 6 (docs/perception.md), for any factor >= 1.
struct clip_window {
    int size;
    int start;
};
[[nodiscard]] clip_window clip_of(int size, double factor);

/// The immutable tables of the fast paths for one set of parameters; shared by every agent that uses them.
struct perception_tables {
    explicit perception_tables(params p);

    params p;
    clip_window clip;
    int block;
    std::vector<double> kernel;         // exp(-d^2 / 2 sigma^2) for d = 0 .. size
    std::vector<int> resize_floor;      // per output index: the input cell below it
    std::vector<double> resize_weight;  // per output index: the weight of the cell above
    // prefix[(c * 3 + b) * (clip + 1) + i]: sum over clip cells < i of (block b's resize weight) * gaussian(c)
    std::vector<double> prefix;
    std::vector<double> mask_prefix;    // the same for a constant 1: [b * (clip + 1) + i]
    std::vector<float> gaussian_table;  // [c * size + o]: the resized gaussian of centre cell c, no walls

    /// Output `o` of the resized gaussian of centre cell `c`, clip cells outside [lo, hi] zeroed.
    [[nodiscard]] double resized_gaussian(int c, int o, int lo, int hi) const;
    /// The resized gaussian of centre cell `c` along one axis, clip cells outside [lo, hi] (the walls)
    /// zeroed, times `scale`, into `out` (size values).
    void gaussian_vector(int c, int lo, int hi, float scale, float* out) const;
    /// The resized wall mask along one axis (1 for the clip cells [lo, hi] inside the walls), into `out`.
    void mask_vector(int lo, int hi, float* out) const;
    /// The three block sums along one axis of a resized vector whose clip cells outside [lo, hi] are
    /// zeroed: differences of `prefix` (a row of `prefix` or `mask_prefix`).
    [[nodiscard]] std::array<double, 3> block_sums(const double* prefix, int lo, int hi) const;
    /// The row of `prefix` for centre cell `c`.
    [[nodiscard]] const double* prefix_of(int c) const {
        return prefix.data() + static_cast<std::size_t>(c) * 3 * (clip.size + 1);
    }
};

/// The fast paths: shared tables and scratch buffers of its own (one per agent or thread).
class perception {
public:
    explicit perception(params p);
    explicit perception(std::shared_ptr<const perception_tables> tables);

    [[nodiscard]] const params& parameters() const noexcept { return t_->p; }

    /// The full field into `out` (size * size floats, row-major); returns its pooled values (computed from
    /// the separable terms in double, so `decide` gives the same action as `pool_only`).
    pooled field(const scene& s, std::span<float> out);
    /// The 3x3 pooled values without the field, in O(points) (sum and avg; min and max build the field).
    [[nodiscard]] pooled pool_only(const scene& s);

private:
    /// The kept points, their cells and the wall ranges of one scene, in clip coordinates.
    struct view {
        struct point {
            int q;
            int r;
            double amplitude;
        };
        std::vector<point> points;
        // Inclusive ranges of clip cells inside the walls (lo > hi: none).
        int q_lo = 0;
        int q_hi = -1;
        int r_lo = 0;
        int r_hi = -1;
        bool walls = false;  // any clip cell beyond a wall
    };
    void look(const scene& s);
    [[nodiscard]] pooled pool_view() const;

    std::shared_ptr<const perception_tables> t_;
    view view_;
    std::vector<float> cols_;
    std::vector<float> rows_;
    std::vector<float> dense_;  // the field that min and max pooling need, kept between calls
};

}  // namespace maf::field
