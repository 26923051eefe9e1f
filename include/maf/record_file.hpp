#pragma once
// A record file that a full disk cannot corrupt silently: every write is checked, and a write that fails is
// undone, so that the file ends with its last whole record and the run stops naming the file.

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string_view>

namespace maf {

/// A record that could not be written: what() names the file and the system's reason (a full disk, a quota).
class record_error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A file of records written at its end (CSV rows, .npy frames). `append` writes all its bytes or none: when
/// the system refuses some, the file is cut back to where the call started and record_error is thrown. Each
/// call hands its bytes to the kernel, so a process that is killed later loses nothing it appended.
class record_file {
public:
    /// Creates `file`, or empties it. Throws record_error when it cannot.
    explicit record_file(std::filesystem::path file);
    record_file(record_file&& other) noexcept;
    record_file& operator=(record_file&& other) noexcept;
    record_file(const record_file&) = delete;
    record_file& operator=(const record_file&) = delete;
    ~record_file();

    void append(std::string_view bytes);
    /// Rewrites bytes the file already holds (a header) in place.
    void overwrite(std::uint64_t offset, std::string_view bytes);
    /// Keeps the first `size` bytes.
    void truncate(std::uint64_t size);
    /// Makes sure `bytes` more can be written later whatever else fills the disk (fallocate, the file's size
    /// unchanged).
    void reserve(std::uint64_t bytes);
    /// Makes `bytes` the whole file, or leaves the file as it was when there is no room for them.
    void replace(std::string_view bytes);

    [[nodiscard]] std::uint64_t size() const noexcept { return size_; }
    [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }

private:
    [[noreturn]] void fail(std::string_view what, int error) const;
    std::filesystem::path path_;
    int fd_ = -1;
    std::uint64_t size_ = 0;
};

/// Writes `file` whole (config.json, a model), or throws record_error and leaves it as it was.
void write_record(const std::filesystem::path& file, std::string_view bytes);

}  // namespace maf
