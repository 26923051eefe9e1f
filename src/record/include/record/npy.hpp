#pragma once
// An appendable .npy file of float32 frames, readable by numpy.load at any moment: the header's frame
// count is rewritten after every frame, in a header of fixed size. A frame the disk has no room for is not
// counted, and the error names the file (maf/record_file.hpp).

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "maf/record_file.hpp"

namespace maf {

class npy_writer {
public:
    /// A file of shape (frames, shape...) float32; `frame_shape` is e.g. {84, 84}.
    npy_writer(const std::filesystem::path& file, std::vector<std::size_t> frame_shape);
    void append(std::span<const float> frame);
    /// Keeps the first `frames` frames.
    void truncate(std::uint64_t frames);
    [[nodiscard]] std::uint64_t frames() const noexcept { return frames_; }

private:
    [[nodiscard]] std::string header() const;
    record_file out_;
    std::vector<std::size_t> shape_;
    std::size_t frame_size_;
    std::uint64_t frames_ = 0;
};

}  // namespace maf
