// `maf bench crazyflies`: its three real-time runs on virtual Crazyradios and the figures it reads back from
// their records. In the optimised build only (label scenario), as benchmarks are measured there.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "support.hpp"

namespace maf::test {
namespace {

using nlohmann::json;

TEST(bench_crazyflies, flies_its_three_runs_and_reports_each) {
    // The benchmark's own figures come from the runs' records: check they are there and say what happened.
    const auto bench = run_maf(
        {"bench", "crazyflies", "--drones", "4", "--radios", "2", "--seconds", "14"});  // unplugged at 7 s, in the air
    ASSERT_EQ(bench.exit_code, 0) << bench.err;
    const json b = json::parse(bench.out);
    for (const char* run : {"uncached", "cached"}) {
        const json& r = b.at(run);
        EXPECT_EQ(r["exit_status"], 0) << r.dump(2);
        EXPECT_EQ(r["never_airborne"], 0) << r.dump(2);
        EXPECT_EQ(r["landed"], 4) << r.dump(2);
        EXPECT_GT(r["all_airborne_s"].get<double>(), 4.5) << "the estimate's 5 s wait: " << r.dump(2);
        EXPECT_GT(r["setpoints_per_s"]["worst"].get<double>(), 10) << r.dump(2);
        EXPECT_GT(r["position_logs_per_s"]["worst"].get<double>(), 5) << r.dump(2);
        EXPECT_GT(r["landing_s"].get<double>(), 1.1) << "the high-level landing, 0.55 m at 0.5 m/s: " << r.dump(2);
        EXPECT_LT(r["landing_s"].get<double>(), 4) << "all down within 4 s of the stop: " << r.dump(2);
    }
    const json& u = b.at("radio_1_unplugged");
    EXPECT_EQ(u["exit_status"], 1) << u.dump(2);
    EXPECT_NE(u["reason"].get<std::string>().find("the Crazyradio is gone"), std::string::npos) << u.dump(2);
    EXPECT_EQ(u["landed"], 2) << "the two on radio 0: " << u.dump(2);
}

}  // namespace
}  // namespace maf::test
