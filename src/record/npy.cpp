#include "record/npy.hpp"

#include <bit>
#include <stdexcept>

#include <fmt/format.h>

namespace maf {

namespace {
constexpr std::size_t header_size = 128;  // room for any frame count; a multiple of 64 as the format asks
}

npy_writer::npy_writer(const std::filesystem::path& file, std::vector<std::size_t> frame_shape)
    : out_(file), shape_(std::move(frame_shape)), frame_size_(1) {
    static_assert(std::endian::native == std::endian::little, "the header says little-endian floats");
    for (const auto d : shape_) {
        frame_size_ *= d;
    }
    out_.append(header());
}

std::string npy_writer::header() const {
    std::string shape = fmt::format("{}", frames_);
    for (const auto d : shape_) {
        shape += fmt::format(", {}", d);
    }
    std::string dict = fmt::format("{{'descr': '<f4', 'fortran_order': False, 'shape': ({}), }}", shape);
    const std::size_t preamble = 10;  // magic, version, header length
    dict.resize(header_size - preamble - 1, ' ');
    dict.push_back('\n');
    std::string header = "\x93NUMPY";
    header.push_back('\x01');
    header.push_back('\x00');
    const auto len = static_cast<std::uint16_t>(dict.size());
    header.push_back(static_cast<char>(len & 0xFFU));
    header.push_back(static_cast<char>(len >> 8U));
    header += dict;
    return header;
}

void npy_writer::append(std::span<const float> frame) {
    if (frame.size() != frame_size_) {
        throw std::invalid_argument(fmt::format("a frame has {} values, expected {}", frame.size(), frame_size_));
    }
    out_.append({reinterpret_cast<const char*>(frame.data()), frame.size_bytes()});
    ++frames_;
    out_.overwrite(0, header());  // after the data: a reader never sees a count of frames that are not there
}

void npy_writer::truncate(std::uint64_t frames) {
    frames_ = frames;
    out_.overwrite(0, header());
    out_.truncate(header_size + frames * frame_size_ * sizeof(float));
}

}  // namespace maf
