// One suite that every communicator passes, run against MemoryCommunicator and a real redis-server,
// then what is particular to each.

#include <hiredis/hiredis.h>

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>

#include <atomic>
#include <cstdlib>
#include <sstream>
#include <thread>

#include "comm/memory_communicator.hpp"
#include "comm/redis_communicator.hpp"
#include "runtime/cohort.hpp"
#include "support.hpp"

namespace maf {
namespace {

struct position {
    static constexpr std::string_view type_name = "test.Position";
    double x = 0;
    double y = 0;
    std::vector<float> field;
};
void to_json(json& j, const position& p) {
    j = json{{"x", p.x}, {"y", p.y}, {"field", p.field}};
}
void from_json(const json& j, position& p) {
    j.at("x").get_to(p.x);
    j.at("y").get_to(p.y);
    j.at("field").get_to(p.field);
}

struct label {
    static constexpr std::string_view type_name = "test.Label";
    std::string text;
};
void to_json(json& j, const label& l) {
    j = json{{"text", l.text}};
}
void from_json(const json& j, label& l) {
    j.at("text").get_to(l.text);
}

/// Makes communicators that share one backend (as components of one run do).
class backend {
public:
    virtual ~backend() = default;
    [[nodiscard]] virtual std::shared_ptr<communicator> make() = 0;
};

/// Components of one process share one instance.
class memory_backend final : public backend {
public:
    std::shared_ptr<communicator> make() override {
        if (!shared_) {
            const json empty = json::object();
            config_reader r(empty, "");
            shared_ = std::make_shared<memory_communicator>(r, communicator_options{"", nullptr});
        }
        return shared_;
    }

private:
    std::shared_ptr<communicator> shared_;
};

/// The test plugin's MinimalCommunicator: what docs/plugins.md asks of a communicator, and nothing more.
class plugin_backend final : public backend {
public:
    plugin_backend() { reg_.load_plugin(MAF_TEST_COMPONENTS); }
    std::shared_ptr<communicator> make() override {
        if (!shared_) {
            const json empty = json::object();
            config_reader r(empty, "");
            const auto* found = reg_.find(kind::communicator, "MinimalCommunicator");
            shared_ = std::get<communicator_factory>(found->factory)(r, communicator_options{"", nullptr});
        }
        return shared_;
    }

private:
    registry reg_;
    std::shared_ptr<communicator> shared_;  // destroyed before the registry that loaded its code
};

class redis_backend final : public backend {
public:
    explicit redis_backend(int port) : port_(port) {}
    std::shared_ptr<communicator> make() override {
        const json config = {{"host", "127.0.0.1"}, {"port", port_}, {"reconnect_timeout_s", 1}};
        config_reader r(config, "");
        auto c = std::make_shared<redis_communicator>(r, communicator_options{run_id_, nullptr});
        c->open();
        return c;
    }

private:
    int port_;
    std::string run_id_ = "conformance-" + std::to_string(::getpid()) + "-" + std::to_string(std::rand());
};

/// The shared redis-server of this test binary, started on first use on a free port.
test::redis_server& shared_redis() {
    static test::redis_server server;
    return server;
}

class conformance : public ::testing::TestWithParam<std::string> {
protected:
    void SetUp() override {
        if (GetParam() == "memory") {
            backend_ = std::make_unique<memory_backend>();
        } else if (GetParam() == "plugin") {
            backend_ = std::make_unique<plugin_backend>();
        } else {
            backend_ = std::make_unique<redis_backend>(shared_redis().port());
        }
    }
    std::unique_ptr<backend> backend_;
};

TEST_P(conformance, reads_back_what_was_published) {
    auto c = backend_->make();
    c->publish("agents", "b", position{1.5, -2, {0.25F, 1}});
    c->publish("agents", "a", position{3, 4, {}});
    const auto b = c->read<position>("agents", "b");
    ASSERT_TRUE(b);
    EXPECT_EQ(b->x, 1.5);
    EXPECT_EQ(b->y, -2);
    EXPECT_EQ(b->field, (std::vector<float>{0.25F, 1}));
    const auto all = c->read_all<position>("agents");
    ASSERT_EQ(all.size(), 2U);
    EXPECT_EQ(all[0].id, "a");  // ordered by id
    EXPECT_EQ(all[1].id, "b");
    EXPECT_EQ(all[0].state->x, 3);
}

TEST_P(conformance, keeps_the_latest_state_per_id) {
    auto c = backend_->make();
    for (int i = 0; i < 5; ++i) {
        c->publish("agents", "a", position{static_cast<double>(i), 0, {}});
    }
    EXPECT_EQ(c->read<position>("agents", "a")->x, 4);
    EXPECT_EQ(c->read_all<position>("agents").size(), 1U);
}

TEST_P(conformance, absent_states_read_as_null_and_empty) {
    auto c = backend_->make();
    EXPECT_EQ(c->read<position>("agents", "nobody"), nullptr);
    EXPECT_TRUE(c->read_all<position>("no-such-channel").empty());
}

TEST_P(conformance, channels_are_separate) {
    auto c = backend_->make();
    c->publish("agents", "x", position{1, 1, {}});
    c->publish("environments", "x", label{"world"});
    EXPECT_EQ(c->read<label>("environments", "x")->text, "world");
    EXPECT_EQ(c->read<position>("agents", "x")->x, 1);
}

TEST_P(conformance, reading_a_state_as_another_type_is_an_error) {
    auto c = backend_->make();
    c->publish("agents", "x", position{1, 1, {}});
    try {
        static_cast<void>(c->read<label>("agents", "x"));
        FAIL() << "no error";
    } catch (const communicator_error& e) {
        EXPECT_NE(std::string(e.what()).find("test.Position"), std::string::npos) << e.what();
    }
    EXPECT_THROW(static_cast<void>(c->read_all<label>("agents")), communicator_error);
}

TEST_P(conformance, the_stop_signal_reaches_every_participant) {
    auto a = backend_->make();
    auto b = backend_->make();
    EXPECT_FALSE(a->stop_requested());
    EXPECT_FALSE(b->stop_requested());
    b->request_stop("test");
    EXPECT_TRUE(a->stop_requested());
    EXPECT_TRUE(b->stop_requested());
}

TEST_P(conformance, concurrent_publishers_lose_nothing) {
    auto c = backend_->make();
    std::vector<std::thread> threads;
    for (int t = 0; t < 4; ++t) {
        threads.emplace_back([&, t] {
            for (int i = 0; i < 100; ++i) {
                c->publish("agents", std::to_string(t * 1000 + i), position{static_cast<double>(i), 0, {}});
                static_cast<void>(c->read_all<position>("agents"));
            }
        });
    }
    for (auto& t : threads) {
        t.join();
    }
    EXPECT_EQ(c->read_all<position>("agents").size(), 400U);
}

TEST_P(conformance, clear_removes_the_run_state) {
    auto c = backend_->make();
    c->publish("agents", "a", position{});
    c->clear();
    EXPECT_TRUE(c->read_all<position>("agents").empty());
}

TEST_P(conformance, publishing_at_a_place_is_publishing_under_its_channel_and_id) {
    auto c = backend_->make();
    const auto here = c->place_of("agents", "p");
    c->publish<position>(here, std::make_shared<const position>(position{7, 8, {}}));
    EXPECT_EQ(c->read<position>("agents", "p")->x, 7);
    c->publish<position>(here, std::make_shared<const position>(position{9, 8, {}}));
    EXPECT_EQ(c->read<position>("agents", "p")->x, 9);
    EXPECT_EQ(c->read_all<position>("agents").size(), 1U);
}

TEST_P(conformance, a_batch_is_published_at_once_and_hands_back_what_it_replaced) {
    auto c = backend_->make();
    const auto a = c->place_of("batch", "a");
    const auto b = c->place_of("batch", "b");
    const auto first = std::make_shared<const position>(position{1, 0, {}});
    c->publish<position>(a, first);
    std::vector<communicator::staged_state> batch{
        {&a, std::make_shared<const position>(position{2, 0, {}}), &codec_of<position>()},
        {&b, std::make_shared<const position>(position{3, 0, {}}), &codec_of<position>()}};
    c->publish_all(batch);
    const auto all = c->read_all<position>("batch");
    ASSERT_EQ(all.size(), 2U);
    EXPECT_EQ(all[0].state->x, 2);
    EXPECT_EQ(all[1].state->x, 3);
    if (GetParam() == "memory") {
        EXPECT_EQ(batch[0].state, first) << "the replaced state is the caller's to drop";
    }
    c->clear();
}

TEST_P(conformance, a_cohort_makes_its_members_publishes_visible_together_at_its_commit) {
    auto c = backend_->make();
    cohort_publisher cohort(*c);
    auto& first = cohort.add_member();
    auto& second = cohort.add_member();
    const auto here = first.place_of("agents", "a");
    first.publish<position>(here, std::make_shared<const position>(position{1, 0, {}}));
    second.publish("agents", "b", position{2, 0, {}});
    EXPECT_TRUE(c->read_all<position>("agents").empty());
    EXPECT_TRUE(second.read_all<position>("agents").empty()) << "members read what is committed";
    cohort.commit();
    const auto all = first.read_all<position>("agents");
    ASSERT_EQ(all.size(), 2U);
    EXPECT_EQ(all[0].state->x, 1);
    EXPECT_EQ(all[1].state->x, 2);
    second.publish("agents", "b", position{5, 0, {}});  // the same key again: one place, the latest state
    first.publish<position>(here, std::make_shared<const position>(position{4, 0, {}}));
    cohort.commit();
    EXPECT_EQ(c->read<position>("agents", "a")->x, 4);
    EXPECT_EQ(c->read<position>("agents", "b")->x, 5);
    cohort.commit();  // nothing new: nothing changes
    EXPECT_EQ(c->read_all<position>("agents").size(), 2U);
    first.request_stop("test");
    EXPECT_TRUE(c->stop_requested());
}

TEST_P(conformance, a_process_cache_fetches_the_channels_of_the_last_step_together) {
    auto c = backend_->make();
    read_cache cache(*c);
    c->publish("drones", "d", label{"1"});
    c->publish("world", "w", label{"1"});
    EXPECT_EQ(cache.read_all<label>("drones").front().state->text, "1");
    EXPECT_EQ(cache.read_all<label>("world").front().state->text, "1");
    cache.invalidate();  // the next step
    c->publish("world", "w", label{"2"});
    EXPECT_EQ(cache.read_all<label>("drones").size(), 1U);  // fetches the world too
    c->publish("world", "w", label{"3"});
    EXPECT_EQ(cache.read_all<label>("world").front().state->text, "2") << "fetched with the drones";
    EXPECT_EQ(cache.read<label>("world", "w")->text, "2");
    cache.invalidate();
    EXPECT_EQ(cache.read_all<label>("world").front().state->text, "3");
    c->clear();
}

TEST_P(conformance, a_process_cache_derives_again_only_when_the_channel_changed) {
    auto c = backend_->make();
    read_cache cache(*c);
    int builds = 0;
    const auto count = [&](const std::vector<entry_view<label>>& all) {
        ++builds;
        std::string texts;
        for (const auto& e : all) {
            texts += e.state->text;
        }
        return std::make_shared<const std::string>(texts);
    };
    const auto derived = [&] { return *cache.derive<label, std::string>("drones", count); };
    c->publish("drones", "a", label{"1"});
    c->publish("drones", "b", label{"1"});
    EXPECT_EQ(derived(), "11");
    cache.invalidate();  // the next step, nothing published meanwhile
    EXPECT_EQ(derived(), "11");
    EXPECT_EQ(builds, 1) << "the same states: the value derived from them is kept";
    c->publish("drones", "b", label{"2"});
    cache.invalidate();
    EXPECT_EQ(derived(), "12");
    c->publish("drones", "c", label{"3"});
    cache.invalidate();
    EXPECT_EQ(derived(), "123");
    EXPECT_EQ(builds, 3);
    c->clear();
}

TEST_P(conformance, derived_values_follow_the_channel) {
    auto c = backend_->make();
    cohort_publisher tick(*c);  // the runtime's staging, as under the virtual clock
    auto& member = tick.add_member();
    int builds = 0;
    auto count_x = [&](const std::vector<entry_view<position>>& all) {
        ++builds;
        double sum = 0;
        for (const auto& e : all) {
            sum += e.state->x;
        }
        return std::make_shared<const double>(sum);
    };
    member.publish("agents", "a", position{1, 0, {}});
    member.publish("agents", "b", position{2, 0, {}});
    tick.commit();
    EXPECT_EQ(*(c->derive<position, double>("agents", count_x)), 3);
    EXPECT_EQ(*(member.derive<position, double>("agents", count_x)), 3);
    member.publish("agents", "b", position{5, 0, {}});
    EXPECT_EQ(*(c->derive<position, double>("agents", count_x)), 3) << "staged: not visible before the commit";
    tick.commit();
    EXPECT_EQ(*(c->derive<position, double>("agents", count_x)), 6);
    if (GetParam() == "memory") {
        EXPECT_EQ(builds, 2) << "built once per change of the channel";
    } else {
        EXPECT_EQ(builds, 4);
    }
    c->clear();
}

TEST_P(conformance, deriving_while_another_thread_commits_never_deadlocks) {
    // A commit and derive() take the communicator's locks; in opposite orders they deadlocked within a second
    // (and ThreadSanitizer reports the inversion even when the timing spares it).
    auto c = backend_->make();
    cohort_publisher tick(*c);
    auto& member = tick.add_member();
    const auto sum_x = [](const std::vector<entry_view<position>>& all) {
        double sum = 0;
        for (const auto& e : all) {
            sum += e.state->x;
        }
        return std::make_shared<const double>(sum);
    };
    std::atomic<bool> done{false};
    std::thread committer([&] {
        for (int i = 0; !done.load(); ++i) {
            member.publish("agents", "a", position{static_cast<double>(i), 0, {}});
            tick.commit();
        }
    });
    double last = 0;
    for (int i = 0; i < 2000; ++i) {
        const auto d = c->derive<position, double>("agents", sum_x);
        last = *d;
    }
    done = true;
    committer.join();
    EXPECT_GE(last, 0);
    c->clear();
}

INSTANTIATE_TEST_SUITE_P(communicators, conformance, ::testing::Values("memory", "redis", "plugin"),
                         [](const auto& p) { return p.param; });

TEST(memory_communicator, shares_states_without_copying_them) {
    const json empty = json::object();
    config_reader r(empty, "");
    memory_communicator c(r, {});
    auto state = std::make_shared<const position>(position{1, 2, std::vector<float>(84 * 84, 0.5F)});
    c.publish<position>("agents", "a", state);
    EXPECT_EQ(c.read<position>("agents", "a").get(), state.get());
    EXPECT_EQ(c.read_all<position>("agents").front().state.get(), state.get());
    EXPECT_FALSE(c.crosses_processes());
}

redisContext* raw_connection(int port) {
    return redisConnect("127.0.0.1", port);
}

std::unique_ptr<redis_communicator> make_redis(json config, std::string run_id = "r",
                                               std::shared_ptr<spdlog::logger> log = nullptr) {
    config_reader r(config, "communicators[0].params.config");
    auto c = std::make_unique<redis_communicator>(r, communicator_options{std::move(run_id), std::move(log)});
    r.finish();
    return c;
}

TEST(redis_communicator, stores_documented_json_under_the_run_namespace) {
    auto& server = shared_redis();
    auto c = make_redis({{"port", server.port()}, {"namespace", "lab"}}, "run-1");
    c->open();
    c->publish("agents", "A", label{"hi"});
    redisContext* raw = raw_connection(server.port());
    auto* reply = static_cast<redisReply*>(redisCommand(raw, "HGET lab:run-1:state:agents A"));
    ASSERT_EQ(reply->type, REDIS_REPLY_STRING);
    const json envelope = json::parse(std::string(reply->str, reply->len));
    EXPECT_EQ(envelope, json({{"type", "test.Label"}, {"state", {{"text", "hi"}}}}));
    freeReplyObject(reply);
    redisFree(raw);
    c->clear();
}

TEST(redis_communicator, runs_with_different_ids_do_not_see_each_other) {
    auto& server = shared_redis();
    auto a = make_redis({{"port", server.port()}}, "one");
    auto b = make_redis({{"port", server.port()}}, "two");
    a->open();
    b->open();
    a->publish("agents", "x", label{"a"});
    a->request_stop("done");
    EXPECT_TRUE(b->read_all<label>("agents").empty());
    EXPECT_FALSE(b->stop_requested());
    a->clear();
}

TEST(redis_communicator, reading_all_agents_is_one_round_trip) {
    auto& server = shared_redis();
    auto c = make_redis({{"port", server.port()}}, "round-trip");
    c->open();
    for (int i = 0; i < 200; ++i) {
        c->publish("agents", std::to_string(i), label{"x"});
    }
    redisContext* raw = raw_connection(server.port());
    freeReplyObject(redisCommand(raw, "CONFIG RESETSTAT"));
    EXPECT_EQ(c->read_all<label>("agents").size(), 200U);
    auto* info = static_cast<redisReply*>(redisCommand(raw, "INFO commandstats"));
    const std::string stats(info->str, info->len);
    freeReplyObject(info);
    redisFree(raw);
    EXPECT_NE(stats.find("cmdstat_hgetall:calls=1,"), std::string::npos) << stats;
    EXPECT_EQ(stats.find("cmdstat_hget:"), std::string::npos) << stats;
    c->clear();
}

TEST(redis_communicator, unreachable_server_error_names_host_port_and_the_fix) {
    const int port = test::free_port();
    auto c = make_redis({{"host", "127.0.0.1"}, {"port", port}});
    try {
        c->open();
        FAIL() << "no error";
    } catch (const communicator_error& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("127.0.0.1:" + std::to_string(port)), std::string::npos) << what;
        EXPECT_NE(what.find("redis-server --port " + std::to_string(port)), std::string::npos) << what;
    }
}

TEST(redis_communicator, authenticates_with_a_password_from_the_environment) {
    const int port = test::free_port();
    test::child_process server({"redis-server", "--port", std::to_string(port), "--bind", "127.0.0.1", "--save", "",
                                "--appendonly", "no", "--requirepass", "s3cret"});
    ASSERT_TRUE(test::eventually([&] {
        redisContext* raw = raw_connection(port);
        const bool up = raw != nullptr && raw->err == 0;
        redisFree(raw);
        return up;
    }));
    ::setenv("MAF_TEST_REDIS_PASSWORD", "s3cret", 1);
    auto good = make_redis({{"port", port}, {"password_env", "MAF_TEST_REDIS_PASSWORD"}});
    EXPECT_NO_THROW(good->open());
    good->publish("agents", "a", label{"ok"});
    EXPECT_EQ(good->read<label>("agents", "a")->text, "ok");

    auto unset = make_redis({{"port", port}, {"password_env", "MAF_TEST_NO_SUCH_VARIABLE"}});
    try {
        unset->open();
        FAIL() << "no error";
    } catch (const communicator_error& e) {
        EXPECT_NE(std::string(e.what()).find("MAF_TEST_NO_SUCH_VARIABLE"), std::string::npos) << e.what();
    }
    auto none = make_redis({{"port", port}});
    EXPECT_THROW(none->open(), communicator_error);
}

std::string raw_command(int port, const std::vector<std::string>& args);

TEST(redis_communicator, reconnects_when_the_server_comes_back) {
    const int port = test::free_port();
    auto server = std::make_unique<test::redis_server>(port);
    auto c = make_redis({{"port", port}, {"reconnect_timeout_s", 10}});
    c->open();
    c->publish("agents", "a", label{"before"});
    EXPECT_EQ(c->read<label>("agents", "a")->text, "before");  // the key's PEXPIRE answered: not sent again
    server->kill();
    std::thread restart([&] {
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        server = std::make_unique<test::redis_server>(port);
    });
    c->publish("agents", "a", label{"after"});  // sent again once the new server answers
    restart.join();
    EXPECT_EQ(c->read<label>("agents", "a")->text, "after");
    // The new server has the key, and its TTL: a run killed now leaves nothing behind.
    EXPECT_GT(std::stoi(raw_command(port, {"PTTL", "maf:r:state:agents"})), 0);
}

TEST(redis_connection, reconnects_once_per_call_and_says_when_the_server_is_gone) {
    const int port = test::free_port();
    auto server = std::make_unique<test::redis_server>(port);
    redis_address address;
    address.host = "127.0.0.1";
    address.port = port;
    redis_connection conn(address);
    EXPECT_EQ(conn.run({{"SET", "k", "1"}}).front()->type, REDIS_REPLY_STATUS);
    server->kill();
    server = std::make_unique<test::redis_server>(port);
    EXPECT_EQ(conn.run({{"PING"}}).front()->type, REDIS_REPLY_STATUS);  // the old connection broke: a new one
    EXPECT_EQ(conn.connections(), 2U);
    server.reset();
    try {
        static_cast<void>(conn.run({{"PING"}}));
        FAIL() << "no error";
    } catch (const redis_unreachable& e) {
        EXPECT_NE(std::string(e.what()).find(fmt::format("lost the Redis server at 127.0.0.1:{}", port)),
                  std::string::npos)
            << e.what();
    }
    address.port = test::free_port();
    redis_connection never(address);
    EXPECT_THROW(static_cast<void>(never.run({{"PING"}})), redis_unreachable);
}

/// The reply of one command on a raw connection, as text (integers in decimal, nil as "nil").
std::string raw_command(int port, const std::vector<std::string>& args) {
    redisContext* raw = raw_connection(port);
    std::vector<const char*> ptrs;
    std::vector<std::size_t> lens;
    for (const auto& a : args) {
        ptrs.push_back(a.data());
        lens.push_back(a.size());
    }
    auto* reply =
        static_cast<redisReply*>(redisCommandArgv(raw, static_cast<int>(args.size()), ptrs.data(), lens.data()));
    std::string out = reply->type == REDIS_REPLY_INTEGER ? std::to_string(reply->integer)
                      : reply->type == REDIS_REPLY_NIL   ? "nil"
                                                         : std::string(reply->str, reply->len);
    freeReplyObject(reply);
    redisFree(raw);
    return out;
}

TEST(redis_communicator, a_foreign_value_is_skipped_with_one_warning_naming_its_key_and_id) {
    auto& server = shared_redis();
    std::ostringstream log_text;
    auto log = std::make_shared<spdlog::logger>("t", std::make_shared<spdlog::sinks::ostream_sink_mt>(log_text));
    auto c = make_redis({{"port", server.port()}}, "foreign", log);
    c->open();
    c->publish("agents", "a", position{1, 2, {}});
    c->publish("agents", "b", position{3, 4, {}});
    const std::string key = "maf:foreign:state:agents";
    for (const auto* bad : {"\x01garbage", R"({"no": "envelope"})", R"({"type": "test.Position", "state": 7})"}) {
        raw_command(server.port(), {"HSET", key, "b", bad});
        const auto all = c->read_all<position>("agents");
        ASSERT_EQ(all.size(), 1U) << bad;
        EXPECT_EQ(all.front().id, "a");
        EXPECT_EQ(c->read<position>("agents", "b"), nullptr) << bad;
    }
    const std::string text = log_text.str();
    EXPECT_NE(text.find("skipping the state of \"b\" in " + key), std::string::npos) << text;
    EXPECT_EQ(text.find("skipping", text.find("skipping") + 1), std::string::npos) << "one warning per id: " << text;
    c->clear();
}

TEST(redis_communicator, a_refused_command_names_its_key) {
    auto& server = shared_redis();
    auto c = make_redis({{"port", server.port()}}, "wrongtype");
    c->open();
    raw_command(server.port(), {"SET", "maf:wrongtype:state:agents", "a string, not a hash"});
    try {
        static_cast<void>(c->read_all<position>("agents"));
        FAIL() << "no error";
    } catch (const communicator_error& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("HGETALL maf:wrongtype:state:agents"), std::string::npos) << what;
        EXPECT_NE(what.find("WRONGTYPE"), std::string::npos) << what;
    }
    c->clear();
}

TEST(redis_communicator, a_refused_publish_is_named_by_the_next_round_trip) {
    auto& server = shared_redis();
    auto c = make_redis({{"port", server.port()}}, "refusedpublish");
    c->open();
    raw_command(server.port(), {"SET", "maf:refusedpublish:state:agents", "a string, not a hash"});
    c->publish("agents", "a", label{"x"});  // does not wait for its reply
    try {
        static_cast<void>(c->stop_requested());
        FAIL() << "no error";
    } catch (const communicator_error& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("HSET maf:refusedpublish:state:agents"), std::string::npos) << what;
        EXPECT_NE(what.find("WRONGTYPE"), std::string::npos) << what;
    }
    EXPECT_FALSE(c->stop_requested());  // the connection goes on
    c->clear();
}

TEST(redis_communicator, a_channel_read_again_follows_ids_that_come_go_and_turn_bad) {
    auto& server = shared_redis();
    auto c = make_redis({{"port", server.port()}}, "rereads");
    c->open();
    const auto ids = [&] {
        std::string out;
        for (const auto& e : c->read_all<label>("agents")) {
            out += e.id + "=" + e.state->text + " ";
        }
        return out;
    };
    for (const char* id : {"c", "a", "b"}) {
        c->publish("agents", id, label{id});
    }
    EXPECT_EQ(ids(), "a=a b=b c=c ");
    c->publish("agents", "b", label{"B"});  // the same ids: matched by place, one decoded again
    EXPECT_EQ(ids(), "a=a b=B c=c ");
    raw_command(server.port(), {"HDEL", "maf:rereads:state:agents", "a"});
    c->publish("agents", "d", label{"d"});
    EXPECT_EQ(ids(), "b=B c=c d=d ");
    raw_command(server.port(), {"HSET", "maf:rereads:state:agents", "c", "not json"});
    EXPECT_EQ(ids(), "b=B d=d ");  // skipped with a warning
    c->publish("agents", "c", label{"C"});
    EXPECT_EQ(ids(), "b=B c=C d=d ");
    c->clear();
}

TEST(redis_communicator, the_run_keys_expire_unless_the_run_touches_them) {
    auto& server = shared_redis();
    auto c = make_redis({{"port", server.port()}, {"key_ttl_s", 1}}, "ttl");
    c->open();
    c->publish("agents", "a", label{"x"});
    c->request_stop("done");
    for (const auto* key : {"maf:ttl:state:agents", "maf:ttl:stop"}) {
        const int ttl = std::stoi(raw_command(server.port(), {"PTTL", key}));
        EXPECT_GT(ttl, 0) << key;
        EXPECT_LE(ttl, 1000) << key;
    }
    // Touched within each third of the TTL, the key lives on; left alone (the run killed), it goes.
    for (int i = 0; i < 6; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(400));
        EXPECT_EQ(c->read<label>("agents", "a")->text, "x") << i;
    }
    EXPECT_TRUE(test::eventually(
        [&] {
            return raw_command(server.port(), {"EXISTS", "maf:ttl:state:agents"}) == "0";
        },
        std::chrono::seconds(3)));
}

TEST(redis_communicator, a_channel_read_before_its_first_publish_gets_its_ttl_with_that_publish) {
    auto& server = shared_redis();
    auto c = make_redis({{"port", server.port()}}, "readfirst");
    c->open();
    EXPECT_TRUE(c->read_all<label>("agents").empty());  // its PEXPIRE finds no key
    c->publish("agents", "a", label{"x"});
    EXPECT_FALSE(c->stop_requested());  // a round trip: the publish is applied
    EXPECT_GT(std::stoi(raw_command(server.port(), {"PTTL", "maf:readfirst:state:agents"})), 0);
    c->clear();
}

TEST(redis_communicator, gives_up_after_the_reconnect_timeout) {
    const int port = test::free_port();
    test::redis_server server(port);
    auto c = make_redis({{"port", port}, {"reconnect_timeout_s", 0.3}});
    c->open();
    server.kill();
    try {
        c->publish("agents", "a", label{"x"});  // sent without waiting: the next round trip finds the server gone
        static_cast<void>(c->read<label>("agents", "a"));
        FAIL() << "no error";
    } catch (const communicator_error& e) {
        EXPECT_NE(std::string(e.what()).find("could not reconnect within 0.3 s"), std::string::npos) << e.what();
    }
    EXPECT_THROW(static_cast<void>(c->stop_requested()), communicator_error);  // at once now
}

}  // namespace
}  // namespace maf
