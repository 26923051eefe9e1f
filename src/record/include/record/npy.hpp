#pragma once
// An appendable .npy file of float32 frames, readable by numpy.load at any moment: the header's frame
// count is rewritten after every frame, in a header of fixed size.

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <span>
#include <vector>

namespace maf {

class npy_writer {
public:
    /// A file of shape (frames, shape...) float32; `frame_shape` is e.g. {84, 84}.
    npy_writer(const std::filesystem::path& file, std::vector<std::size_t> frame_shape);
    void append(std::span<const float> frame);
    [[nodiscard]] std::uint64_t frames() const noexcept { return frames_; }

private:
    void write_header();
    std::fstream out_;
    std::vector<std::size_t> shape_;
    std::size_t frame_size_;
    std::uint64_t frames_ = 0;
};

}  // namespace maf
