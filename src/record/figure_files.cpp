#include "figure_files.hpp"

#include <cairo-svg.h>

#include <fmt/format.h>

#include "maf/record_file.hpp"

namespace maf::record {

namespace {

/// cairo's stream writer: appends to the std::string behind `closure`.
cairo_status_t append(void* closure, const unsigned char* data, unsigned int length) {
    static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
    return CAIRO_STATUS_SUCCESS;
}

void check(cairo_status_t status, const std::filesystem::path& file) {
    if (status != CAIRO_STATUS_SUCCESS) {
        throw record_error(fmt::format("cannot write {}: {}", file.string(), cairo_status_to_string(status)));
    }
}

}  // namespace

void write_png(cairo_surface_t* surface, const std::filesystem::path& file) {
    std::string bytes;
    check(cairo_surface_write_to_png_stream(surface, append, &bytes), file);
    write_record(file, bytes);
}

svg_file::svg_file(std::filesystem::path file, double width, double height)
    : file_(std::move(file)), surface_(cairo_svg_surface_create_for_stream(append, &bytes_, width, height)) {}

svg_file::~svg_file() {
    cairo_surface_destroy(surface_);
}

void svg_file::write() {
    cairo_surface_finish(surface_);
    check(cairo_surface_status(surface_), file_);
    write_record(file_, bytes_);
}

}  // namespace maf::record
