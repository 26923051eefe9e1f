#include "signing.hpp"

#include <sys/stat.h>

#include <cctype>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>

#include "maf/config.hpp"

namespace maf {

namespace {

constexpr std::string_view signed_tag = "maf-signed-1 ";
constexpr std::size_t mac_hex_digits = 64;
constexpr std::size_t min_key_bytes = 16;
constexpr std::string_view make_one = "make one with `openssl rand -hex 32`, the same on the root and every host";

std::string hex_of(const unsigned char* bytes, std::size_t n) {
    std::string out;
    out.reserve(2 * n);
    for (std::size_t i = 0; i < n; ++i) {
        out += fmt::format("{:02x}", bytes[i]);
    }
    return out;
}

}  // namespace

job_key job_key::load(const std::filesystem::path& file, const std::string& env, const std::string& where) {
    std::string secret;
    if (!file.empty()) {
        struct stat info {};
        if (::stat(file.c_str(), &info) != 0) {
            throw config_error(where, fmt::format("cannot read the job key file {}: {}", file.string(), make_one));
        }
        if ((info.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
            throw config_error(where, fmt::format("the job key file {} can be read by other users: `chmod 600 {}`",
                                                  file.string(), file.string()));
        }
        std::ifstream in(file, std::ios::binary);
        secret.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
        while (!secret.empty() && std::isspace(static_cast<unsigned char>(secret.back())) != 0) {
            secret.pop_back();
        }
    } else {
        const char* value = env.empty() ? nullptr : std::getenv(env.c_str());
        if (value == nullptr) {
            throw config_error(where, fmt::format("hosts run only jobs signed with a job key, and environment "
                                                  "variable {} holds none: {}",
                                                  env, make_one));
        }
        secret = value;
    }
    if (secret.size() < min_key_bytes) {
        throw config_error(where, fmt::format("the job key is {} bytes; it must be at least {}: {}", secret.size(),
                                              min_key_bytes, make_one));
    }
    return job_key(std::move(secret));
}

std::string job_key::mac(std::string_view purpose, std::string_view host, std::string_view body) const {
    std::string message;
    message.reserve(purpose.size() + host.size() + body.size() + 2);
    message.append(purpose).append("\n").append(host).append("\n").append(body);
    std::vector<unsigned char> digest(EVP_MAX_MD_SIZE);
    unsigned int length = 0;
    if (HMAC(EVP_sha256(), secret_.data(), static_cast<int>(secret_.size()),
             reinterpret_cast<const unsigned char*>(message.data()), message.size(), digest.data(),
             &length) == nullptr) {
        throw std::runtime_error("OpenSSL could not compute an HMAC-SHA256");
    }
    return hex_of(digest.data(), length);
}

std::string job_key::sign(std::string_view purpose, std::string_view host, std::string_view body) const {
    std::string out(signed_tag);
    out.append(mac(purpose, host, body)).append("\n").append(body);
    return out;
}

std::optional<std::string_view> job_key::open(std::string_view purpose, std::string_view host,
                                              std::string_view message) const {
    const std::size_t head = signed_tag.size() + mac_hex_digits + 1;
    if (message.size() < head || !message.starts_with(signed_tag) || message[head - 1] != '\n') {
        return std::nullopt;
    }
    const std::string_view body = message.substr(head);
    const std::string expected = mac(purpose, host, body);
    if (CRYPTO_memcmp(expected.data(), message.data() + signed_tag.size(), mac_hex_digits) != 0) {
        return std::nullopt;
    }
    return body;
}

job_key load_job_key(const run_settings& run) {
    return job_key::load(run.job_key_file, run.job_key_env,
                         run.job_key_file.empty() ? "run.job_key_env" : "run.job_key_file");
}

std::string random_hex(std::size_t bytes) {
    std::vector<unsigned char> out(bytes);
    if (RAND_bytes(out.data(), static_cast<int>(bytes)) != 1) {
        throw std::runtime_error("the system's random generator failed");
    }
    return hex_of(out.data(), bytes);
}

}  // namespace maf
