#include "swarm/field.hpp"

#include "field_kernels.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace maf::field {

namespace {

using kernels::cell;
using kernels::resize_source;

bool in_view(const vec2& v, const vec2& center, const vec2& vicinity) {
    return center.x - vicinity.x <= v.x && v.x <= center.x + vicinity.x && center.y - vicinity.y <= v.y &&
           v.y <= center.y + vicinity.y;
}

struct mapping {
    mapping(const scene& s, const params& p)
        : low_x(s.center.x - p.vicinity.x),
          low_y(s.center.y - p.vicinity.y),
          span_x(2 * p.vicinity.x),
          span_y(2 * p.vicinity.y),
          n(p.size) {}
    [[nodiscard]] int q(double x) const { return cell(x, low_x, span_x, n); }
    [[nodiscard]] int r(double y) const { return cell(y, low_y, span_y, n); }
    double low_x, low_y, span_x, span_y;
    int n;
};

void check(const params& p) {
    if (p.size < 3) {
        throw std::invalid_argument("field size must be at least 3");
    }
    if (!(p.vicinity.x > 0 && p.vicinity.y > 0)) {
        throw std::invalid_argument("vicinity must be positive");
    }
    if (!(p.sigma > 0)) {
        throw std::invalid_argument("sigma must be positive");
    }
}

}  // namespace

clip_window clip_of(int size, double factor) {
    if (!(factor >= 1)) {
        throw std::invalid_argument("clip_size_factor must be at least 1");
    }
    // The reference divides integers; for other factors the kept size is the whole cells that fit.
    const int c = std::max(2, static_cast<int>(std::floor(size / factor)));
    return {c, size / 2 - c / 2};
}

std::vector<double> reference_field(const scene& s, const params& p) {
    check(p);
    const int n = p.size;
    const mapping map(s, p);
    std::vector<double> f(static_cast<std::size_t>(n) * n, 0.0);
    auto at = [&](std::vector<double>& m, int r, int q) -> double& { return m[static_cast<std::size_t>(r) * n + q]; };

    auto add_gaussian = [&](const vec2& v, double amplitude) {
        const int qn = map.q(v.x);
        const int rn = map.r(v.y);
        for (int r = 0; r < n; ++r) {
            for (int q = 0; q < n; ++q) {
                const double d2 = (q - qn) * (q - qn) + (r - rn) * (r - rn);
                at(f, r, q) += amplitude * std::exp(-d2 / (2 * p.sigma * p.sigma));
            }
        }
    };
    for (const auto& v : s.neighbours) {
        if (in_view(v, s.center, p.vicinity)) {
            add_gaussian(v, p.neighbour_amplitude);
        }
    }
    for (const auto& v : s.points_of_interest) {
        if (in_view(v, s.center, p.vicinity)) {
            add_gaussian(v, p.poi_amplitude);
        }
    }

    const int q_min = map.q(s.space.x_min);
    const int q_max = map.q(s.space.x_max);
    const int r_min = map.r(s.space.y_min);
    const int r_max = map.r(s.space.y_max);
    for (int r = 0; r < n; ++r) {
        for (int q = 0; q < n; ++q) {
            if (q < q_min || q > q_max || r < r_min || r > r_max) {
                at(f, r, q) = p.wall_value;
            }
        }
    }

    const auto [c, start] = clip_of(n, p.clip_size_factor);
    std::vector<double> out(f.size());
    for (int o_r = 0; o_r < n; ++o_r) {
        const auto [r0, wr] = resize_source(o_r, c, n);
        const int r1 = std::min(r0 + 1, c - 1);
        for (int o_q = 0; o_q < n; ++o_q) {
            const auto [q0, wq] = resize_source(o_q, c, n);
            const int q1 = std::min(q0 + 1, c - 1);
            const double top = at(f, start + r0, start + q0) * (1 - wq) + at(f, start + r0, start + q1) * wq;
            const double bottom = at(f, start + r1, start + q0) * (1 - wq) + at(f, start + r1, start + q1) * wq;
            at(out, o_r, o_q) = top * (1 - wr) + bottom * wr;
        }
    }
    return out;
}

template <class T>
pooled pool(std::span<const T> field, int size, reward r) {
    const int block = size / 3;
    pooled g{};
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            kernels::block_reduction acc(r);
            for (int row = block * i; row < block * (i + 1); ++row) {
                for (int col = block * j; col < block * (j + 1); ++col) {
                    acc.add(field[static_cast<std::size_t>(row) * size + col]);
                }
            }
            g[pooled_index(i, j)] = acc.result(block * block);
        }
    }
    return g;
}

template pooled pool<float>(std::span<const float>, int, reward);
template pooled pool<double>(std::span<const double>, int, reward);

std::size_t decide_index(std::span<const double> g) noexcept {
    const double first = g[0];
    const bool flat =
        std::all_of(g.begin(), g.end(), [&](double v) { return std::abs(v - first) <= 1e-3 + 1e-5 * std::abs(first); });
    if (flat) {
        return g.size() / 2;
    }
    // The first maximum; values within a part in a million of it count as equal, so that a tie in exact
    // arithmetic goes to the first cell whether the field was summed in float or in double.
    const double best = *std::max_element(g.begin(), g.end());
    const double tie = 1e-6 * std::max(1.0, std::abs(best));
    return static_cast<std::size_t>(std::find_if(g.begin(), g.end(), [&](double v) { return v >= best - tie; }) -
                                    g.begin());
}

action decide(const pooled& g) noexcept {
    return static_cast<action>(decide_index(g));
}

perception_tables::perception_tables(params parameters)
    : p(parameters), clip(clip_of(p.size, p.clip_size_factor)), block(p.size / 3) {
    check(p);
    const int n = p.size;
    const int c = clip.size;
    kernel.resize(static_cast<std::size_t>(n) + 1);
    for (int d = 0; d <= n; ++d) {
        kernel[d] = std::exp(-static_cast<double>(d * d) / (2 * p.sigma * p.sigma));
    }
    resize_floor.resize(n);
    resize_weight.resize(n);
    // block_weight[b][i]: how much clip cell i contributes to the sum of output block b after resizing.
    std::vector<double> block_weight(static_cast<std::size_t>(3) * c, 0.0);
    for (int o = 0; o < n; ++o) {
        const auto [lower, weight] = resize_source(o, c, n);
        resize_floor[o] = lower;
        resize_weight[o] = weight;
        const int b = o / block;
        if (b < 3) {
            block_weight[static_cast<std::size_t>(b) * c + lower] += 1 - weight;
            block_weight[static_cast<std::size_t>(b) * c + std::min(lower + 1, c - 1)] += weight;
        }
    }
    prefix.assign(static_cast<std::size_t>(n) * 3 * (c + 1), 0.0);
    mask_prefix.assign(static_cast<std::size_t>(3) * (c + 1), 0.0);
    for (int b = 0; b < 3; ++b) {
        for (int i = 0; i < c; ++i) {
            mask_prefix[b * (c + 1) + i + 1] = mask_prefix[b * (c + 1) + i] + block_weight[b * c + i];
        }
        for (int centre = 0; centre < n; ++centre) {
            double* row = prefix.data() + (static_cast<std::size_t>(centre) * 3 + b) * (c + 1);
            for (int i = 0; i < c; ++i) {
                row[i + 1] = row[i] + block_weight[b * c + i] * kernel[std::abs(clip.start + i - centre)];
            }
        }
    }
    gaussian_table.resize(static_cast<std::size_t>(n) * n);
    for (int centre = 0; centre < n; ++centre) {
        for (int o = 0; o < n; ++o) {
            gaussian_table[static_cast<std::size_t>(centre) * n + o] =
                static_cast<float>(resized_gaussian(centre, o, 0, c - 1));
        }
    }
}

double perception_tables::resized_gaussian(int centre, int o, int lo, int hi) const {
    const int lower = resize_floor[o];
    const int upper = std::min(lower + 1, clip.size - 1);
    auto value = [&](int i) { return i < lo || i > hi ? 0.0 : kernel[std::abs(clip.start + i - centre)]; };
    return value(lower) * (1 - resize_weight[o]) + value(upper) * resize_weight[o];
}

perception::perception(params p) : perception(std::make_shared<const perception_tables>(p)) {}

perception::perception(std::shared_ptr<const perception_tables> tables) : t_(std::move(tables)) {}

void perception::look(const scene& s) {
    const mapping map(s, t_->p);
    view_.points.clear();
    for (const auto& v : s.neighbours) {
        if (in_view(v, s.center, t_->p.vicinity)) {
            view_.points.push_back({map.q(v.x), map.r(v.y), t_->p.neighbour_amplitude});
        }
    }
    for (const auto& v : s.points_of_interest) {
        if (in_view(v, s.center, t_->p.vicinity)) {
            view_.points.push_back({map.q(v.x), map.r(v.y), t_->p.poi_amplitude});
        }
    }
    // Cells q < q_min, q > q_max, r < r_min, r > r_max are walls; in clip coordinates:
    const int last = t_->clip.size - 1;
    view_.q_lo = std::max(map.q(s.space.x_min) - t_->clip.start, 0);
    view_.q_hi = std::min(map.q(s.space.x_max) - t_->clip.start, last);
    view_.r_lo = std::max(map.r(s.space.y_min) - t_->clip.start, 0);
    view_.r_hi = std::min(map.r(s.space.y_max) - t_->clip.start, last);
    view_.walls = view_.q_lo > 0 || view_.q_hi < last || view_.r_lo > 0 || view_.r_hi < last;
}

std::array<double, 3> perception_tables::block_sums(const double* row, int lo, int hi) const {
    const int c1 = clip.size + 1;
    std::array<double, 3> out{};
    if (lo <= hi) {
        for (int b = 0; b < 3; ++b) {
            out[b] = row[b * c1 + hi + 1] - row[b * c1 + lo];
        }
    }
    return out;
}

pooled perception::pool_view() const {
    pooled g{};
    for (const auto& pt : view_.points) {
        const auto col = t_->block_sums(t_->prefix_of(pt.q), view_.q_lo, view_.q_hi);
        const auto row = t_->block_sums(t_->prefix_of(pt.r), view_.r_lo, view_.r_hi);
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                g[pooled_index(i, j)] += pt.amplitude * row[i] * col[j];
            }
        }
    }
    if (view_.walls) {
        // Kept apart from the gaussians: wall * (1 - mask_x (x) mask_y) is exactly 0 inside the arena.
        const auto col = t_->block_sums(t_->mask_prefix.data(), view_.q_lo, view_.q_hi);
        const auto row = t_->block_sums(t_->mask_prefix.data(), view_.r_lo, view_.r_hi);
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                g[pooled_index(i, j)] += t_->p.wall_value * (t_->block * t_->block - row[i] * col[j]);
            }
        }
    }
    if (t_->p.pooling == reward::avg) {
        for (double& v : g) {
            v /= t_->block * t_->block;
        }
    }
    return g;
}

void perception_tables::gaussian_vector(int centre, int lo, int hi, float scale, float* out) const {
    const int n = p.size;
    const float* unmasked = gaussian_table.data() + static_cast<std::size_t>(centre) * n;
    for (int o = 0; o < n; ++o) {
        out[o] = scale * unmasked[o];
    }
    if (lo == 0 && hi == clip.size - 1) {
        return;
    }
    for (int o = 0; o < n; ++o) {  // outputs that read a cell beyond a wall
        const int lower = resize_floor[o];
        if (lower < lo || std::min(lower + 1, clip.size - 1) > hi) {
            out[o] = scale * static_cast<float>(resized_gaussian(centre, o, lo, hi));
        }
    }
}

void perception_tables::mask_vector(int lo, int hi, float* out) const {
    for (int o = 0; o < p.size; ++o) {
        const int lower = resize_floor[o];
        const int upper = std::min(lower + 1, clip.size - 1);
        const double a = lower < lo || lower > hi ? 0.0 : 1.0;
        const double b = upper < lo || upper > hi ? 0.0 : 1.0;
        out[o] = static_cast<float>(a * (1 - resize_weight[o]) + b * resize_weight[o]);
    }
}

namespace {
using float8 = float __attribute__((vector_size(32)));
}  // namespace

// AVX2 where the CPU has it, chosen at load time; ThreadSanitizer builds go without (the dispatcher runs
// before the sanitizer starts and crashes the program).
#ifdef MAF_NO_TARGET_CLONES
#define MAF_AVX2_CLONES
#else
#define MAF_AVX2_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#endif

namespace {

/// `W` chunks of eight columns from column `c` on, every row: each chunk's sum stays in a register across all the
/// terms, and the terms' row values are read once per row for the W chunks (W independent sums, so no chain of
/// dependent additions). Each element sums the same terms in the same order as one chunk at a time would.
template <int W>
[[gnu::always_inline]] inline void outer_block(float* out, const float* rows, const float* cols, int terms, int n,
                                               int padded, int c, float wall, const float* wall_rows,
                                               const float* wall_cols) {
    float8 wc[W];
    for (std::ptrdiff_t j = 0; j < W; ++j) {
        std::memcpy(&wc[j], wall_cols + c + 8 * j, sizeof(float8));
    }
    for (int r = 0; r < n; ++r) {
        float8 a[W];
        for (std::ptrdiff_t j = 0; j < W; ++j) {
            a[j] = wall * (1.0F - wall_rows[r] * wc[j]);
        }
        for (int k = 0; k < terms; ++k) {
            const float value = rows[static_cast<std::ptrdiff_t>(k) * n + r];
            const float* col = cols + static_cast<std::ptrdiff_t>(k) * padded + c;
            for (std::ptrdiff_t j = 0; j < W; ++j) {
                float8 x;
                std::memcpy(&x, col + 8 * j, sizeof x);
                a[j] += value * x;
            }
        }
        float* row = out + static_cast<std::ptrdiff_t>(r) * n + c;
        for (std::ptrdiff_t j = 0; j < W; ++j) {
            if (c + 8 * (j + 1) <= n) {
                std::memcpy(row + 8 * j, &a[j], sizeof a[j]);
            } else {
                for (std::ptrdiff_t lane = 0; lane < n - c - 8 * j; ++lane) {
                    row[8 * j + lane] = a[j][lane];
                }
            }
        }
    }
}

}  // namespace

// The wall part starts the sum and is exactly 0 inside the arena, so no gaussian tail is lost to
// cancellation. Four chunks of eight columns at a time stay in registers across all terms; compiled for AVX2 where
// the CPU has it.
MAF_AVX2_CLONES void kernels::outer_products(float* out, const float* rows, const float* cols, int terms, int n,
                                             int padded, float wall, const float* wall_rows, const float* wall_cols) {
    int c = 0;
    for (; c + 32 <= padded; c += 32) {
        outer_block<4>(out, rows, cols, terms, n, padded, c, wall, wall_rows, wall_cols);
    }
    switch ((padded - c) / 8) {
        case 3:
            outer_block<3>(out, rows, cols, terms, n, padded, c, wall, wall_rows, wall_cols);
            break;
        case 2:
            outer_block<2>(out, rows, cols, terms, n, padded, c, wall, wall_rows, wall_cols);
            break;
        case 1:
            outer_block<1>(out, rows, cols, terms, n, padded, c, wall, wall_rows, wall_cols);
            break;
        default:
            break;
    }
}

pooled perception::field(const scene& s, std::span<float> out) {
    const int n = t_->p.size;
    if (out.size() != static_cast<std::size_t>(n) * n) {
        throw std::invalid_argument("field buffer has the wrong size");
    }
    look(s);
    const auto terms = static_cast<int>(view_.points.size());
    const int padded = (n + 7) / 8 * 8;
    cols_.assign(static_cast<std::size_t>(terms + 1) * padded, 0.0F);  // the last one holds the wall columns
    rows_.resize(static_cast<std::size_t>(terms + 1) * n);
    float* wall_cols = cols_.data() + static_cast<std::size_t>(terms) * padded;
    float* wall_rows = rows_.data() + static_cast<std::size_t>(terms) * n;
    t_->mask_vector(view_.q_lo, view_.q_hi, wall_cols);
    t_->mask_vector(view_.r_lo, view_.r_hi, wall_rows);
    for (int k = 0; k < terms; ++k) {
        const auto& pt = view_.points[k];
        t_->gaussian_vector(pt.q, view_.q_lo, view_.q_hi, 1.0F, cols_.data() + static_cast<std::size_t>(k) * padded);
        t_->gaussian_vector(pt.r, view_.r_lo, view_.r_hi, static_cast<float>(pt.amplitude),
                            rows_.data() + static_cast<std::size_t>(k) * n);
    }
    kernels::outer_products(out.data(), rows_.data(), cols_.data(), terms, n, padded,
                            static_cast<float>(t_->p.wall_value), wall_rows, wall_cols);
    const bool separable = t_->p.pooling == reward::sum || t_->p.pooling == reward::avg;
    return separable ? pool_view() : pool<float>(out, n, t_->p.pooling);
}

pooled perception::pool_only(const scene& s) {
    if (t_->p.pooling == reward::min || t_->p.pooling == reward::max) {
        dense_.resize(static_cast<std::size_t>(t_->p.size) * t_->p.size);
        return field(s, dense_);
    }
    look(s);
    return pool_view();
}

}  // namespace maf::field
