#include "swarm/field_3d.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "field_kernels.hpp"

namespace maf::field {

namespace {

void check(const params_3d& p) {
    if (p.size < 3) {
        throw std::invalid_argument("field size must be at least 3");
    }
    if (!(p.vicinity.x > 0 && p.vicinity.y > 0 && p.vicinity.z > 0)) {
        throw std::invalid_argument("vicinity must be positive");
    }
    if (!(p.sigma > 0)) {
        throw std::invalid_argument("sigma must be positive");
    }
}

bool in_view(const vec3& v, const vec3& c, const vec3& vicinity) {
    return c.x - vicinity.x <= v.x && v.x <= c.x + vicinity.x && c.y - vicinity.y <= v.y && v.y <= c.y + vicinity.y &&
           c.z - vicinity.z <= v.z && v.z <= c.z + vicinity.z;
}

/// Step 3 along each axis: q from x, r from y, s from z.
struct mapping {
    mapping(const vec3& c, const params_3d& p)
        : low{c.x - p.vicinity.x, c.y - p.vicinity.y, c.z - p.vicinity.z},
          span{2 * p.vicinity.x, 2 * p.vicinity.y, 2 * p.vicinity.z},
          n(p.size) {}
    [[nodiscard]] int q(double x) const { return kernels::cell(x, low.x, span.x, n); }
    [[nodiscard]] int r(double y) const { return kernels::cell(y, low.y, span.y, n); }
    [[nodiscard]] int s(double z) const { return kernels::cell(z, low.z, span.z, n); }
    vec3 low;
    vec3 span;
    int n;
};

}  // namespace

params planar_params(const params_3d& p) {
    params out;
    out.vicinity = {p.vicinity.x, p.vicinity.y};
    out.size = p.size;
    out.clip_size_factor = p.clip_size_factor;
    out.sigma = p.sigma;
    return out;
}

std::vector<double> reference_field_3d(const scene_3d& sc, const params_3d& p) {
    check(p);
    const int n = p.size;
    const auto n2 = static_cast<std::size_t>(n) * n;
    const mapping map(sc.center, p);
    std::vector<double> f(n2 * n, 0.0);
    auto at = [&](std::vector<double>& m, int s, int r, int q) -> double& {
        return m[static_cast<std::size_t>(s) * n2 + static_cast<std::size_t>(r) * n + q];
    };

    // Steps 2 to 4: the kept points' gaussians, snapped to their voxels.
    auto add_gaussian = [&](const vec3& v, double amplitude) {
        const int qn = map.q(v.x);
        const int rn = map.r(v.y);
        const int sn = map.s(v.z);
        for (int s = 0; s < n; ++s) {
            for (int r = 0; r < n; ++r) {
                for (int q = 0; q < n; ++q) {
                    const double d2 = (q - qn) * (q - qn) + (r - rn) * (r - rn) + (s - sn) * (s - sn);
                    at(f, s, r, q) += amplitude * std::exp(-d2 / (2 * p.sigma * p.sigma));
                }
            }
        }
    };
    for (const auto& v : sc.neighbours) {
        if (in_view(v, sc.center, p.vicinity)) {
            add_gaussian(v, p.neighbour_amplitude);
        }
    }
    for (const auto& v : sc.points_of_interest) {
        if (in_view(v, sc.center, p.vicinity)) {
            add_gaussian(v, p.poi_amplitude);
        }
    }

    // Step 5: the six faces overwrite.
    const int q_min = map.q(sc.space.x_min);
    const int q_max = map.q(sc.space.x_max);
    const int r_min = map.r(sc.space.y_min);
    const int r_max = map.r(sc.space.y_max);
    const int s_min = map.s(sc.space.z_min);
    const int s_max = map.s(sc.space.z_max);
    for (int s = 0; s < n; ++s) {
        for (int r = 0; r < n; ++r) {
            for (int q = 0; q < n; ++q) {
                if (q < q_min || q > q_max || r < r_min || r > r_max || s < s_min || s > s_max) {
                    at(f, s, r, q) = p.wall_value;
                }
            }
        }
    }

    // Steps 6 and 7: the centre cube, resized back by trilinear interpolation with aligned corners.
    const auto [c, start] = clip_of(n, p.clip_size_factor);
    struct tap {
        int lower;
        int upper;
        double weight;
    };
    std::vector<tap> taps;
    for (int o = 0; o < n; ++o) {
        const auto [lower, weight] = kernels::resize_source(o, c, n);
        taps.push_back({start + lower, start + std::min(lower + 1, c - 1), weight});
    }
    std::vector<double> out(f.size());
    for (int os = 0; os < n; ++os) {
        const tap ts = taps[os];
        for (int o_r = 0; o_r < n; ++o_r) {
            const tap tr = taps[o_r];
            for (int oq = 0; oq < n; ++oq) {
                const tap tq = taps[oq];
                auto along_x = [&](int s, int r) {
                    return at(f, s, r, tq.lower) * (1 - tq.weight) + at(f, s, r, tq.upper) * tq.weight;
                };
                auto along_y = [&](int s) {
                    return along_x(s, tr.lower) * (1 - tr.weight) + along_x(s, tr.upper) * tr.weight;
                };
                at(out, os, o_r, oq) = along_y(ts.lower) * (1 - ts.weight) + along_y(ts.upper) * ts.weight;
            }
        }
    }
    return out;
}

template <class T>
pooled_3d pool_3d(std::span<const T> field, int size, reward rf) {
    const int block = size / 3;
    const auto n = static_cast<std::size_t>(size);
    pooled_3d g{};
    for (int l = 0; l < 3; ++l) {
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                kernels::block_reduction acc(rf);
                for (int s = block * l; s < block * (l + 1); ++s) {
                    for (int r = block * i; r < block * (i + 1); ++r) {
                        for (int q = block * j; q < block * (j + 1); ++q) {
                            acc.add(field[(s * n + r) * n + q]);
                        }
                    }
                }
                g[pooled_index_3d(l, i, j)] = acc.result(block * block * block);
            }
        }
    }
    return g;
}

template pooled_3d pool_3d<float>(std::span<const float>, int, reward);
template pooled_3d pool_3d<double>(std::span<const double>, int, reward);

std::shared_ptr<const perception_tables> perception_3d::tables_for(const params_3d& p) {
    check(p);
    return std::make_shared<const perception_tables>(planar_params(p));
}

perception_3d::perception_3d(params_3d p) : perception_3d(p, tables_for(p)) {}

perception_3d::perception_3d(params_3d p, std::shared_ptr<const perception_tables> tables)
    : p_(p), t_(std::move(tables)) {
    check(p_);
    if (t_->p.size != p_.size || t_->p.clip_size_factor != p_.clip_size_factor || t_->p.sigma != p_.sigma) {
        throw std::invalid_argument("perception_3d: the tables are for another size, clip or sigma");
    }
}

void perception_3d::look(const scene_3d& sc) {
    const mapping map(sc.center, p_);
    view_.points.clear();
    for (const auto& v : sc.neighbours) {
        if (in_view(v, sc.center, p_.vicinity)) {
            view_.points.push_back({map.q(v.x), map.r(v.y), map.s(v.z), p_.neighbour_amplitude});
        }
    }
    for (const auto& v : sc.points_of_interest) {
        if (in_view(v, sc.center, p_.vicinity)) {
            view_.points.push_back({map.q(v.x), map.r(v.y), map.s(v.z), p_.poi_amplitude});
        }
    }
    // Voxels beyond a wall on any axis are walls; in clip coordinates, per axis:
    const int last = t_->clip.size - 1;
    const int start = t_->clip.start;
    auto inside = [&](int lo_cell, int hi_cell) -> view::range {
        return {std::max(lo_cell - start, 0), std::min(hi_cell - start, last)};
    };
    view_.x = inside(map.q(sc.space.x_min), map.q(sc.space.x_max));
    view_.y = inside(map.r(sc.space.y_min), map.r(sc.space.y_max));
    view_.z = inside(map.s(sc.space.z_min), map.s(sc.space.z_max));
    view_.walls = false;
    for (const auto* a : {&view_.x, &view_.y, &view_.z}) {
        view_.walls = view_.walls || a->lo > 0 || a->hi < last;
    }
}

pooled_3d perception_3d::pool_view() const {
    pooled_3d g{};
    auto add = [&g](double scale, const std::array<double, 3>& slab, const std::array<double, 3>& row,
                    const std::array<double, 3>& col) {
        for (int l = 0; l < 3; ++l) {
            for (int i = 0; i < 3; ++i) {
                for (int j = 0; j < 3; ++j) {
                    g[pooled_index_3d(l, i, j)] += scale * slab[l] * row[i] * col[j];
                }
            }
        }
    };
    for (const auto& pt : view_.points) {
        add(pt.amplitude, t_->block_sums(t_->prefix_of(pt.s), view_.z.lo, view_.z.hi),
            t_->block_sums(t_->prefix_of(pt.r), view_.y.lo, view_.y.hi),
            t_->block_sums(t_->prefix_of(pt.q), view_.x.lo, view_.x.hi));
    }
    const double cube = static_cast<double>(t_->block) * t_->block * t_->block;
    if (view_.walls) {
        // wall * (1 - mask_x mask_y mask_z), kept apart from the gaussians: exactly 0 inside the arena.
        for (double& v : g) {
            v += p_.wall_value * cube;
        }
        add(-p_.wall_value, t_->block_sums(t_->mask_prefix.data(), view_.z.lo, view_.z.hi),
            t_->block_sums(t_->mask_prefix.data(), view_.y.lo, view_.y.hi),
            t_->block_sums(t_->mask_prefix.data(), view_.x.lo, view_.x.hi));
    }
    if (p_.pooling == reward::avg) {
        for (double& v : g) {
            v /= cube;
        }
    }
    return g;
}

pooled_3d perception_3d::field(const scene_3d& sc, std::span<float> out) {
    const int n = p_.size;
    const auto n2 = static_cast<std::size_t>(n) * n;
    if (out.size() != n2 * n) {
        throw std::invalid_argument("field buffer has the wrong size");
    }
    look(sc);
    const auto terms = static_cast<int>(view_.points.size());
    const int padded = (n + 7) / 8 * 8;
    const auto vectors = view_.points.size() + 1;  // the last ones hold the walls' masks
    cols_.assign(vectors * padded, 0.0F);
    rows_.resize(vectors * n);
    slabs_.resize(vectors * n);
    plane_.resize(vectors * n);
    auto vector_of = [&](std::vector<float>& v, int k, int stride) {
        return v.data() + static_cast<std::size_t>(k) * stride;
    };
    t_->mask_vector(view_.x.lo, view_.x.hi, vector_of(cols_, terms, padded));
    t_->mask_vector(view_.y.lo, view_.y.hi, vector_of(rows_, terms, n));
    t_->mask_vector(view_.z.lo, view_.z.hi, vector_of(slabs_, terms, n));
    for (int k = 0; k < terms; ++k) {
        const auto& pt = view_.points[k];
        t_->gaussian_vector(pt.q, view_.x.lo, view_.x.hi, 1.0F, vector_of(cols_, k, padded));
        t_->gaussian_vector(pt.r, view_.y.lo, view_.y.hi, 1.0F, vector_of(rows_, k, n));
        t_->gaussian_vector(pt.s, view_.z.lo, view_.z.hi, static_cast<float>(pt.amplitude), vector_of(slabs_, k, n));
    }
    // Plane s is the 2D kernel's outer products with every y vector (and the y mask) scaled by its z value.
    for (int s = 0; s < n; ++s) {
        for (int k = 0; k <= terms; ++k) {
            const float z = vector_of(slabs_, k, n)[s];
            const float* row = vector_of(rows_, k, n);
            float* scaled = vector_of(plane_, k, n);
            for (int r = 0; r < n; ++r) {
                scaled[r] = row[r] * z;
            }
        }
        kernels::outer_products(out.data() + static_cast<std::size_t>(s) * n2, plane_.data(), cols_.data(), terms, n,
                                padded, static_cast<float>(p_.wall_value), vector_of(plane_, terms, n),
                                vector_of(cols_, terms, padded));
    }
    const bool separable = p_.pooling == reward::sum || p_.pooling == reward::avg;
    return separable ? pool_view() : pool_3d<float>(out, n, p_.pooling);
}

pooled_3d perception_3d::pool_only(const scene_3d& sc) {
    if (p_.pooling == reward::min || p_.pooling == reward::max) {
        dense_.resize(static_cast<std::size_t>(p_.size) * p_.size * p_.size);
        return field(sc, dense_);
    }
    look(sc);
    return pool_view();
}

}  // namespace maf::field
