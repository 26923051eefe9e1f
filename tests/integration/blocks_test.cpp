// The swarm kernel's blocks (docs/kernel.md) against the reference path, each copy a component of its own
// (`"blocks": false`): the same records byte for byte, every drone in the summary, and a failure that names its drone.

#include <gtest/gtest.h>

#include <map>

#include "support.hpp"

namespace maf::test {
namespace {

/// Every record file of a run, by its path in the run directory: all but the config, the log and the summary,
/// which hold the setting itself and timings.
std::map<std::string, std::string> records_in(const std::filesystem::path& run) {
    std::map<std::string, std::string> out;
    for (const auto& f : std::filesystem::recursive_directory_iterator(run)) {
        const auto name = std::filesystem::relative(f.path(), run).string();
        if (f.is_regular_file() && name != "config.json" && name != "maf.log" && name != "summary.json") {
            out[name] = read_file(f.path());
        }
    }
    return out;
}

/// `config` run for `seconds` with blocks on or off, from `cwd`; the run's directory.
std::filesystem::path run_with(temp_dir& dir, const std::string& name, json config, bool blocks, double seconds,
                               const std::filesystem::path& cwd = {}) {
    config["run"]["blocks"] = blocks;
    const auto out = dir.path() / name;
    const auto r = run_maf({"run", dir.write_json(name + ".json", config).string(), "--clock", "virtual", "--duration",
                            std::to_string(seconds), "--out", out.string()},
                           cwd);
    EXPECT_EQ(r.exit_code, 0) << name << ": " << r.err;
    return out;
}

/// The components of a run's summary and their steps.
std::map<std::string, std::uint64_t> steps_in(const std::filesystem::path& run) {
    std::map<std::string, std::uint64_t> out;
    const json summary = json::parse(read_file(run / "summary.json"));
    for (const auto& c : summary.at("components")) {
        out[c["component"].get<std::string>()] = c["steps"].get<std::uint64_t>();
    }
    return out;
}

void expect_same_records(const std::filesystem::path& blocks, const std::filesystem::path& reference,
                         const std::string& what) {
    const auto a = records_in(blocks);
    const auto b = records_in(reference);
    ASSERT_FALSE(b.empty()) << what;
    ASSERT_GT(read_file(reference / "positions.csv").size(), 100U) << what << ": positions recorded";
    for (const auto& [file, bytes] : b) {
        ASSERT_TRUE(a.contains(file)) << what << ": " << file << " missing from the block run";
        EXPECT_TRUE(a.at(file) == bytes) << what << ": " << file << " differs between blocks and one component each";
    }
    EXPECT_EQ(a.size(), b.size()) << what;
    EXPECT_EQ(steps_in(blocks), steps_in(reference)) << what << ": every drone listed with its steps";
}

TEST(blocks, the_shipped_swarms_record_in_blocks_what_they_record_one_component_per_drone) {
    temp_dir dir;
    // swarm_20 (fields recorded) and swarm_10k (10,000 drones with fields, 15 ticks), the shipped entries with a count.
    for (const auto& [file, seconds] :
         std::vector<std::pair<std::string, double>>{{"swarm_20.json", 10}, {"swarm_10k.json", 1.5}}) {
        const json config = json::parse(read_file(source_dir() / "experiments" / file));
        const auto blocks = run_with(dir, file + ".blocks", config, true, seconds, source_dir());
        const auto reference = run_with(dir, file + ".reference", config, false, seconds, source_dir());
        expect_same_records(blocks, reference, file);
    }
}

TEST(blocks, a_3d_swarm_records_in_blocks_what_it_records_one_component_per_drone) {
    // The helix's world with its six drones as one entry of 300 VirtualDrone3D (two ranges of a block).
    temp_dir dir;
    json config = json::parse(read_file(source_dir() / "experiments" / "helix_3d.json"));
    json drones = config["agents"][0];
    drones["count"] = 300;
    drones["params"]["config"]["agent_id"] = "a{i}";
    drones["params"]["config"]["initial_position"] = {
        {"uniform", {{"x_min", -1.5}, {"x_max", 1.5}, {"y_min", -1.5}, {"y_max", 1.5}, {"min_separation", 0.1}}},
        {"z", 0.7}};
    config["agents"] = json::array({drones});
    expect_same_records(run_with(dir, "blocks", config, true, 5), run_with(dir, "reference", config, false, 5),
                        "300 VirtualDrone3D");
}

TEST(blocks, fields_published_and_logged_are_the_same_from_blocks) {
    // 600 drones (three ranges of a block) publishing their fields, two of them logged frame by frame.
    temp_dir dir;
    json config = json::parse(read_file(source_dir() / "experiments" / "swarm_20.json"));
    config["agents"][0]["count"] = 600;
    config["agents"][0]["params"]["config"]["field_size"] = 21;
    config["agents"][0]["params"]["config"]["publish_field"] = true;
    config["agents"][0]["params"]["config"]["initial_position"]["uniform"]["min_separation"] = 0.1;
    config["log_handlers"].push_back(
        {{"class_name", "FieldStateLogger"}, {"params", {{"config", {{"agent_id", "d1"}}}}}});
    config["log_handlers"].push_back(
        {{"class_name", "FieldStateLogger"}, {"params", {{"config", {{"agent_id", "d599"}}}}}});
    const auto blocks = run_with(dir, "blocks", config, true, 2);
    const auto reference = run_with(dir, "reference", config, false, 2);
    expect_same_records(blocks, reference, "600 drones publishing fields");
    EXPECT_TRUE(std::filesystem::exists(blocks / "fields"));
}

TEST(blocks, a_drone_that_throws_in_a_block_fails_the_run_naming_it_and_the_records_hold_every_row) {
    temp_dir dir;
    json config = json::parse(read_file(source_dir() / "experiments" / "swarm_20.json"));
    config["plugins"] = json::array({MAF_TEST_COMPONENTS});
    config["agents"][0]["params"]["controller"] = {{"class_name", "FailingController"},
                                                   {"params", {{"config", {{"fail_at", 30}}}}}};
    config["run"]["blocks"] = true;
    const auto out = dir.path() / "run";
    const auto r = run_maf({"run", dir.write_json("failing.json", config).string(), "--clock", "virtual", "--duration",
                            "10", "--out", out.string()});
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("controller crashed"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("(VirtualDrone2D \"d"), std::string::npos) << "names the drone: " << r.err;
    // 29 predictions went well: the first tick and 28 more, each drone at every one of them.
    const auto rows = csv_rows(out / "positions.csv", "time_s,agent_id,x,y,z,action");
    EXPECT_GE(rows.size(), 20U * 29);
}

TEST(blocks, in_real_time_every_drone_of_a_block_steps_and_is_reported) {
    temp_dir dir;
    json config = json::parse(read_file(source_dir() / "experiments" / "swarm_20.json"));
    config["run"]["clock"] = "realtime";
    config["run"]["duration"] = 1.5;
    const auto out = dir.path() / "run";
    const auto r = run_maf({"run", dir.write_json("realtime.json", config).string(), "--out", out.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto steps = steps_in(out);
    std::size_t drones = 0;
    for (const auto& [name, n] : steps) {
        if (name.find("VirtualDrone2D") != std::string::npos) {
            ++drones;
            EXPECT_GE(n, 10U) << name << " stepped at 10 Hz for 1.5 s";
        }
    }
    EXPECT_EQ(drones, 20U);
}

TEST(blocks, the_setting_must_be_a_boolean) {
    temp_dir dir;
    json config = json::parse(read_file(source_dir() / "experiments" / "swarm_20.json"));
    config["run"]["blocks"] = "yes";
    const auto r = run_maf({"validate", dir.write_json("bad.json", config).string()});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("run.blocks"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace maf::test
