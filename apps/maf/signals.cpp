// SIGINT, SIGTERM and SIGQUIT: recorded for the run loops and the commands that serve until stopped.

#include <csignal>
#include <thread>

#include "commands.hpp"

namespace maf::cli {

namespace {

std::atomic<int> last_signal{0};

extern "C" void on_signal(int sig) {
    last_signal.store(sig);
}

}  // namespace

void install_signal_handlers() {
    struct sigaction action {};
    action.sa_handler = on_signal;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, nullptr);
    sigaction(SIGTERM, &action, nullptr);
    sigaction(SIGQUIT, &action, nullptr);  // the emergency stop of `maf run`; elsewhere a stop like the others
}

const std::atomic<int>& received_signal() {
    return last_signal;
}

void wait_for_stop_signal() {
    while (last_signal.load() == 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
}

}  // namespace maf::cli
