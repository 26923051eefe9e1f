#include "maf/record_file.hpp"

#include "maf/errors.hpp"

#include <cerrno>
#include <cstring>
#include <utility>

#include <fcntl.h>
#include <unistd.h>

#include <fmt/format.h>

namespace maf {

namespace {

/// Writes every byte at `offset` (pwrite may write fewer than asked); 0 or the errno that stopped it.
int write_all(int fd, std::string_view bytes, std::uint64_t offset) {
    while (!bytes.empty()) {
        const auto n = ::pwrite(fd, bytes.data(), bytes.size(), static_cast<off_t>(offset));
        if (n < 0) {
            if (errno == EINTR) {
                continue;
            }
            return errno;
        }
        if (n == 0) {
            return ENOSPC;
        }
        bytes.remove_prefix(static_cast<std::size_t>(n));
        offset += static_cast<std::uint64_t>(n);
    }
    return 0;
}

}  // namespace

record_file::record_file(std::filesystem::path file) : path_(std::move(file)) {
    // Never through a symbolic link at the name: one planted in an output folder would take the record to its
    // target (maf plot --out wrote through one). Whole-file records replace the link itself (write_record).
    fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd_ < 0) {
        const int error = errno;
        fail(error == ELOOP ? "a symbolic link is in the way of" : "cannot create", error);
    }
}

record_file::record_file(record_file&& other) noexcept
    : path_(std::move(other.path_)), fd_(std::exchange(other.fd_, -1)), size_(other.size_) {}

record_file& record_file::operator=(record_file&& other) noexcept {
    if (this != &other) {
        if (fd_ >= 0) {
            ::close(fd_);
        }
        path_ = std::move(other.path_);
        fd_ = std::exchange(other.fd_, -1);
        size_ = other.size_;
    }
    return *this;
}

record_file::~record_file() {
    if (fd_ >= 0) {
        ::close(fd_);
    }
}

void record_file::append(std::string_view bytes) {
    if (const int error = write_all(fd_, bytes, size_); error != 0) {
        // Whatever part of the bytes landed is cut off again: readers see whole records only.
        static_cast<void>(::ftruncate(fd_, static_cast<off_t>(size_)));
        fail("cannot write", error);
    }
    size_ += bytes.size();
}

void record_file::overwrite(std::uint64_t offset, std::string_view bytes) {
    if (const int error = write_all(fd_, bytes, offset); error != 0) {
        fail("cannot write", error);
    }
}

void record_file::truncate(std::uint64_t size) {
    if (::ftruncate(fd_, static_cast<off_t>(size)) != 0) {
        fail("cannot cut back", errno);
    }
    size_ = size;
}

void record_file::reserve(std::uint64_t bytes) {
    // Allocated past the end, the file's size unchanged: readers see only what was written. A file system
    // that cannot reserve (EOPNOTSUPP) is written without.
    if (::fallocate(fd_, FALLOC_FL_KEEP_SIZE, static_cast<off_t>(size_), static_cast<off_t>(bytes)) != 0 &&
        errno != EOPNOTSUPP) {
        fail("cannot reserve space in", errno);
    }
}

void record_file::replace(std::string_view bytes) {
    if (bytes.size() > size_) {
        reserve(bytes.size() - size_);  // the room first: a failed write must not leave half of each version
    }
    overwrite(0, bytes);
    truncate(bytes.size());
}

void record_file::fail(std::string_view what, int error) const {
    throw record_error(fmt::format("{} {}: {}", what, path_.string(), errno_text(error)));
}

void write_record(const std::filesystem::path& file, std::string_view bytes) {
    // Beside it, then renamed over it: a failed write (a full disk) keeps what the file held before.
    auto partial = file;
    partial += ".partial";
    std::error_code failed;
    try {
        record_file(partial).append(bytes);  // throws naming the file and the reason
        std::filesystem::rename(partial, file, failed);
    } catch (const record_error&) {
        std::filesystem::remove(partial, failed);
        throw;
    }
    if (failed) {
        const std::string why = failed.message();
        std::filesystem::remove(partial, failed);
        throw record_error(fmt::format("cannot write {}: {}", file.string(), why));
    }
}

}  // namespace maf
