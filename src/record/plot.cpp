#include "record/plot.hpp"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <set>
#include <stdexcept>

#include <fmt/format.h>

#include "colour.hpp"
#include "figure_files.hpp"
#include "record/field_png.hpp"

namespace maf::record {

namespace {

using nlohmann::json;

using surface_ptr = std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)>;
using context_ptr = std::unique_ptr<cairo_t, decltype(&cairo_destroy)>;

constexpr int width = 1200;
constexpr int height = 900;
constexpr std::size_t legend_rows = 32;  // beyond this the legend says how many more

double nice_step(double span) {
    const double raw = span / 8;
    const double p = std::pow(10, std::floor(std::log10(raw)));
    for (const double f : {1.0, 2.0, 5.0, 10.0}) {
        if (f * p >= raw) {
            return f * p;
        }
    }
    return 10 * p;
}

void text(cairo_t* c, double x, double y, const std::string& s, double align_x, double align_y) {
    cairo_text_extents_t e;
    cairo_text_extents(c, s.c_str(), &e);
    cairo_move_to(c, x - align_x * e.width - e.x_bearing, y + align_y * e.height);
    cairo_show_text(c, s.c_str());
}

/// What the figure of trajectories shows, gathered in two passes over the records (the extent, then the
/// paths). What is drawn is kept, not what is read: a point of interest per pixel it covers, and of each path
/// the points a pixel or more apart on the page, so memory follows the picture, not the run.
struct trajectory_figure {
    swarm::limits b;  ///< the extent in metres
    double scale = 1;
    double ox = 0;
    double oy = 0;
    [[nodiscard]] double sx(double x) const { return ox + (x - b.x_min) * scale; }
    [[nodiscard]] double sy(double y) const { return oy - (y - b.y_min) * scale; }
    [[nodiscard]] std::pair<long, long> pixel(const swarm::vec2& p) const {
        return {std::lround(sx(p.x)), std::lround(sy(p.y))};
    }
    std::set<std::pair<long, long>> poi;          ///< page pixels
    std::vector<std::vector<swarm::vec2>> paths;  ///< by agent, in metres
    double z_spread = 0;                          ///< the highest height recorded less the lowest (m)
};

constexpr std::size_t max_svg_agents = 10000;
constexpr double left = 90;
constexpr double top = 60;
constexpr double right = 240;  // the legend
constexpr double bottom = 80;

trajectory_figure gather_trajectories(const recording& r) {
    trajectory_figure fig;
    // The extent: the walls when known, else what was visited, with a margin.
    constexpr double inf = std::numeric_limits<double>::infinity();
    swarm::limits b{inf, -inf, inf, -inf};
    const auto grow = [&](const swarm::vec2& p) {
        b = {std::min(b.x_min, p.x), std::max(b.x_max, p.x), std::min(b.y_min, p.y), std::max(b.y_max, p.y)};
    };
    if (r.limits) {
        grow({r.limits->x_min, r.limits->y_min});
        grow({r.limits->x_max, r.limits->y_max});
    }
    double z_low = inf;
    double z_high = -inf;
    for_each_frame(r, [&](const frame& f) {
        for (const auto& s : f.samples) {
            grow(s.position);
            z_low = std::min(z_low, s.z);
            z_high = std::max(z_high, s.z);
        }
    });
    fig.z_spread = z_high > z_low ? z_high - z_low : 0.0;
    if (!std::isfinite(b.x_max - b.x_min) || !std::isfinite(b.y_max - b.y_min)) {
        b = {-1, 1, -1, 1};  // nothing visited, or an extent beyond doubles: the readers refuse what is not finite
    }
    const double pad = 0.05 * std::max(b.x_max - b.x_min, b.y_max - b.y_min) + 1e-3;
    fig.b = {b.x_min - pad, b.x_max + pad, b.y_min - pad, b.y_max + pad};
    b = fig.b;
    const double w = width - left - right;
    const double h = height - top - bottom;
    fig.scale = std::min(w / (b.x_max - b.x_min), h / (b.y_max - b.y_min));  // equal aspect
    fig.ox = left + (w - fig.scale * (b.x_max - b.x_min)) / 2;
    fig.oy = top + (h + fig.scale * (b.y_max - b.y_min)) / 2;

    points_reader poi(r);
    while (auto points = poi.next()) {
        for (const auto& p : points->second) {
            fig.poi.insert(fig.pixel(p));
        }
    }
    fig.paths.resize(r.ids.size());
    for_each_frame(r, [&](const frame& f) {
        for (const auto& s : f.samples) {
            auto& path = fig.paths[s.agent];
            if (path.size() < 2 || fig.pixel(path.back()) != fig.pixel(s.position)) {
                path.push_back(s.position);
            } else {
                path.back() = s.position;  // the end stays where the agent ended
            }
        }
    });
    return fig;
}

void draw_trajectories(cairo_t* c, const recording& r, const trajectory_figure& fig) {
    cairo_set_source_rgb(c, 1, 1, 1);
    cairo_paint(c);
    const auto& b = fig.b;
    const double scale = fig.scale;
    const auto sx = [&](double x) { return fig.sx(x); };
    const auto sy = [&](double y) { return fig.sy(y); };

    cairo_select_font_face(c, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(c, 15);
    const double step = nice_step(std::max(b.x_max - b.x_min, b.y_max - b.y_min));
    cairo_set_line_width(c, 1);
    for (auto k = static_cast<long>(std::ceil(b.x_min / step)); static_cast<double>(k) * step <= b.x_max + 1e-9; ++k) {
        const double x = static_cast<double>(k) * step;
        cairo_set_source_rgb(c, 0.9, 0.9, 0.9);
        cairo_move_to(c, sx(x), sy(b.y_min));
        cairo_line_to(c, sx(x), sy(b.y_max));
        cairo_stroke(c);
        cairo_set_source_rgb(c, 0.2, 0.2, 0.2);
        text(c, sx(x), sy(b.y_min) + 8, fmt::format("{:g}", x), 0.5, 1);
    }
    for (auto k = static_cast<long>(std::ceil(b.y_min / step)); static_cast<double>(k) * step <= b.y_max + 1e-9; ++k) {
        const double y = static_cast<double>(k) * step;
        cairo_set_source_rgb(c, 0.9, 0.9, 0.9);
        cairo_move_to(c, sx(b.x_min), sy(y));
        cairo_line_to(c, sx(b.x_max), sy(y));
        cairo_stroke(c);
        cairo_set_source_rgb(c, 0.2, 0.2, 0.2);
        text(c, sx(b.x_min) - 8, sy(y), fmt::format("{:g}", y), 1, 0.5);
    }
    cairo_set_source_rgb(c, 0.2, 0.2, 0.2);
    cairo_rectangle(c, sx(b.x_min), sy(b.y_max), (b.x_max - b.x_min) * scale, (b.y_max - b.y_min) * scale);
    cairo_stroke(c);
    cairo_set_font_size(c, 17);
    text(c, (sx(b.x_min) + sx(b.x_max)) / 2, sy(b.y_min) + 45, "x (m), +x FRONT", 0.5, 1);
    cairo_save(c);
    cairo_translate(c, sx(b.x_min) - 55, (sy(b.y_min) + sy(b.y_max)) / 2);
    cairo_rotate(c, -M_PI / 2);
    text(c, 0, 0, "y (m), +y LEFT", 0.5, 0.5);
    cairo_restore(c);
    cairo_set_font_size(c, 19);
    text(c, left, 30, fmt::format("{}: trajectories", r.experiment), 0, 0.5);

    if (r.limits) {
        cairo_set_source_rgb(c, 0.1, 0.1, 0.1);
        cairo_set_line_width(c, 2.5);
        cairo_rectangle(c, sx(r.limits->x_min), sy(r.limits->y_max), (r.limits->x_max - r.limits->x_min) * scale,
                        (r.limits->y_max - r.limits->y_min) * scale);
        cairo_stroke(c);
    }
    cairo_set_source_rgba(c, 1.0, 0.6, 0.0, 0.12);  // points of interest, faint, wherever they were
    for (const auto& [x, y] : fig.poi) {
        cairo_new_path(c);
        cairo_arc(c, static_cast<double>(x), static_cast<double>(y), 3, 0, 2 * M_PI);
        cairo_fill(c);
    }

    const auto& paths = fig.paths;
    const double line = r.ids.size() > 50 ? 1.0 : 2.2;
    for (std::size_t i = 0; i < paths.size(); ++i) {
        if (paths[i].empty()) {
            continue;
        }
        const rgb col = agent_colour(i);
        cairo_set_source_rgb(c, col.r, col.g, col.b);
        cairo_set_line_width(c, line);
        cairo_set_line_join(c, CAIRO_LINE_JOIN_ROUND);
        cairo_move_to(c, sx(paths[i].front().x), sy(paths[i].front().y));
        for (const auto& p : paths[i]) {
            cairo_line_to(c, sx(p.x), sy(p.y));
        }
        cairo_stroke(c);
        cairo_new_path(c);
        cairo_arc(c, sx(paths[i].front().x), sy(paths[i].front().y), 6, 0, 2 * M_PI);  // start: a ring
        cairo_set_line_width(c, 2.5);
        cairo_stroke(c);
        cairo_rectangle(c, sx(paths[i].back().x) - 5, sy(paths[i].back().y) - 5, 10, 10);  // end: a square
        cairo_fill(c);
    }

    // The legend: one entry per agent (up to legend_rows), then the markers.
    const double lx = width - right + 25;
    double ly = top + 10;
    cairo_set_font_size(c, 15);
    for (std::size_t i = 0; i < r.ids.size() && i < legend_rows; ++i, ly += 22) {
        const rgb col = agent_colour(i);
        cairo_set_source_rgb(c, col.r, col.g, col.b);
        cairo_rectangle(c, lx, ly - 6, 28, 12);
        cairo_fill(c);
        cairo_set_source_rgb(c, 0.1, 0.1, 0.1);
        text(c, lx + 36, ly, r.ids[i], 0, 0.4);
    }
    cairo_set_source_rgb(c, 0.1, 0.1, 0.1);
    if (r.ids.size() > legend_rows) {
        text(c, lx, ly, fmt::format("and {} more", r.ids.size() - legend_rows), 0, 0.4);
        ly += 22;
    }
    ly += 12;
    cairo_set_line_width(c, 2);
    cairo_new_path(c);  // show_text leaves a current point that an arc would join
    cairo_arc(c, lx + 14, ly, 6, 0, 2 * M_PI);
    cairo_stroke(c);
    text(c, lx + 36, ly, "start", 0, 0.4);
    ly += 22;
    cairo_rectangle(c, lx + 9, ly - 5, 10, 10);
    cairo_fill(c);
    text(c, lx + 36, ly, "end", 0, 0.4);
    ly += 22;
    cairo_set_source_rgba(c, 1.0, 0.6, 0.0, 0.5);
    cairo_new_path(c);
    cairo_arc(c, lx + 14, ly, 4, 0, 2 * M_PI);
    cairo_fill(c);
    cairo_set_source_rgb(c, 0.1, 0.1, 0.1);
    text(c, lx + 36, ly, "points of interest", 0, 0.4);
}

/// A white image of w x h with `title` at (x, y) in dark sans-serif of `size` points; the font stays selected.
struct page {
    surface_ptr surface;
    context_ptr context;
};
page titled_page(int w, int h, const std::string& title, double size, double x, double y) {
    page p{surface_ptr(cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h), cairo_surface_destroy),
           context_ptr(nullptr, cairo_destroy)};
    p.context.reset(cairo_create(p.surface.get()));
    cairo_t* c = p.context.get();
    cairo_set_source_rgb(c, 1, 1, 1);
    cairo_paint(c);
    cairo_select_font_face(c, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_source_rgb(c, 0.1, 0.1, 0.1);
    cairo_set_font_size(c, size);
    text(c, x, y, title, 0, 0.5);
    return p;
}

/// The 3D paths of a run, in metres, by agent.
std::vector<std::vector<swarm::vec3>> paths_3d(const recording& r) {
    std::vector<std::vector<swarm::vec3>> paths(r.ids.size());
    // At most 200,000 points in all: every k-th frame, and the last.
    const std::size_t every = std::max<std::size_t>(1, r.frame_count * r.ids.size() / 200000);
    std::size_t n = 0;
    for_each_frame(r, [&](const frame& f) {
        const bool kept = n++ % every == 0 || n == r.frame_count;
        if (!kept) {
            return;
        }
        for (const auto& s : f.samples) {
            paths[s.agent].push_back({s.position.x, s.position.y, s.z});
        }
    });
    return paths;
}

/// One view of the 3D paths in the box (x0, y0, w, h): `project` maps metres to the view's plane (right, up),
/// fitted with equal aspect. `axes` names the plane's axes ("x", "z"), to print their extent; empty: none.
template <class Project>
void draw_view(cairo_t* c, const std::vector<std::vector<swarm::vec3>>& paths, const std::string& title,
               const std::pair<std::string, std::string>& axes, double x0, double y0, double w, double h,
               Project project) {
    constexpr double inf = std::numeric_limits<double>::infinity();
    double u0 = inf;
    double u1 = -inf;
    double v0 = inf;
    double v1 = -inf;
    for (const auto& path : paths) {
        for (const auto& p : path) {
            const auto [u, v] = project(p);
            u0 = std::min(u0, u);
            u1 = std::max(u1, u);
            v0 = std::min(v0, v);
            v1 = std::max(v1, v);
        }
    }
    const double pad = 0.05 * std::max(u1 - u0, v1 - v0) + 1e-3;
    const double scale = std::min((w - 20) / (u1 - u0 + 2 * pad), (h - 40) / (v1 - v0 + 2 * pad));
    const double cx = x0 + w / 2 - scale * (u0 + u1) / 2;
    const double cy = y0 + 30 + (h - 40) / 2 + scale * (v0 + v1) / 2;
    cairo_set_source_rgb(c, 0.85, 0.85, 0.85);
    cairo_set_line_width(c, 1);
    cairo_rectangle(c, x0, y0, w, h);
    cairo_stroke(c);
    cairo_set_source_rgb(c, 0.1, 0.1, 0.1);
    cairo_set_font_size(c, 15);
    text(c, x0 + 10, y0 + 16, title, 0, 0.5);
    if (!axes.first.empty()) {
        cairo_set_font_size(c, 13);
        text(c, x0 + 10, y0 + h - 12,
             fmt::format("{} {:.2f} to {:.2f} m, {} {:.2f} to {:.2f} m", axes.first, u0, u1, axes.second, v0, v1), 0,
             0.5);
    }
    for (std::size_t i = 0; i < paths.size(); ++i) {
        if (paths[i].empty()) {
            continue;
        }
        const rgb col = agent_colour(i);
        cairo_set_source_rgb(c, col.r, col.g, col.b);
        cairo_set_line_width(c, 1.5);
        cairo_new_path(c);
        for (const auto& p : paths[i]) {
            const auto [u, v] = project(p);
            cairo_line_to(c, cx + u * scale, cy - v * scale);
        }
        cairo_stroke(c);
        const auto [u, v] = project(paths[i].back());
        cairo_rectangle(c, cx + u * scale - 4, cy - v * scale - 4, 8, 8);  // where it ended
        cairo_fill(c);
    }
}

/// trajectories_3d.png: an isometric view and the three projections (top x-y, front x-z, side y-z).
void write_trajectories_3d(const recording& r, const std::vector<std::vector<swarm::vec3>>& paths,
                           const std::filesystem::path& file) {
    const page p = titled_page(width, height, fmt::format("{}: 3D trajectories", r.experiment), 20, 30, 25);
    cairo_t* c = p.context.get();
    // The agents' colours along the top, as many as fit; a square marks where each ended.
    cairo_set_font_size(c, 13);
    double lx = width / 2.0;
    for (std::size_t i = 0; i < r.ids.size() && lx < width - 80; ++i) {
        const rgb col = agent_colour(i);
        cairo_set_source_rgb(c, col.r, col.g, col.b);
        cairo_rectangle(c, lx, 20, 18, 10);
        cairo_fill(c);
        cairo_set_source_rgb(c, 0.1, 0.1, 0.1);
        text(c, lx + 22, 25, r.ids[i], 0, 0.5);
        lx += 40 + 8.0 * static_cast<double>(r.ids[i].size());
    }
    const double w = (width - 90) / 2.0;
    const double h = (height - 90) / 2.0;
    const double cos30 = std::sqrt(3.0) / 2;
    using uv = std::pair<double, double>;
    draw_view(c, paths, "isometric (squares: where each ended)", {}, 30, 50, w, h, [&](const swarm::vec3& q) {
        return uv{(q.x - q.y) * cos30, (q.x + q.y) * 0.5 + q.z};
    });
    draw_view(c, paths, "top (x right, y up)", {"x", "y"}, 60 + w, 50, w, h, [](const swarm::vec3& q) {
        return uv{q.x, q.y};
    });
    draw_view(c, paths, "front (x right, z up)", {"x", "z"}, 30, 70 + h, w, h, [](const swarm::vec3& q) {
        return uv{q.x, q.z};
    });
    draw_view(c, paths, "side (y right, z up)", {"y", "z"}, 60 + w, 70 + h, w, h, [](const swarm::vec3& q) {
        return uv{q.y, q.z};
    });
    write_png(p.surface.get(), file);
}

/// Up to twelve of an agent's fields, evenly spread over the run, each with its time and action.
void write_field_sheet(const field_record& f, const std::string& agent, const std::filesystem::path& file) {
    constexpr std::size_t most = 12;
    constexpr int columns = 4;
    constexpr int tile = 240;
    constexpr int gap = 50;
    const std::size_t frames = f.times.size();
    const std::size_t shown = std::min(most, frames);
    const int rows = static_cast<int>((shown + columns - 1) / columns);
    const page p = titled_page(columns * (tile + gap) + gap, rows * (tile + gap) + 2 * gap,
                               fmt::format("fields of agent {} (+x right, +y up; dark low, yellow high)", agent), 18,
                               gap, gap * 0.6);
    cairo_t* c = p.context.get();
    cairo_set_font_size(c, 14);
    for (std::size_t s = 0; s < shown; ++s) {
        const std::size_t k = shown == 1 ? 0 : s * (frames - 1) / (shown - 1);
        int n = 0;
        std::vector<float> data;
        try {
            data = read_npy_frame(f.npy, k, n);
        } catch (const std::out_of_range&) {
            continue;  // a killed run: the csv has a row more than the npy a frame
        }
        const std::size_t column = s % columns;
        const std::size_t row = s / columns;
        const double x = gap + static_cast<double>(column) * (tile + gap);
        const double y = 1.2 * gap + static_cast<double>(row) * (tile + gap);
        draw_field_heatmap(c, x, y, tile, data, n);
        cairo_set_source_rgb(c, 1, 1, 1);
        cairo_set_line_width(c, 1);
        for (int g = 1; g < 3; ++g) {
            cairo_move_to(c, x + g * tile / 3.0, y);
            cairo_line_to(c, x + g * tile / 3.0, y + tile);
            cairo_move_to(c, x, y + g * tile / 3.0);
            cairo_line_to(c, x + tile, y + tile * g / 3.0);
        }
        cairo_stroke(c);
        cairo_set_source_rgb(c, 0.1, 0.1, 0.1);
        text(c, x, y + tile + 20, fmt::format("t = {:.1f} s   {}", f.times[k], f.actions[k]), 0, 0.5);
    }
    write_png(p.surface.get(), file);
}

/// One panel of write_line_charts, in the rectangle (x0, y0, w, h).
void draw_panel(cairo_t* c, const series& s, double x0, double y0, double w, double h, std::size_t colour) {
    constexpr double inf = std::numeric_limits<double>::infinity();
    double x_lo = inf;
    double x_hi = -inf;
    double y_lo = inf;
    double y_hi = -inf;
    const bool ranges = s.low.size() == s.x.size() && s.high.size() == s.x.size() && !s.x.empty();
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
            x_lo = std::min(x_lo, s.x[i]);
            x_hi = std::max(x_hi, s.x[i]);
            y_lo = std::min({y_lo, s.y[i], ranges ? s.low[i] : s.y[i]});
            y_hi = std::max({y_hi, s.y[i], ranges ? s.high[i] : s.y[i]});
        }
    }
    cairo_set_source_rgb(c, 0.1, 0.1, 0.1);
    cairo_set_font_size(c, 16);
    text(c, x0, y0 - 10, s.name, 0, 0);
    cairo_set_line_width(c, 1);
    cairo_rectangle(c, x0, y0, w, h);
    cairo_stroke(c);
    if (!std::isfinite(x_lo)) {
        text(c, x0 + w / 2, y0 + h / 2, "no data", 0.5, 0.5);
        return;
    }
    if (x_hi - x_lo < 1e-12) {
        x_lo -= 0.5;
        x_hi += 0.5;
    }
    if (y_hi - y_lo < 1e-12) {
        y_lo -= 0.5;
        y_hi += 0.5;
    }
    const auto px = [&](double x) { return x0 + (x - x_lo) / (x_hi - x_lo) * w; };
    const auto py = [&](double y) { return y0 + h - (y - y_lo) / (y_hi - y_lo) * h; };
    cairo_set_font_size(c, 12);
    const double ys = nice_step(y_hi - y_lo);
    const auto y_first = static_cast<long>(std::ceil(y_lo / ys));
    for (long k = y_first; static_cast<double>(k) * ys <= y_hi + 1e-9; ++k) {
        const double v = static_cast<double>(k) * ys;
        cairo_set_source_rgb(c, 0.9, 0.9, 0.9);
        cairo_move_to(c, x0, py(v));
        cairo_line_to(c, x0 + w, py(v));
        cairo_stroke(c);
        cairo_set_source_rgb(c, 0.3, 0.3, 0.3);
        text(c, x0 - 6, py(v), fmt::format("{:g}", v), 1, 0.4);
    }
    const double xs = nice_step(x_hi - x_lo);
    for (auto k = static_cast<long>(std::ceil(x_lo / xs)); static_cast<double>(k) * xs <= x_hi + 1e-9; ++k) {
        const double v = static_cast<double>(k) * xs;
        text(c, px(v), y0 + h + 16, fmt::format("{:g}", v), 0.5, 0.5);
    }
    const auto rgb = agent_colour(colour);
    cairo_set_source_rgb(c, rgb.r, rgb.g, rgb.b);
    cairo_set_line_width(c, 2);
    bool started = false;
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
            continue;
        }
        if (started) {
            cairo_line_to(c, px(s.x[i]), py(s.y[i]));
        } else {
            cairo_move_to(c, px(s.x[i]), py(s.y[i]));
            started = true;
        }
    }
    cairo_stroke(c);
    for (std::size_t i = 0; ranges && i < s.x.size(); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
            continue;
        }
        cairo_set_line_width(c, 1.5);
        cairo_move_to(c, px(s.x[i]), py(s.low[i]));
        cairo_line_to(c, px(s.x[i]), py(s.high[i]));
        for (const double end : {s.low[i], s.high[i]}) {
            cairo_move_to(c, px(s.x[i]) - 5, py(end));
            cairo_line_to(c, px(s.x[i]) + 5, py(end));
        }
        cairo_stroke(c);
        cairo_arc(c, px(s.x[i]), py(s.y[i]), 4, 0, 2 * M_PI);
        cairo_fill(c);
    }
}

}  // namespace

void write_line_charts(const std::filesystem::path& file, const std::string& title, const std::string& x_label,
                       const std::vector<series>& lines) {
    constexpr int panel_h = 220;
    constexpr int margin = 80;
    const int h = margin + static_cast<int>(std::max<std::size_t>(lines.size(), 1)) * (panel_h + margin);
    const page p = titled_page(width, h, title, 20, margin, margin * 0.4);
    cairo_t* c = p.context.get();
    for (std::size_t i = 0; i < lines.size(); ++i) {
        const double y0 = margin + static_cast<double>(i) * (panel_h + margin);
        draw_panel(c, lines[i], margin, y0, width - 2 * margin, panel_h, i);
        cairo_set_source_rgb(c, 0.3, 0.3, 0.3);
        cairo_set_font_size(c, 13);
        text(c, width - margin, y0 + panel_h + 34, x_label, 1, 0.5);
    }
    write_png(p.surface.get(), file);
}

void write_trajectories_png(const recording& r, const trajectory_figure& fig, const std::filesystem::path& file) {
    const surface_ptr surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height), cairo_surface_destroy);
    const context_ptr c(cairo_create(surface.get()), cairo_destroy);
    draw_trajectories(c.get(), r, fig);
    write_png(surface.get(), file);
}

void write_trajectories(const recording& r, const std::filesystem::path& file) {
    write_trajectories_png(r, gather_trajectories(r), file);
}

json plot_run(const recording& r, const std::filesystem::path& out) {
    std::filesystem::create_directories(out);
    json files = json::array();
    const trajectory_figure fig = gather_trajectories(r);
    write_trajectories_png(r, fig, out / "trajectories.png");
    files.push_back((out / "trajectories.png").string());
    if (fig.z_spread > 0.01) {  // a run whose drones changed height
        write_trajectories_3d(r, paths_3d(r), out / "trajectories_3d.png");
        files.push_back((out / "trajectories_3d.png").string());
    }
    json skipped = json::array();
    const auto svg = out / "trajectories.svg";
    if (r.ids.size() > max_svg_agents) {
        // An SVG holds every path and marker, and cairo keeps the whole document until it is written: 2 million
        // agents took 7.2 GB, then failed. The PNG shows them.
        skipped.push_back({{"file", svg.string()},
                           {"reason", fmt::format("{} agents: an SVG is written for at most {}; trajectories.png "
                                                  "shows them",
                                                  r.ids.size(), max_svg_agents)}});
    } else {
        svg_file document(svg, width, height);
        {
            const context_ptr c(cairo_create(document.surface()), cairo_destroy);
            draw_trajectories(c.get(), r, fig);
        }
        document.write();
        files.push_back(svg.string());
    }
    for (const auto& [agent, f] : r.fields) {
        if (f.times.empty()) {
            continue;
        }
        const auto sheet = out / fmt::format("fields_{}.png", file_stem(agent));
        try {
            write_field_sheet(f, agent, sheet);
            files.push_back(sheet.string());
        } catch (const std::runtime_error& e) {  // one bad .npy costs its own figure only
            skipped.push_back({{"file", f.npy.string()}, {"reason", e.what()}});
        }
    }
    json legend = json::array();
    for (std::size_t i = 0; i < r.ids.size() && i < legend_rows; ++i) {
        legend.push_back({{"agent", r.ids[i]}, {"colour", hex(agent_colour(i))}});
    }
    return {{"files", files}, {"width", width}, {"height", height}, {"legend", legend}, {"skipped", skipped}};
}

}  // namespace maf::record
