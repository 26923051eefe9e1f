// Determinism where the docs promise it: a sharded virtual-clock run whose drones publish their 84 x 84 fields
// (the default) records what one process records, rerun after rerun. Issue 31's probe found two of three such
// runs differing (a shard's large publishes were still arriving when the others read them past the barrier).

#include <gtest/gtest.h>

#include <algorithm>

#include "support.hpp"

namespace maf::test {
namespace {

TEST(determinism, shards_that_publish_full_fields_record_what_one_process_records_ten_times_over) {
    redis_server server;
    temp_dir dir;
    json config = json::parse(read_file(source_dir() / "experiments" / "swarm_20.json"));
    config["agents"][0]["count"] = 40;  // the probe's repro: 40 drones, 4 shards, seed 3
    config["run"]["seed"] = 3;
    const auto run = [&](const std::string& name, const json& c) {
        const auto out = dir.path() / name;
        const auto r =
            run_maf({"run", dir.write_json(name + ".json", c).string(), "--duration", "1", "--out", out.string()});
        EXPECT_EQ(r.exit_code, 0) << name << ": " << r.err;
        return read_file(out / "positions.csv");
    };
    const auto one = run("one", config);
    // 1 s: the probe's runs differed from t = 0.4 s on
    ASSERT_GT(std::count(one.begin(), one.end(), '\n'), 40 * 9) << "every drone at every tick";
    config["communicators"] =
        json::array({{{"class_name", "RedisCommunicator"}, {"params", {{"config", {{"port", server.port()}}}}}}});
    config["agents"][0]["worker"] = "Process";
    config["agents"][0]["processes"] = 4;
    for (int i = 0; i < 10; ++i) {
        EXPECT_TRUE(run("shards-" + std::to_string(i), config) == one)
            << "rerun " << i << " of the shards differs from one process";
    }
    EXPECT_EQ(server.key_count(), 0);
}

}  // namespace
}  // namespace maf::test
