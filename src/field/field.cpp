#include "field/field.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace maf::field {

namespace {

constexpr std::array<std::string_view, 9> action_names{"BACK_RIGHT", "RIGHT",     "FRONT_RIGHT", "BACK",      "STOP",
                                                       "FRONT",      "BACK_LEFT", "LEFT",        "FRONT_LEFT"};

/// Step 3: the cell of a coordinate; std::nearbyint rounds half to even in the default rounding mode.
int cell(double coordinate, double low, double span, int n) {
    const double index = std::nearbyint((coordinate - low) / span * (n - 1));
    return static_cast<int>(std::clamp(index, 0.0, static_cast<double>(n - 1)));
}

bool in_view(const vec2& v, const vec2& center, const vec2& vicinity) {
    return center.x - vicinity.x <= v.x && v.x <= center.x + vicinity.x && center.y - vicinity.y <= v.y &&
           v.y <= center.y + vicinity.y;
}

struct mapping {
    mapping(const scene& s, const params& p)
        : low_x(s.center.x - p.vicinity.x), low_y(s.center.y - p.vicinity.y), span_x(2 * p.vicinity.x),
          span_y(2 * p.vicinity.y), n(p.size) {}
    [[nodiscard]] int q(double x) const { return cell(x, low_x, span_x, n); }
    [[nodiscard]] int r(double y) const { return cell(y, low_y, span_y, n); }
    double low_x, low_y, span_x, span_y;
    int n;
};

/// Input coordinate of output index o in an aligned-corners resize from `in` to `out` cells.
std::pair<int, double> resize_source(int o, int in, int out) {
    const double position = static_cast<double>(o) * (in - 1) / (out - 1);
    const int lower = static_cast<int>(std::floor(position));
    if (lower >= in - 1) {
        return {in - 1, 0.0};
    }
    return {lower, position - lower};
}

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

std::string_view to_string(action a) noexcept { return action_names[static_cast<std::size_t>(a)]; }

std::optional<action> parse_action(std::string_view name) noexcept {
    for (std::size_t k = 0; k < action_names.size(); ++k) {
        if (action_names[k] == name) {
            return static_cast<action>(k);
        }
    }
    return std::nullopt;
}

vec2 direction(action a, bool normalise_diagonals) noexcept {
    const auto k = static_cast<int>(a);
    // Column j (k % 3) runs BACK, -, FRONT along x; row i (k / 3) runs RIGHT, -, LEFT along y.
    vec2 d{static_cast<double>(k % 3 - 1), static_cast<double>(k / 3 - 1)};
    if (normalise_diagonals && d.x != 0 && d.y != 0) {
        d.x /= std::sqrt(2.0);
        d.y /= std::sqrt(2.0);
    }
    return d;
}

std::optional<reward> parse_reward(std::string_view name) noexcept {
    if (name == "sum") {
        return reward::sum;
    }
    if (name == "avg") {
        return reward::avg;
    }
    if (name == "min") {
        return reward::min;
    }
    if (name == "max") {
        return reward::max;
    }
    return std::nullopt;
}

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
            double acc = r == reward::min ? INFINITY : r == reward::max ? -INFINITY : 0.0;
            for (int row = block * i; row < block * (i + 1); ++row) {
                for (int col = block * j; col < block * (j + 1); ++col) {
                    const double v = field[static_cast<std::size_t>(row) * size + col];
                    acc = r == reward::min ? std::min(acc, v) : r == reward::max ? std::max(acc, v) : acc + v;
                }
            }
            g[static_cast<std::size_t>(3 * i + j)] = r == reward::avg ? acc / (block * block) : acc;
        }
    }
    return g;
}

template pooled pool<float>(std::span<const float>, int, reward);
template pooled pool<double>(std::span<const double>, int, reward);

action decide(const pooled& g) noexcept {
    const double first = g[0];
    const bool flat = std::all_of(g.begin(), g.end(),
                                  [&](double v) { return std::abs(v - first) <= 1e-3 + 1e-5 * std::abs(first); });
    if (flat) {
        return action::stop;
    }
    // The first maximum; values within a part in a million of it count as equal, so that a tie in exact
    // arithmetic goes to the first cell whether the field was summed in float or in double.
    const double best = *std::max_element(g.begin(), g.end());
    const double tie = 1e-6 * std::max(1.0, std::abs(best));
    return static_cast<action>(std::find_if(g.begin(), g.end(), [&](double v) { return v >= best - tie; }) - g.begin());
}

perception::perception(params p) : p_(p), clip_(clip_of(p.size, p.clip_size_factor)) {
    check(p_);
    const int n = p_.size;
    resize_floor_.resize(n);
    resize_weight_.resize(n);
    for (int o = 0; o < n; ++o) {
        const auto [lower, weight] = resize_source(o, clip_.size, n);
        resize_floor_[o] = lower;
        resize_weight_[o] = weight;
    }
    clipped_.resize(clip_.size);
    col_mask_.resize(n);
    row_mask_.resize(n);
    wall_cols_.resize(n);
    wall_rows_.resize(n);
}

void perception::resize(std::span<const double> clipped, std::span<double> out) const {
    const int c = clip_.size;
    for (std::size_t o = 0; o < out.size(); ++o) {
        const int lower = resize_floor_[o];
        const int upper = std::min(lower + 1, c - 1);
        out[o] = clipped[lower] * (1 - resize_weight_[o]) + clipped[upper] * resize_weight_[o];
    }
}

void perception::add_gaussian(int qn, int rn, double amplitude) {
    const int n = p_.size;
    const std::size_t offset = static_cast<std::size_t>(terms_) * n;
    cols_.resize(offset + n);
    rows_.resize(offset + n);
    amplitude_.resize(terms_ + 1);
    const double scale = -1.0 / (2 * p_.sigma * p_.sigma);
    for (int i = 0; i < clip_.size; ++i) {
        const int q = clip_.start + i;
        clipped_[i] = std::exp((q - qn) * (q - qn) * scale) * col_mask_[q];
    }
    resize(clipped_, std::span(cols_).subspan(offset, n));
    for (int i = 0; i < clip_.size; ++i) {
        const int r = clip_.start + i;
        clipped_[i] = std::exp((r - rn) * (r - rn) * scale) * row_mask_[r];
    }
    resize(clipped_, std::span(rows_).subspan(offset, n));
    amplitude_[terms_] = amplitude;
    ++terms_;
}

void perception::build_terms(const scene& s) {
    const int n = p_.size;
    const mapping map(s, p_);
    const int q_min = map.q(s.space.x_min);
    const int q_max = map.q(s.space.x_max);
    const int r_min = map.r(s.space.y_min);
    const int r_max = map.r(s.space.y_max);
    bool walls_in_view = false;
    for (int i = 0; i < n; ++i) {
        col_mask_[i] = i < q_min || i > q_max ? 0.0 : 1.0;
        row_mask_[i] = i < r_min || i > r_max ? 0.0 : 1.0;
    }
    for (int i = clip_.start; i < clip_.start + clip_.size; ++i) {
        walls_in_view = walls_in_view || col_mask_[i] == 0.0 || row_mask_[i] == 0.0;
    }

    terms_ = 0;
    for (const auto& v : s.neighbours) {
        if (in_view(v, s.center, p_.vicinity)) {
            add_gaussian(map.q(v.x), map.r(v.y), p_.neighbour_amplitude);
        }
    }
    for (const auto& v : s.points_of_interest) {
        if (in_view(v, s.center, p_.vicinity)) {
            add_gaussian(map.q(v.x), map.r(v.y), p_.poi_amplitude);
        }
    }
    // The walls, wall * (1 - mask_x (x) mask_y) once resized, are kept apart from the gaussians: as two
    // rank-one terms they would cancel to zero inside the arena and take the gaussians' tails with them.
    walls_ = walls_in_view;
    if (walls_) {
        for (int i = 0; i < clip_.size; ++i) {
            clipped_[i] = col_mask_[clip_.start + i];
        }
        resize(clipped_, wall_cols_);
        for (int i = 0; i < clip_.size; ++i) {
            clipped_[i] = row_mask_[clip_.start + i];
        }
        resize(clipped_, wall_rows_);
    }
}

void perception::field(const scene& s, std::span<float> out) {
    const int n = p_.size;
    if (out.size() != static_cast<std::size_t>(n) * n) {
        throw std::invalid_argument("field buffer has the wrong size");
    }
    build_terms(s);
    colsf_.assign(cols_.begin(), cols_.begin() + static_cast<std::ptrdiff_t>(terms_) * n);
    rowsf_.resize(static_cast<std::size_t>(terms_) * n);
    for (int k = 0; k < terms_; ++k) {
        for (int r = 0; r < n; ++r) {
            rowsf_[static_cast<std::size_t>(k) * n + r] =
                static_cast<float>(amplitude_[k] * rows_[static_cast<std::size_t>(k) * n + r]);
        }
    }
    std::fill(out.begin(), out.end(), 0.0F);
    for (int r = 0; r < n; ++r) {
        float* row = out.data() + static_cast<std::size_t>(r) * n;
        if (walls_) {
            for (int q = 0; q < n; ++q) {
                row[q] = static_cast<float>(p_.wall_value * (1 - wall_rows_[r] * wall_cols_[q]));
            }
        }
        for (int k = 0; k < terms_; ++k) {
            const float w = rowsf_[static_cast<std::size_t>(k) * n + r];
            const float* col = colsf_.data() + static_cast<std::size_t>(k) * n;
            for (int q = 0; q < n; ++q) {
                row[q] += w * col[q];
            }
        }
    }
}

pooled perception::pool_only(const scene& s) {
    const int n = p_.size;
    if (p_.pooling == reward::min || p_.pooling == reward::max) {
        std::vector<float> f(static_cast<std::size_t>(n) * n);
        field(s, f);
        return pool<float>(f, n, p_.pooling);
    }
    build_terms(s);
    const int block = n / 3;
    pooled g{};
    for (int k = 0; k < terms_; ++k) {
        std::array<double, 3> col_sum{};
        std::array<double, 3> row_sum{};
        const double* col = cols_.data() + static_cast<std::size_t>(k) * n;
        const double* row = rows_.data() + static_cast<std::size_t>(k) * n;
        for (int b = 0; b < 3; ++b) {
            for (int i = block * b; i < block * (b + 1); ++i) {
                col_sum[b] += col[i];
                row_sum[b] += row[i];
            }
        }
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                g[static_cast<std::size_t>(3 * i + j)] += amplitude_[k] * row_sum[i] * col_sum[j];
            }
        }
    }
    if (walls_) {
        std::array<double, 3> col_sum{};
        std::array<double, 3> row_sum{};
        for (int b = 0; b < 3; ++b) {
            for (int i = block * b; i < block * (b + 1); ++i) {
                col_sum[b] += wall_cols_[i];
                row_sum[b] += wall_rows_[i];
            }
        }
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                g[static_cast<std::size_t>(3 * i + j)] += p_.wall_value * (block * block - row_sum[i] * col_sum[j]);
            }
        }
    }
    if (p_.pooling == reward::avg) {
        for (double& v : g) {
            v /= block * block;
        }
    }
    return g;
}

}  // namespace maf::field
