#include "record/field_png.hpp"

#include <cairo.h>

#include <algorithm>
#include <array>
#include <memory>
#include <stdexcept>

#include <fmt/format.h>

#include "colour.hpp"
#include "figure_files.hpp"

namespace maf::record {

void draw_field_heatmap(cairo_t* c, double x, double y, double side, std::span<const float> field, int size) {
    const auto [lo, hi] = std::minmax_element(field.begin(), field.end());
    const double range = std::max(1e-9, static_cast<double>(*hi - *lo));
    const double cell = side / size;
    for (int r = 0; r < size; ++r) {
        for (int q = 0; q < size; ++q) {
            const rgb v = viridis((field[static_cast<std::size_t>(r) * size + q] - *lo) / range);
            cairo_set_source_rgb(c, v.r, v.g, v.b);
            // Row 0 is the lowest y: drawn at the bottom, so +y points up and +x right.
            cairo_rectangle(c, x + q * cell, y + (size - 1 - r) * cell, cell + 0.5, cell + 0.5);
            cairo_fill(c);
        }
    }
}

void write_field_png(const std::filesystem::path& file, std::span<const float> field, int size,
                     const swarm::pooled& pooled, swarm::action action, std::string_view title) {
    constexpr int cell = 6;
    constexpr int margin = 40;
    const int side = size * cell;
    const int width = side + 2 * margin;
    const int height = side + 3 * margin;
    const std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
        cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height), cairo_surface_destroy);
    const std::unique_ptr<cairo_t, decltype(&cairo_destroy)> cr(cairo_create(surface.get()), cairo_destroy);
    cairo_t* c = cr.get();
    cairo_set_source_rgb(c, 1, 1, 1);
    cairo_paint(c);

    const auto [lo, hi] = std::minmax_element(field.begin(), field.end());
    draw_field_heatmap(c, margin, 2 * margin, side, field, size);
    const int block = size / 3;
    cairo_set_source_rgb(c, 1, 1, 1);
    cairo_set_line_width(c, 1.5);
    for (int k = 0; k <= 3; ++k) {
        cairo_move_to(c, margin + k * block * cell, 2 * margin);
        cairo_line_to(c, margin + k * block * cell, 2 * margin + side);
        cairo_move_to(c, margin, 2 * margin + side - k * block * cell);
        cairo_line_to(c, margin + side, 2 * margin + side - k * block * cell);
    }
    cairo_stroke(c);

    cairo_select_font_face(c, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    cairo_set_font_size(c, 13);
    const auto chosen = static_cast<std::size_t>(action);
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            const auto k = swarm::pooled_index(i, j);
            const std::string label = fmt::format("{:.3g}", pooled[k]);
            cairo_text_extents_t ext;
            cairo_text_extents(c, label.c_str(), &ext);
            const double x = margin + (j + 0.5) * block * cell - ext.width / 2;
            const double y = 2 * margin + side - (i + 0.5) * block * cell + ext.height / 2;
            cairo_set_source_rgb(c, 0, 0, 0);
            cairo_rectangle(c, x - 3, y - ext.height - 3, ext.width + 6, ext.height + 6);
            cairo_fill(c);
            cairo_set_source_rgb(c, k == chosen ? 1.0 : 0.9, k == chosen ? 0.3 : 0.9, k == chosen ? 0.3 : 0.9);
            cairo_move_to(c, x, y);
            cairo_show_text(c, label.c_str());
        }
    }
    cairo_set_source_rgb(c, 0, 0, 0);
    cairo_set_font_size(c, 15);
    cairo_move_to(c, margin, margin * 0.8);
    cairo_show_text(c, std::string(title).c_str());
    cairo_set_font_size(c, 13);
    cairo_move_to(c, margin, margin * 1.6);
    const std::string subtitle =
        fmt::format("action {}   range [{:.3g}, {:.3g}]   +x right, +y up", swarm::to_string(action), *lo, *hi);
    cairo_show_text(c, subtitle.c_str());
    cairo_move_to(c, margin, 2 * margin + side + margin * 0.7);
    cairo_show_text(c, "x: BACK ... FRONT");
    write_png(surface.get(), file);
}

}  // namespace maf::record
