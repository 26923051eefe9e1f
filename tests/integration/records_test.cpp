// Records when the disk fills or the root is killed: the run stops naming the file, what was written stays
// readable by pandas and numpy, and summary.json says that the run did not finish as planned.

#include <gtest/gtest.h>

#include <csignal>
#include <fstream>

#include <sys/mount.h>

#include "support.hpp"

namespace maf::test {
namespace {

/// A tmpfs of `size` mounted on a fresh directory, unmounted at the end of the test.
class small_disk {
public:
    explicit small_disk(const std::string& size) {
        mounted_ = ::mount("tmpfs", dir_.path().c_str(), "tmpfs", 0, ("size=" + size).c_str()) == 0;
    }
    small_disk(const small_disk&) = delete;
    small_disk& operator=(const small_disk&) = delete;
    ~small_disk() {
        if (mounted_) {
            ::umount2(dir_.path().c_str(), MNT_DETACH);
        }
    }
    [[nodiscard]] bool mounted() const noexcept { return mounted_; }
    [[nodiscard]] const std::filesystem::path& path() const noexcept { return dir_.path(); }

private:
    temp_dir dir_;
    bool mounted_ = false;
};

/// Runs a Python script with Debian's python3 (numpy, pandas) on `args`; its output, or the failure.
std::string python(const std::string& script, const std::filesystem::path& arg) {
    const temp_dir dir;
    const auto file = dir.path() / "check.py";
    std::ofstream(file) << script;
    child_process p({"/usr/bin/python3", file.string(), arg.string()});
    const int status = p.wait();
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << p.err();
    return p.out();
}

TEST(records_on_failure, a_full_disk_stops_the_run_naming_the_file_and_keeps_whole_records) {
    const small_disk disk("2m");
    if (!disk.mounted()) {
        GTEST_SKIP() << "cannot mount a tmpfs here (needs root): " << std::strerror(errno);
    }
    // Five agents' 84x84 fields at 10 Hz write 1.4 MB a second: 2 MB is full within two seconds of 150.
    const auto run = disk.path() / "run";
    const auto r =
        run_maf({"run", "experiments/circle_around_center_fields.json", "--out", run.string(), "--log-level", "warn"},
                source_dir());
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(run.string() + "/"), std::string::npos) << "the error names the file: " << r.err;

    const json summary = json::parse(read_file(run / "summary.json"));
    EXPECT_TRUE(summary["finished"].get<bool>());
    EXPECT_TRUE(summary["failed"].get<bool>());
    EXPECT_NE(summary["reason"].get<std::string>().find("No space left on device"), std::string::npos) << summary;
    EXPECT_FALSE(summary["components"].empty());

    // Whole rows only (pandas would fill a cut row with NaN), and each .npy holds its index's frames.
    const auto checked = python(R"(import glob, os, sys
import numpy as np, pandas as pd
run = sys.argv[1]
p = pd.read_csv(os.path.join(run, "positions.csv"))
assert len(p) > 0 and not p.isna().any().any(), p.tail()
assert open(os.path.join(run, "positions.csv"), "rb").read().endswith(b"\n")
for csv in sorted(glob.glob(os.path.join(run, "fields", "*.csv"))):
    index = pd.read_csv(csv)
    frames = np.load(csv[:-4] + ".npy")
    assert frames.shape[0] == len(index), (csv, frames.shape, len(index))
    assert list(index["frame"]) == list(range(len(index))), csv
print(len(p["time_s"].unique()))
)",
                                run);
    EXPECT_GT(std::stoi(checked), 1) << "some ticks were recorded before the disk filled";

    const auto m = run_maf({"metrics", run.string()});
    EXPECT_EQ(m.exit_code, 0) << m.err;
    EXPECT_NE(m.err.find("incomplete"), std::string::npos) << m.err;
    EXPECT_NE(json::parse(m.out)["incomplete"].get<std::string>().find("No space left"), std::string::npos);
}

TEST(records_on_failure, a_killed_run_says_it_did_not_finish_and_its_records_read_back) {
    const temp_dir dir;
    const auto run = dir.path() / "run";
    child_process p({maf_binary().string(), "run", "experiments/circle_around_center.json", "--clock", "realtime",
                     "--duration", "60", "--out", run.string()},
                    source_dir());
    const auto positions = run / "positions.csv";
    ASSERT_TRUE(eventually(
        [&] {
            // The file exists a moment before its header is in it.
            return std::filesystem::exists(positions) && std::filesystem::file_size(positions) > 30 &&
                   csv_rows(positions, "time_s,agent_id,x,y,z,action").size() > 10;
        },
        std::chrono::seconds(30)));
    p.signal(SIGKILL);
    p.wait();
    const json summary = json::parse(read_file(run / "summary.json"));
    EXPECT_FALSE(summary["finished"].get<bool>()) << summary;
    const auto m = run_maf({"metrics", run.string()});
    EXPECT_EQ(m.exit_code, 0) << m.err;
    EXPECT_NE(m.err.find("has not finished"), std::string::npos) << m.err;
    EXPECT_GT(json::parse(m.out)["steps"].get<int>(), 1);
}

}  // namespace
}  // namespace maf::test
