// record_file: whole records or none, in place rewrites, and errors that name the file.

#include <gtest/gtest.h>

#include <fstream>

#include "maf/record_file.hpp"
#include "support.hpp"

namespace maf::test {
namespace {

TEST(record_file, appends_rewrites_and_cuts_back) {
    const temp_dir dir;
    const auto file = dir.path() / "r.csv";
    record_file f(file);
    f.append("a,b\n");
    f.append("1,2\n");
    f.overwrite(0, "A");
    EXPECT_EQ(read_file(file), "A,b\n1,2\n");
    EXPECT_EQ(f.size(), 8U);
    f.truncate(4);
    f.append("3,4\n");
    EXPECT_EQ(read_file(file), "A,b\n3,4\n");
    f.reserve(1 << 20);
    EXPECT_EQ(std::filesystem::file_size(file), 8U) << "a reservation does not show in the file";
    f.replace("{}\n");
    EXPECT_EQ(read_file(file), "{}\n");
}

TEST(record_file, a_write_the_device_refuses_names_the_file_and_its_reason) {
    record_file f("/dev/full");  // every write fails with ENOSPC, as on a full disk
    try {
        f.append("1,2\n");
        FAIL() << "the write succeeded";
    } catch (const record_error& e) {
        EXPECT_NE(std::string(e.what()).find("/dev/full"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("No space left on device"), std::string::npos) << e.what();
    }
    EXPECT_EQ(f.size(), 0U);
}

TEST(record_file, write_record_leaves_the_whole_file_or_an_error) {
    const temp_dir dir;
    write_record(dir.path() / "summary.json", "{}\n");
    EXPECT_EQ(read_file(dir.path() / "summary.json"), "{}\n");
    EXPECT_THROW(write_record(dir.path() / "missing" / "summary.json", "{}\n"), record_error);
}

TEST(record_file, a_symbolic_link_at_a_records_name_is_never_written_through) {
    const temp_dir dir;
    const auto target = dir.path() / "elsewhere.txt";
    std::ofstream(target) << "keep me";
    std::filesystem::create_symlink(target, dir.path() / "positions.csv");
    try {
        const record_file csv(dir.path() / "positions.csv");
        ADD_FAILURE() << "a record was opened through a symbolic link";
    } catch (const record_error& e) {
        EXPECT_NE(std::string(e.what()).find("a symbolic link is in the way of"), std::string::npos) << e.what();
    }
    std::filesystem::create_symlink(target, dir.path() / "summary.json");
    write_record(dir.path() / "summary.json", "{}\n");  // replaces the link, as the rename does
    EXPECT_FALSE(std::filesystem::is_symlink(dir.path() / "summary.json"));
    EXPECT_EQ(read_file(dir.path() / "summary.json"), "{}\n");
    EXPECT_EQ(read_file(target), "keep me");
}

}  // namespace
}  // namespace maf::test
