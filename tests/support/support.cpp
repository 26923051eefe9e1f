#include "support.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <hiredis/hiredis.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace maf::test {

std::filesystem::path maf_binary() {
    return MAF_TEST_BINARY;
}
std::filesystem::path example_plugin() {
    return MAF_TEST_EXAMPLE_PLUGIN;
}
std::filesystem::path source_dir() {
    return MAF_TEST_SOURCE_DIR;
}
std::filesystem::path test_data() {
    return source_dir() / "tests" / "data";
}

double time_scale() {
    const char* scale = std::getenv("MAF_TEST_TIME_SCALE");
    return scale == nullptr ? 1.0 : std::max(1.0, std::atof(scale));
}

temp_dir::temp_dir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "maf-test-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) {
        throw std::runtime_error("mkdtemp failed");
    }
    path_ = pattern;
}

temp_dir::~temp_dir() {
    std::error_code ignored;  // best effort: a leftover temp dir is not a test failure
    std::filesystem::remove_all(path_, ignored);
}

std::filesystem::path temp_dir::write_json(const std::string& name, const json& j) const {
    const auto file = path_ / name;
    std::ofstream(file) << j.dump(2);
    return file;
}

std::string read_file(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

std::size_t line_count(const std::filesystem::path& file) {
    const auto text = read_file(file);
    return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
}

std::vector<std::vector<std::string>> csv_rows(const std::filesystem::path& file, const std::string& header) {
    const auto split = [](const std::string& line) {  // keeps empty fields, the last one too
        std::vector<std::string> fields;
        std::size_t from = 0;
        for (auto comma = line.find(','); comma != std::string::npos; comma = line.find(',', from)) {
            fields.push_back(line.substr(from, comma - from));
            from = comma + 1;
        }
        fields.push_back(line.substr(from));
        return fields;
    };
    std::istringstream in(read_file(file));
    std::string line;
    std::getline(in, line);
    if (line != header) {
        throw std::runtime_error(file.string() + " starts with \"" + line + "\", expected \"" + header + "\"");
    }
    const std::size_t columns = split(header).size();
    std::vector<std::vector<std::string>> rows;
    while (std::getline(in, line)) {
        auto fields = split(line);
        if (fields.size() == columns) {
            rows.push_back(std::move(fields));
        }
    }
    return rows;
}

child_process::child_process(const std::vector<std::string>& args, const std::filesystem::path& cwd)
    : out_file_(io_.path() / "stdout"), err_file_(io_.path() / "stderr") {
    std::vector<char*> argv;
    for (const auto& a : args) {
        argv.push_back(const_cast<char*>(a.c_str()));
    }
    argv.push_back(nullptr);
    const std::string out = out_file_.string();
    const std::string err = err_file_.string();
    const std::string dir = cwd.string();
    pid_ = fork();
    if (pid_ < 0) {
        throw std::runtime_error("fork failed");
    }
    if (pid_ == 0) {
        const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int in = open("/dev/null", O_RDONLY);
        dup2(o, 1);
        dup2(e, 2);
        dup2(in, 0);
        if (!dir.empty() && chdir(dir.c_str()) != 0) {
            _exit(126);
        }
        execvp(argv[0], argv.data());
        _exit(127);
    }
}

child_process::~child_process() {
    if (pid_ > 0) {
        ::kill(pid_, SIGKILL);
        waitpid(pid_, nullptr, 0);
    }
}

void child_process::signal(int sig) const {
    ::kill(pid_, sig);
}

bool child_process::running() {
    if (pid_ <= 0) {
        return false;
    }
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return false;
    }
    return true;
}

int child_process::wait(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    int status = 0;
    while (pid_ > 0) {
        if (waitpid(pid_, &status, WNOHANG) == pid_) {
            pid_ = -1;
            return status;
        }
        if (std::chrono::steady_clock::now() >= end) {
            ::kill(pid_, SIGKILL);
            waitpid(pid_, nullptr, 0);
            pid_ = -1;
            return -1;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
}

result run_command(const std::vector<std::string>& command, const std::filesystem::path& cwd,
                   std::chrono::milliseconds timeout) {
    child_process p(command, cwd);
    const int status = p.wait(timeout);
    const int code = status >= 0 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return {code, p.out(), p.err()};
}

result run_maf(const std::vector<std::string>& args, const std::filesystem::path& cwd,
               std::chrono::milliseconds timeout) {
    std::vector<std::string> full{maf_binary().string()};
    full.insert(full.end(), args.begin(), args.end());
    return run_command(full, cwd, timeout);
}

int free_port() {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = 0;
    if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
        close(fd);
        throw std::runtime_error("cannot bind a free port");
    }
    socklen_t len = sizeof addr;
    getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    close(fd);
    return ntohs(addr.sin_port);
}

namespace {

bool redis_answers(int port) {
    timeval tv{0, 200000};
    redisContext* c = redisConnectWithTimeout("127.0.0.1", port, tv);
    bool ok = false;
    if (c != nullptr && c->err == 0) {
        auto* r = static_cast<redisReply*>(redisCommand(c, "PING"));
        // An error (NOAUTH, where the default user is off) is an answer too.
        ok = r != nullptr && (r->type == REDIS_REPLY_STATUS || r->type == REDIS_REPLY_ERROR);
        if (r != nullptr) {
            freeReplyObject(r);
        }
    }
    if (c != nullptr) {
        redisFree(c);
    }
    return ok;
}

}  // namespace

redis_server::redis_server(int port, const std::vector<std::string>& options) : port_(port == 0 ? free_port() : port) {
    if (redis_answers(port_)) {
        throw std::runtime_error("a Redis server already listens on port " + std::to_string(port_) +
                                 "; stop it before running this test");
    }
    std::vector<std::string> args{"redis-server", "--port", std::to_string(port_), "--bind", "127.0.0.1",
                                  "--save",       "",       "--appendonly",        "no"};
    args.insert(args.end(), options.begin(), options.end());
    process_ = std::make_unique<child_process>(args);
    if (!eventually([&] { return redis_answers(port_); }, std::chrono::seconds(10))) {
        throw std::runtime_error("redis-server did not start on port " + std::to_string(port_) + ": " +
                                 process_->out() + process_->err());
    }
}

redis_server::~redis_server() = default;

std::vector<std::string> redis_acl_options(const std::string& password) {
    std::ifstream page(source_dir() / "docs" / "security.md");
    std::string acl;
    while (std::getline(page, acl) && !acl.starts_with("  user maf on ")) {
    }
    if (!acl.starts_with("  user maf on ") || acl.find(" >CHANGE-ME ") == std::string::npos) {
        throw std::runtime_error("docs/security.md has no ACL line `user maf on >CHANGE-ME ...`");
    }
    std::vector<std::string> options{"--user"};
    std::istringstream words(acl.substr(acl.find("maf")));  // the directive's arguments, after "user"
    for (std::string w; words >> w;) {
        options.push_back(w == ">CHANGE-ME" ? ">" + password : w);
    }
    options.insert(options.end(), {"--user", "default", "off"});
    return options;
}

void redis_server::kill() {
    process_->signal(SIGKILL);
    static_cast<void>(process_->wait());
}

long long redis_server::key_count() const {
    redisContext* c = redisConnect("127.0.0.1", port_);
    auto* r = static_cast<redisReply*>(redisCommand(c, "DBSIZE"));
    const long long n = r != nullptr ? r->integer : -1;
    if (r != nullptr) {
        freeReplyObject(r);
    }
    redisFree(c);
    return n;
}

std::vector<pid_t> children_of(pid_t pid) {
    std::vector<pid_t> out;
    for (const auto& e : std::filesystem::directory_iterator("/proc")) {
        const std::string name = e.path().filename().string();
        if (name.find_first_not_of("0123456789") != std::string::npos) {
            continue;
        }
        std::ifstream stat(e.path() / "stat");
        std::string line;
        std::getline(stat, line);
        const auto close_paren = line.rfind(')');
        if (close_paren == std::string::npos) {
            continue;
        }
        std::istringstream rest(line.substr(close_paren + 2));
        char state = 0;
        pid_t parent = 0;
        rest >> state >> parent;
        if (parent == pid) {
            out.push_back(std::stoi(name));
        }
    }
    return out;
}

std::vector<pid_t> worker_processes(pid_t root, std::size_t n) {
    std::vector<pid_t> found;
    const bool ready = eventually([&] {
        found = children_of(root);
        return found.size() == n && std::all_of(found.begin(), found.end(), [](pid_t c) {
                   return read_file("/proc/" + std::to_string(c) + "/cmdline").find("worker") != std::string::npos;
               });
    });
    return ready ? found : std::vector<pid_t>{};
}

bool process_exists(pid_t pid) {
    const std::string stat = read_file("/proc/" + std::to_string(pid) + "/stat");
    return !stat.empty() && stat.find(") Z") == std::string::npos;  // a zombie has ended already
}

}  // namespace maf::test
