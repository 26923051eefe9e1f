#pragma once
// The figures' files: drawn in memory and written whole, beside their name and renamed over it, as every
// record is. So a figure never goes through a symbolic link planted at its name (cairo's own writers open the
// name and follow it), and a full disk leaves the file that was there.

#include <cairo.h>

#include <filesystem>
#include <memory>
#include <string>

namespace maf::record {

/// Writes `surface` to `file` as a PNG; throws record_error naming the file.
void write_png(cairo_surface_t* surface, const std::filesystem::path& file);

/// An SVG document of `width` x `height` points drawn into memory; `write` finishes it and writes `file`.
class svg_file {
public:
    svg_file(std::filesystem::path file, double width, double height);
    svg_file(const svg_file&) = delete;
    svg_file& operator=(const svg_file&) = delete;
    ~svg_file();
    [[nodiscard]] cairo_surface_t* surface() const noexcept { return surface_; }
    /// Finishes the document and writes it whole; throws record_error naming the file.
    void write();

private:
    std::filesystem::path file_;
    std::string bytes_;
    cairo_surface_t* surface_;
};

}  // namespace maf::record
