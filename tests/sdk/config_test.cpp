#include "maf/config.hpp"

#include <gtest/gtest.h>

namespace maf {
namespace {

TEST(closest_match, suggests_a_likely_typo_and_nothing_for_unrelated_words) {
    const std::vector<std::string> known{"delay", "agent_id", "max_vel"};
    EXPECT_EQ(closest_match("dealy", known), "delay");
    EXPECT_EQ(closest_match("agentid", known), "agent_id");
    EXPECT_EQ(closest_match("Max_Vel", known), "max_vel");
    EXPECT_EQ(closest_match("colour", known), "");
}

TEST(config_reader, reads_typed_values_and_defaults) {
    const json j = {{"delay", 250}, {"name", "x"}, {"flag", true}, {"ratio", 0.5}, {"whole", 3.0}};
    config_reader r(j, "agents[0].params.config");
    EXPECT_EQ(r.positive("delay", 1000), 250);
    EXPECT_EQ(r.required<std::string>("name"), "x");
    EXPECT_TRUE(r.required<bool>("flag"));
    EXPECT_DOUBLE_EQ(r.optional<double>("ratio", 1.0), 0.5);
    EXPECT_EQ(r.required<int>("whole"), 3);
    EXPECT_EQ(r.optional<int>("absent", 7), 7);
    EXPECT_FALSE(r.maybe<int>("absent").has_value());
    EXPECT_NO_THROW(r.finish());
}

TEST(config_reader, errors_name_the_json_path) {
    const json j = {{"delay", "fast"}, {"count", 1.5}, {"period", -2}};
    config_reader r(j, "agents[2].params.config");
    try {
        static_cast<void>(r.required<double>("delay"));
        FAIL() << "no error";
    } catch (const config_error& e) {
        EXPECT_EQ(e.path(), "agents[2].params.config.delay");
        EXPECT_STREQ(e.what(), "agents[2].params.config.delay: expected a number, found string \"fast\"");
    }
    EXPECT_THROW(static_cast<void>(r.required<int>("count")), config_error);
    EXPECT_THROW(static_cast<void>(r.positive("period", 1)), config_error);
    try {
        static_cast<void>(r.required<std::string>("agent_id"));
        FAIL() << "no error";
    } catch (const config_error& e) {
        EXPECT_EQ(e.path(), "agents[2].params.config.agent_id");
        EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos);
    }
}

TEST(config_reader, finish_rejects_unknown_keys_in_nested_objects_with_a_suggestion) {
    const json j = {{"delay", 100}, {"initial_position", {{"x", 1}, {"yy", 2}}}};
    config_reader r(j, "agents[0].params.config");
    static_cast<void>(r.positive("delay", 1000));
    auto pos = r.object("initial_position");
    static_cast<void>(pos.optional<double>("x", 0));
    static_cast<void>(pos.optional<double>("y", 0));
    try {
        r.finish();
        FAIL() << "no error";
    } catch (const config_error& e) {
        EXPECT_EQ(e.path(), "agents[0].params.config.initial_position.yy");
        EXPECT_NE(std::string(e.what()).find("did you mean \"y\""), std::string::npos) << e.what();
    }
}

TEST(config_reader, a_misspelt_required_key_is_named_as_unknown_with_the_right_one) {
    // "required key is missing" sent users looking for a key they had written, misspelt.
    const json j = {{"target_positon", {{"x", 1}, {"y", 2}}}, {"tolerance", 0.2}};
    config_reader r(j, "agents[0].params.controller.params");
    static_cast<void>(r.positive("tolerance", 0.1));
    try {
        static_cast<void>(r.required<double>("target_position"));
        FAIL() << "no error";
    } catch (const config_error& e) {
        EXPECT_EQ(e.path(), "agents[0].params.controller.params.target_positon");
        EXPECT_NE(std::string(e.what()).find("unknown key \"target_positon\"; did you mean \"target_position\"?"),
                  std::string::npos)
            << e.what();
    }
    // A key that is asked for is not taken for a typo, and without a close one the key is missing.
    const json far = {{"tolerance", 0.2}, {"speed", 1}};
    config_reader f(far, "c");
    static_cast<void>(f.optional<double>("speed", 1));
    try {
        static_cast<void>(f.required<double>("speeds"));
        FAIL() << "no error";
    } catch (const config_error& e) {
        EXPECT_STREQ(e.what(), "c.speeds: required key is missing");
    }
}

TEST(config_reader, an_object_read_twice_knows_the_keys_of_both_reads) {
    const json j = {{"initial_position", {{"x", 1}, {"z", 2}}}};
    config_reader r(j, "");
    EXPECT_EQ(r.object("initial_position").optional<double>("x", 0), 1);
    EXPECT_EQ(r.object("initial_position").optional<double>("z", 0), 2);
    EXPECT_NO_THROW(r.finish());
}

TEST(config_reader, rejects_a_non_object) {
    const json j = json::array();
    EXPECT_THROW(config_reader(j, "run"), config_error);
    const json n = {{"pos", 3}};
    config_reader r(n, "");
    EXPECT_THROW(static_cast<void>(r.object("pos")), config_error);
}

TEST(config_reader, a_declared_reader_takes_reads_that_match_their_declaration_and_refuses_others) {
    const auto keys = std::make_shared<const config_keys>(config_keys{
        key_of<double>("max_vel", 0.35, "speed"),
        required_key<std::string>("agent_id", "id"),
        described_key("home", "{x, y}", "required", "where"),
        required_key<double>("home.x", "x"),
        described_key("seed", "a non-negative integer", "the run's", "seed"),
    });
    const json j = {{"agent_id", "a"}, {"home", {{"x", 1}}}, {"max_vel", 0.5}};
    const auto declared = [&] {
        auto r = std::make_unique<config_reader>(j, "agents[0].params.config");
        r->declare(keys, "Drone");
        return r;
    };
    auto ok = declared();
    EXPECT_EQ(ok->optional<double>("max_vel", 0.35), 0.5);
    EXPECT_EQ(ok->required<std::string>("agent_id"), "a");
    EXPECT_EQ(ok->object("home").required<double>("x"), 1);
    EXPECT_EQ(ok->optional<std::uint64_t>("seed", 7), 7U);  // a default the declaration only describes
    ok->finish();
    const auto refused = [&](const auto& read, const std::string& says) {
        auto r = declared();
        try {
            read(*r);
            ADD_FAILURE() << "accepted a read that " << says;
        } catch (const std::logic_error& e) {
            EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("Drone"), std::string::npos) << e.what();
        }
    };
    refused([](config_reader& r) { static_cast<void>(r.optional<double>("max_vell", 0.35)); }, "without declaring");
    refused([](config_reader& r) { static_cast<void>(r.optional<double>("max_vel", 0.4)); }, "with the default 0.4");
    refused([](config_reader& r) { static_cast<void>(r.optional<int>("max_vel", 0)); }, "as an integer");
    refused([](config_reader& r) { static_cast<void>(r.required<double>("max_vel")); }, "as required");
    refused([](config_reader& r) { static_cast<void>(r.optional<std::string>("agent_id", "")); },
            "declared as required");
    refused([](config_reader& r) { static_cast<void>(r.object("home").required<double>("y")); }, "\"home.y\"");
    // An unknown key in the file is the user's mistake, a config_error that says where all keys are listed.
    const json typo = {{"agent_id", "a"}, {"max_vl", 1}};
    config_reader r(typo, "agents[0].params.config");
    r.declare(keys, "Drone");
    static_cast<void>(r.required<std::string>("agent_id"));
    static_cast<void>(r.optional<double>("max_vel", 0.35));
    try {
        r.finish();
        ADD_FAILURE() << "max_vl accepted";
    } catch (const config_error& e) {
        EXPECT_NE(std::string(e.what()).find("did you mean \"max_vel\""), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("maf plugins --details Drone"), std::string::npos) << e.what();
    }
}

TEST(config_key, shows_defaults_as_a_reader_would_write_them) {
    EXPECT_EQ(key_of<double>("a", 100.0, "").shown, "100");
    EXPECT_EQ(key_of<double>("a", 0.35, "").shown, "0.35");
    EXPECT_EQ(key_of<std::string>("a", "sum", "").shown, "sum");
    EXPECT_EQ(key_of<bool>("a", false, "").shown, "false");
    EXPECT_EQ(key_of<unsigned>("a", 5U, "").type, "a non-negative integer");
    EXPECT_EQ(required_key<std::string>("a", "").shown, "required");
}

TEST(describe, says_type_and_value) {
    EXPECT_EQ(describe(json("a")), "string \"a\"");
    EXPECT_EQ(describe(json(3)), "number 3");
    EXPECT_EQ(describe(json::array({1, 2})), "an array of 2 elements");
    EXPECT_EQ(describe(json()), "null");
}

}  // namespace
}  // namespace maf
