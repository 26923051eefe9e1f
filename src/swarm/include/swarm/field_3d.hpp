#pragma once
// Field modulation perception in 3D (docs/perception-3d.md): the exact extension of the 2D field to an
// n x n x n view cube pooled into 3x3x3 blocks. Pure functions, no I/O.
//
// Two implementations, as in 2D (swarm/field.hpp):
//  - `reference_field_3d`: the steps of docs/perception-3d.md on a dense n^3 grid in double; the definition.
//  - `perception_3d`: every term of the field is a product of one vector per axis, so the 27 pooled sums
//    come from per-axis block sums in O(points), and the full field is n planes of outer products.

#include <array>
#include <cstddef>
#include <memory>
#include <span>
#include <vector>

#include "maf/swarm/geometry.hpp"
#include "swarm/field.hpp"

namespace maf::field {

using swarm::box;
using swarm::vec3;

/// Every constant of the 3D algorithm; the 2D defaults, with a vicinity along z too.
struct params_3d {
    vec3 vicinity{0.5, 0.5, 0.5};       ///< half-widths of the perceived cube, metres
    int size = 84;                      ///< the field is size^3 voxels
    double clip_size_factor = 2;        ///< the centre size/factor cells of each axis are kept and resized back
    double sigma = 10;                  ///< gaussian sigma, in cells, along every axis
    double neighbour_amplitude = -1.5;  ///< added at each neighbour (negative: repulsive)
    double poi_amplitude = 1.0;         ///< added at each point of interest
    double wall_value = -1.0;           ///< written over every voxel beyond a wall, the floor or the ceiling
    reward pooling = reward::sum;
};

/// What one agent perceives in 3D.
struct scene_3d {
    vec3 center;
    std::span<const vec3> neighbours;
    std::span<const vec3> points_of_interest;
    box space;
};

/// The 27 pooled values, index `pooled_index_3d(l, i, j)`.
using pooled_3d = std::array<double, 27>;

/// Block l along z (0: DOWN), i along y (0: RIGHT), j along x (0: BACK), as docs/perception-3d.md numbers
/// them; the central level l = 1 holds the 2D order.
[[nodiscard]] constexpr std::size_t pooled_index_3d(int l, int i, int j) noexcept {
    return 9 * static_cast<std::size_t>(l) + 3 * static_cast<std::size_t>(i) + static_cast<std::size_t>(j);
}

/// The 2D parameters whose tables the 3D fast path uses: the size, the clip and sigma (and x, y of the vicinity).
[[nodiscard]] params planar_params(const params_3d& p);

/// The steps of docs/perception-3d.md one by one: the size^3 field, `field[(s * size + r) * size + q]` (s along
/// z, r along y, q along x).
[[nodiscard]] std::vector<double> reference_field_3d(const scene_3d& s, const params_3d& p);

/// Pools a size^3 field into 3x3x3 blocks of size/3 cells per side with the reward function.
template <class T>
[[nodiscard]] pooled_3d pool_3d(std::span<const T> field, int size, reward r);

/// The fast paths in 3D: shared tables (those of 2D: they depend on the size, the clip and sigma only) and
/// scratch buffers of its own (one per agent or thread).
class perception_3d {
public:
    explicit perception_3d(params_3d p);
    perception_3d(params_3d p, std::shared_ptr<const perception_tables> tables);

    [[nodiscard]] const params_3d& parameters() const noexcept { return p_; }

    /// The full field into `out` (size^3 floats, layout as `reference_field_3d`); returns its pooled values
    /// (from the separable terms in double for sum and avg, so `decide_index` agrees with `pool_only`).
    pooled_3d field(const scene_3d& s, std::span<float> out);
    /// The 27 pooled values without the field, in O(points) (sum and avg; min and max build the field).
    [[nodiscard]] pooled_3d pool_only(const scene_3d& s);

    /// The tables that a perception_3d of these parameters uses (for sharing among agents).
    [[nodiscard]] static std::shared_ptr<const perception_tables> tables_for(const params_3d& p);

private:
    /// The kept points and the ranges of clip cells inside the walls, per axis (lo > hi: none).
    struct view {
        struct point {
            int q;
            int r;
            int s;
            double amplitude;
        };
        struct range {
            int lo = 0;
            int hi = -1;
        };
        std::vector<point> points;
        range x, y, z;
        bool walls = false;
    };
    void look(const scene_3d& s);
    [[nodiscard]] pooled_3d pool_view() const;

    params_3d p_;
    std::shared_ptr<const perception_tables> t_;
    view view_;
    std::vector<float> cols_;   // per term: the x vector, stride padded to 8
    std::vector<float> rows_;   // per term: the y vector
    std::vector<float> slabs_;  // per term: the z vector, times the amplitude
    std::vector<float> plane_;  // per term: the y vector times the z value of the plane being written
    std::vector<float> dense_;  // the field that min and max pooling need
};

}  // namespace maf::field
