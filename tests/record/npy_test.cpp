// The .npy writer and reader: frames written are read back, and the header stays valid after each frame.

#include "record/npy.hpp"

#include <gtest/gtest.h>

#include <numeric>

#include <fmt/format.h>

#include "record/recording.hpp"
#include "support.hpp"

namespace maf {
namespace {

TEST(npy, frames_round_trip_and_the_header_counts_them) {
    const test::temp_dir dir;
    const auto file = dir.path() / "f.npy";
    std::vector<float> frame(16);
    {
        npy_writer w(file, {4, 4});
        for (int k = 0; k < 3; ++k) {
            std::iota(frame.begin(), frame.end(), static_cast<float>(100 * k) + 0.5F);
            w.append(frame);
            EXPECT_EQ(w.frames(), static_cast<std::uint64_t>(k + 1));
            const std::string header = test::read_file(file).substr(0, 128);
            EXPECT_NE(header.find(fmt::format("'shape': ({}, 4, 4)", k + 1)), std::string::npos) << header;
        }
    }
    const std::string bytes = test::read_file(file);
    EXPECT_EQ(bytes.substr(0, 6), "\x93NUMPY");
    EXPECT_NE(bytes.find("'descr': '<f4'"), std::string::npos);
    const std::size_t header_size = bytes.size() - 3 * 16 * sizeof(float);
    EXPECT_EQ(header_size % 64, 0U) << "numpy aligns the data to 64 bytes";
    EXPECT_EQ(bytes[header_size - 1], '\n');

    int n = 0;
    std::vector<float> expected(16);
    for (std::size_t k = 0; k < 3; ++k) {
        std::iota(expected.begin(), expected.end(), static_cast<float>(100 * k) + 0.5F);
        EXPECT_EQ(record::read_npy_frame(file, k, n), expected) << "frame " << k;
        EXPECT_EQ(n, 4);
    }
    EXPECT_THROW(static_cast<void>(record::read_npy_frame(file, 3, n)), std::out_of_range);
}

TEST(npy, a_3d_drones_cubes_are_read_by_their_central_plane) {
    const test::temp_dir dir;
    const auto file = dir.path() / "cube.npy";
    std::vector<float> cube(4 * 4 * 4);
    {
        npy_writer w(file, {4, 4, 4});
        for (int k = 0; k < 2; ++k) {
            std::iota(cube.begin(), cube.end(), static_cast<float>(1000 * k));
            w.append(cube);
        }
    }
    EXPECT_NE(test::read_file(file).substr(0, 128).find("'shape': (2, 4, 4, 4)"), std::string::npos);
    EXPECT_EQ(record::npy_frame_count(file), 2U);
    int n = 0;
    std::vector<float> plane(16);
    std::iota(plane.begin(), plane.end(), 1000.0F + 2 * 16);  // frame 1, plane z = 2
    EXPECT_EQ(record::read_npy_frame(file, 1, n), plane);
    EXPECT_EQ(n, 4);
    // Whole, for learning and the viewer's three slices.
    int dimensions = 0;
    std::iota(cube.begin(), cube.end(), 1000.0F);
    EXPECT_EQ(record::read_npy_volume(file, 1, n, dimensions), cube);
    EXPECT_EQ(dimensions, 3);
    EXPECT_THROW(static_cast<void>(record::read_npy_volume(file, 2, n, dimensions)), std::out_of_range);
}

}  // namespace
}  // namespace maf
