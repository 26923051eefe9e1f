#include <cmath>
#include <fstream>
#include <optional>
#include <random>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "maf/record_file.hpp"
#include "network.hpp"

namespace maf::learning {

std::size_t input_spec::values() const noexcept {
    if (what == kind::pooled) {
        return actions().size();
    }
    std::size_t n = static_cast<std::size_t>(frames);
    for (int d = 0; d < dimensions; ++d) {
        n *= static_cast<std::size_t>(size);
    }
    return n;
}

std::vector<std::int64_t> input_spec::shape(std::int64_t batch) const {
    if (what == kind::pooled) {
        return {batch, static_cast<std::int64_t>(actions().size())};
    }
    std::vector<std::int64_t> out{batch, frames};
    out.insert(out.end(), static_cast<std::size_t>(dimensions), size);
    return out;
}

std::string input_spec::describe() const {
    const std::string what_it_is = what == kind::pooled
                                       ? std::string("pooled")
                                       : fmt::format("field with {} frame{}", frames, frames == 1 ? "" : "s");
    return dimensions == 3 ? "3D " + what_it_is : what_it_is;
}

input_spec read_input_spec(config_reader& config) {
    input_spec s;
    const auto name = config.optional<std::string>("input", "pooled");
    config.check(name == "pooled" || name == "field", "input",
                 fmt::format("expected \"pooled\" or \"field\", found \"{}\"", name));
    s.what = name == "pooled" ? input_spec::kind::pooled : input_spec::kind::field;
    s.frames = config.optional<int>("frames", 1);
    config.check(s.frames >= 1 && s.frames <= 64, "frames", fmt::format("must be 1 to 64, found {}", s.frames));
    config.check(s.what == input_spec::kind::field || s.frames == 1, "frames",
                 "frames are stacked fields: they need \"input\": \"field\"");
    s.dimensions = config.optional<int>("dimensions", 2);
    config.check(
        s.dimensions == 2 || s.dimensions == 3, "dimensions",
        fmt::format("expected 2 (VirtualDrone2D, CFDrone2D) or 3 (VirtualDrone3D, CFDrone3D), found {}", s.dimensions));
    return s;
}

input_encoder::input_encoder(input_spec spec) : spec_(spec) {
    if (spec_.what == input_spec::kind::field) {
        frames_.assign(spec_.values(), 0.0F);
    }
}

namespace {

double block_cells(const input_spec& input) {
    return swarm::pooled_block_cells(input.size, input.dimensions);
}

}  // namespace

void encode_pooled(std::span<const float> field, const input_spec& input, std::span<float> out) {
    const int n = input.size;
    const int block = n / 3;
    const bool spatial = input.dimensions == 3;
    const int layers = spatial ? 3 : 1;     // pooled blocks along z: k = 9 l + 3 i + j
    const int depth = spatial ? block : 1;  // planes per block along z (a 2D field is one plane)
    for (int l = 0; l < layers; ++l) {
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                double sum = 0;
                for (int s = l * depth; s < (l + 1) * depth; ++s) {
                    for (int r = i * block; r < (i + 1) * block; ++r) {
                        for (int q = j * block; q < (j + 1) * block; ++q) {
                            sum += field[(static_cast<std::size_t>(s) * n + r) * n + q];
                        }
                    }
                }
                out[9 * static_cast<std::size_t>(l) + swarm::pooled_index(i, j)] =
                    static_cast<float>(sum / block_cells(input));
            }
        }
    }
}

void input_encoder::encode(const swarm::drone_observation& o, std::span<float> out) {
    const auto& table = spec_.actions();
    if (o.actions->dimensions() != table.dimensions() || o.pooled.size() != table.size()) {
        throw std::runtime_error(fmt::format(
            "this DQNController flies {}D drones ({} actions; its config's \"dimensions\" is {}), and the drone "
            "has {} actions and gave {} pooled values: fly a {}D drone with a model trained for it, and set "
            "\"dimensions\": {}",
            table.dimensions(), table.size(), spec_.dimensions, o.actions->size(), o.pooled.size(),
            o.actions->dimensions(), o.actions->dimensions()));
    }
    if (spec_.what == input_spec::kind::pooled) {
        const double cells = block_cells(spec_);
        for (std::size_t k = 0; k < table.size(); ++k) {
            out[k] = static_cast<float>(o.pooled[k] / cells);
        }
        return;
    }
    const std::size_t n = spec_.values() / static_cast<std::size_t>(spec_.frames);
    if (o.field.size() != n) {
        throw std::runtime_error(fmt::format(
            "DQNController with \"input\": \"field\" needs the drone's {}^{} field, and the drone gave {} values "
            "(set the drone's record_field to true)",
            spec_.size, spec_.dimensions, o.field.size()));
    }
    if (!seen_) {
        for (int k = 0; k < spec_.frames; ++k) {
            std::copy(o.field.begin(), o.field.end(), frames_.begin() + static_cast<std::ptrdiff_t>(k * n));
        }
        seen_ = true;
    } else {
        std::copy(frames_.begin() + static_cast<std::ptrdiff_t>(n), frames_.end(), frames_.begin());
        std::copy(o.field.begin(), o.field.end(), frames_.end() - static_cast<std::ptrdiff_t>(n));
    }
    std::copy(frames_.begin(), frames_.end(), out.begin());
}

std::string first_line(const std::exception& e) {
    std::string what = e.what();
    // The interpreter's errors start with a TorchScript traceback; the cause is on the RuntimeError line.
    if (const auto at = what.find("RuntimeError: "); at != std::string::npos) {
        what = what.substr(at + 14);
    }
    return what.substr(0, what.find('\n'));
}

torch::Tensor q_model::impl::view(std::span<const float> inputs, std::size_t batch) const {
    // from_blob does not write through a const pointer that forward only reads.
    return torch::from_blob(const_cast<float*>(inputs.data()),  // NOLINT(cppcoreguidelines-pro-type-const-cast)
                            input.shape(static_cast<std::int64_t>(batch)), torch::kFloat32);
}

torch::Tensor q_model::impl::forward(const torch::Tensor& x) {
    return module.forward({x}).toTensor();
}

std::vector<torch::Tensor> parameters_of(std::initializer_list<const torch::jit::Module*> modules) {
    std::vector<torch::Tensor> out;
    for (const auto* m : modules) {
        for (const auto& p : m->parameters()) {
            out.push_back(p);
        }
    }
    return out;
}

std::vector<torch::Tensor> q_model::impl::parameters() const {
    return parameters_of({&module});
}

namespace {

std::string shape_of(const torch::Tensor& t) {
    return fmt::format("[{}]", fmt::join(t.sizes(), ", "));
}

/// A weight or bias drawn from U(-1/sqrt(fan_in), 1/sqrt(fan_in)) (PyTorch's default for linear and
/// convolution layers), from our own generator so that a seed gives the same network everywhere.
torch::Tensor uniform(const std::vector<std::int64_t>& shape, std::int64_t fan_in, std::mt19937_64& rng) {
    std::int64_t n = 1;
    for (auto d : shape) {
        n *= d;
    }
    const double bound = 1.0 / std::sqrt(static_cast<double>(fan_in));
    std::uniform_real_distribution<double> u(-bound, bound);
    std::vector<float> v(static_cast<std::size_t>(n));
    for (auto& x : v) {
        x = static_cast<float>(u(rng));
    }
    return torch::from_blob(v.data(), shape, torch::kFloat32).clone().requires_grad_(true);
}

std::vector<int> read_ints(const nlohmann::json& j, std::string_view key, std::vector<int> fallback) {
    if (!j.contains(key)) {
        return fallback;
    }
    const auto& v = j.at(std::string(key));
    if (!v.is_array() || v.empty()) {
        throw config_error(std::string(key), "expected a non-empty array of positive integers");
    }
    std::vector<int> out;
    for (const auto& e : v) {
        if (!e.is_number_integer() || e.get<int>() < 1 || e.get<int>() > 65536) {
            throw config_error(std::string(key), fmt::format("expected positive integers, found {}", e.dump()));
        }
        out.push_back(e.get<int>());
    }
    return out;
}

std::int64_t power(std::int64_t base, int exponent) {
    std::int64_t out = 1;
    for (int k = 0; k < exponent; ++k) {
        out *= base;
    }
    return out;
}

/// Convolutions over the stacked fields. `conv`: two convolutions that tile the field (kernel = stride =
/// size/12, then 4: a 3x3 map, the pooling grid; in 3D the same cubes, a 3x3x3 map), then one hidden layer.
/// `nature` (2D only): Mnih et al. 2015's network (32 8x8/4, 64 4x4/2, 64 3x3/1, 512), as Yan et al. 2020 use it.
void define_conv(torch::jit::Module& m, const input_spec& input, std::int64_t outputs, bool squash, bool nature,
                 const nlohmann::json& arch, std::mt19937_64& rng) {
    struct layer {
        int out;
        int kernel;
        int stride;
    };
    std::vector<layer> convs;
    int hidden = 0;
    const bool spatial = input.dimensions == 3;
    if (nature && spatial) {
        throw config_error("network.type", "\"nature\" is a 2D network; a 3D field takes \"conv\" (3D convolutions)");
    }
    if (nature) {
        convs = {{32, 8, 4}, {64, 4, 2}, {64, 3, 1}};
        hidden = 512;
    } else {
        if (input.size % 12 != 0) {
            throw config_error("network.type",
                               fmt::format("\"conv\" needs a field size divisible by 12, found {}", input.size));
        }
        const auto channels = read_ints(arch, "channels", {16, 32});
        if (channels.size() != 2) {
            throw config_error("network.channels", "\"conv\" takes two channel counts");
        }
        convs = {{channels[0], input.size / 12, input.size / 12}, {channels[1], 4, 4}};
        hidden = read_ints(arch, "hidden", {128}).front();
    }
    std::ostringstream code;
    code << "def forward(self, x):\n    h = x\n";
    std::int64_t in = input.frames;
    std::int64_t side = input.size;
    const int dims = input.dimensions;
    for (std::size_t k = 0; k < convs.size(); ++k) {
        const auto& c = convs[k];
        std::vector<std::int64_t> shape{c.out, in};
        shape.insert(shape.end(), static_cast<std::size_t>(dims), c.kernel);
        const std::int64_t fan_in = in * power(c.kernel, dims);
        m.register_parameter(fmt::format("c{}", k), uniform(shape, fan_in, rng), false);
        m.register_parameter(fmt::format("cb{}", k), uniform({c.out}, fan_in, rng), false);
        code << fmt::format("    h = torch.relu(torch.conv{0}d(h, self.c{1}, self.cb{1}, [{2}]))\n", dims, k,
                            fmt::join(std::vector<int>(static_cast<std::size_t>(dims), c.stride), ", "));
        side = (side - c.kernel) / c.stride + 1;
        in = c.out;
    }
    const std::int64_t flat = in * power(side, dims);
    m.register_parameter("w0", uniform({flat, hidden}, flat, rng), false);
    m.register_parameter("b0", uniform({hidden}, flat, rng), false);
    m.register_parameter("w1", uniform({hidden, outputs}, hidden, rng), false);
    m.register_parameter("b1", uniform({outputs}, hidden, rng), false);
    code << "    h = torch.relu(torch.matmul(torch.flatten(h, 1), self.w0) + self.b0)\n"
         << (squash ? "    return torch.tanh(torch.matmul(h, self.w1) + self.b1)\n"
                    : "    return torch.matmul(h, self.w1) + self.b1\n");
    m.define(code.str());
}

/// A figure of /proc/self/status in bytes ("VmRSS:", say), if it can be read.
std::optional<std::size_t> status_bytes(std::string_view field) {
    std::ifstream in("/proc/self/status");
    for (std::string line; std::getline(in, line);) {
        if (line.starts_with(field)) {
            return std::stoull(line.substr(field.size())) * 1024;  // "VmRSS:   1234 kB"
        }
    }
    return std::nullopt;
}

/// What a forward pass of `inputs` zero inputs adds to the process's resident memory at its peak: the kernel's
/// high-water mark (VmHWM), reset first (clear_refs 5). A field model's activations are megabytes per input,
/// and nothing else tells them; 0 where /proc does not allow it.
std::size_t pass_peak_bytes(q_model::impl& m, std::size_t inputs) {
    const auto x = torch::zeros(m.input.shape(static_cast<std::int64_t>(inputs)));
    std::ofstream reset("/proc/self/clear_refs");
    if (!(reset << "5" << std::flush)) {
        return 0;
    }
    const auto before = status_bytes("VmRSS:");
    try {
        const torch::NoGradGuard no_grad;
        static_cast<void>(m.module.forward({x}));
    } catch (const std::exception& e) {  // the shape check has passed: a model that fails only on a larger batch
        throw model_error(fmt::format("forward fails on a batch of {}: {}", inputs, first_line(e)));
    }
    const auto peak = status_bytes("VmHWM:");
    return before && peak && *peak > *before ? *peak - *before : 0;
}

/// What `m`'s forward returns for a zero batch of 2: its shape, or a model_error naming `what`.
torch::Tensor zero_pass(q_model::impl& m, const std::string& what) {
    const auto expected = m.input.shape(2);
    c10::IValue result;
    try {
        const torch::NoGradGuard no_grad;
        result = m.module.forward({torch::zeros(expected)});
    } catch (const std::exception& e) {  // c10::Error, or the interpreter's JITException
        throw model_error(fmt::format("{}: forward does not take the input {} of shape [{}] (expected for \"{}\"): {}",
                                      what, m.input.describe(), fmt::join(expected, ", "), m.input.describe(),
                                      first_line(e)));
    }
    if (!result.isTensor()) {
        throw model_error(
            fmt::format("{}: forward returns a {}, expected a tensor [2, outputs]", what, result.tagKind()));
    }
    return result.toTensor();
}

/// Runs a zero batch of 2 through `m`; a model_error unless it gives [2, outputs] of its head.
void check_shape(q_model::impl& m, const std::string& what) {
    const auto out = zero_pass(m, what);
    const auto outputs = static_cast<std::int64_t>(head_outputs(m.head, m.input));
    if (out.dim() != 2 || out.size(0) != 2 || out.size(1) != outputs) {
        const std::string per_drone =
            m.head == model_head::q_values
                ? fmt::format("{} Q-values per drone, in the order of the {}D actions", outputs, m.input.dimensions)
                : fmt::format("an actor's velocity of {} components per drone", outputs);
        throw model_error(fmt::format("{}: forward maps the input [{}] to {}, expected [2, {}] ({})", what,
                                      fmt::join(m.input.shape(2), ", "), shape_of(out), outputs, per_drone));
    }
}

/// The module of a file, or a model_error.
torch::jit::Module load_module(const std::filesystem::path& path) {
    if (!std::filesystem::is_regular_file(path)) {
        throw model_error(
            fmt::format("model file {} does not exist (paths are relative to the working directory)", path.string()));
    }
    try {
        auto module = torch::jit::load(path.string());
        module.eval();
        return module;
    } catch (const c10::Error& e) {
        throw model_error(fmt::format("{} is not a TorchScript model: {}", path.string(), first_line(e)));
    }
}

}  // namespace

torch::jit::Module mlp_module(const std::string& name, std::int64_t in, const std::vector<int>& hidden,
                              std::int64_t out, bool squash, std::mt19937_64& rng) {
    torch::jit::Module m(name);
    std::ostringstream code;
    code << "def forward(self, x):\n    h = torch.flatten(x, 1)\n";
    std::vector<std::int64_t> layers(hidden.begin(), hidden.end());
    layers.push_back(out);
    for (std::size_t k = 0; k < layers.size(); ++k) {
        m.register_parameter(fmt::format("w{}", k), uniform({in, layers[k]}, in, rng), false);
        m.register_parameter(fmt::format("b{}", k), uniform({layers[k]}, in, rng), false);
        code << fmt::format("    h = torch.matmul(h, self.w{0}) + self.b{0}\n", k);
        if (k + 1 < layers.size()) {
            code << "    h = torch.relu(h)\n";
        }
        in = layers[k];
    }
    code << (squash ? "    return torch.tanh(h)\n" : "    return h\n");
    m.define(code.str());
    return m;
}

q_model::q_model(std::unique_ptr<impl> i) : impl_(std::move(i)) {}
q_model::q_model(q_model&&) noexcept = default;
q_model& q_model::operator=(q_model&&) noexcept = default;
q_model::~q_model() = default;

std::size_t head_outputs(model_head head, const input_spec& input) noexcept {
    return head == model_head::q_values ? input.actions().size() : static_cast<std::size_t>(input.dimensions);
}

model_head read_head(const std::filesystem::path& file, const input_spec& input) {
    const auto path = std::filesystem::absolute(file);
    q_model::impl m;
    m.input = input;
    m.module = load_module(path);
    const auto out = zero_pass(m, path.string());
    for (const auto head : {model_head::q_values, model_head::velocity}) {
        if (out.dim() == 2 && out.size(1) == static_cast<std::int64_t>(head_outputs(head, input))) {
            return head;
        }
    }
    throw model_error(
        fmt::format("{}: forward maps the input [{}] to {}, expected [2, {}] (Q-values of the {}D "
                    "actions) or [2, {}] (an actor's velocity)",
                    path.string(), fmt::join(input.shape(2), ", "), shape_of(out),
                    head_outputs(model_head::q_values, input), input.dimensions, input.dimensions));
}

q_model q_model::load(const std::filesystem::path& file, const input_spec& input, model_head head) {
    const auto path = std::filesystem::absolute(file);
    auto i = std::make_unique<impl>();
    i->input = input;
    i->head = head;
    i->module = load_module(path);
    check_shape(*i, path.string());
    i->pass_bytes = pass_peak_bytes(*i, max_pass_inputs);
    return q_model(std::move(i));
}

q_model q_model::create(const nlohmann::json& architecture, const input_spec& input, std::uint64_t seed,
                        model_head head) {
    std::mt19937_64 rng(seed);
    auto i = std::make_unique<impl>();
    i->input = input;
    i->head = head;
    const std::string name = head == model_head::q_values ? "MafQNetwork" : "MafActor";
    const auto outputs = static_cast<std::int64_t>(head_outputs(head, input));
    const bool squash = head == model_head::velocity;
    const std::string type =
        architecture.value("type", std::string(input.what == input_spec::kind::pooled ? "mlp" : "conv"));
    if (type == "mlp") {
        i->module = mlp_module(name, static_cast<std::int64_t>(input.values()),
                               read_ints(architecture, "hidden", {64, 64}), outputs, squash, rng);
    } else if (type == "conv" || type == "nature") {
        if (input.what != input_spec::kind::field) {
            throw config_error("network.type", fmt::format("\"{}\" networks take \"input\": \"field\"", type));
        }
        i->module = torch::jit::Module(name);
        define_conv(i->module, input, outputs, squash, type == "nature", architecture, rng);
    } else {
        throw config_error("network.type", fmt::format("expected \"mlp\", \"conv\" or \"nature\", found \"{}\"", type));
    }
    check_shape(*i, "the new network");
    return q_model(std::move(i));
}

std::vector<float> q_model::q_values(std::span<const float> inputs, std::size_t batch) const {
    const torch::NoGradGuard no_grad;
    const std::size_t values = impl_->input.values();
    const std::size_t actions = outputs();
    std::vector<float> out;
    out.reserve(batch * actions);
    for (std::size_t first = 0; first < batch; first += max_pass_inputs) {
        const std::size_t n = std::min(max_pass_inputs, batch - first);
        torch::Tensor q;
        try {
            q = impl_->forward(impl_->view(inputs.subspan(first * values, n * values), n));
        } catch (const std::exception& e) {  // c10::Error, or a TorchScript exception raised by the model
            throw model_error(fmt::format("the model's forward fails on a batch of {}: {}", n, first_line(e)));
        }
        // Checked on every pass, not only at load: an output whose shape depends on the batch would be read past.
        const auto rows = static_cast<std::int64_t>(n);
        if (q.dim() != 2 || q.size(0) != rows || q.size(1) != static_cast<std::int64_t>(actions)) {
            throw model_error(fmt::format("the model's forward maps a batch of {} inputs to {}, expected [{}, {}]", n,
                                          shape_of(q), n, actions));
        }
        q = q.to(torch::kFloat32).contiguous();
        const float* p = q.data_ptr<float>();
        out.insert(out.end(), p, p + q.numel());
    }
    return out;
}

std::vector<std::size_t> q_model::greedy(std::span<const float> inputs, std::size_t batch) const {
    const auto q = q_values(inputs, batch);
    const std::size_t actions = impl_->input.actions().size();
    std::vector<std::size_t> out(batch);
    for (std::size_t b = 0; b < batch; ++b) {
        const auto* row = q.data() + b * actions;
        out[b] = static_cast<std::size_t>(std::max_element(row, row + actions) - row);
    }
    return out;
}

q_model q_model::clone() const {
    auto i = std::make_unique<impl>();
    i->input = impl_->input;
    i->head = impl_->head;
    i->module = impl_->module.deepcopy();
    return q_model(std::move(i));
}

void q_model::save(const std::filesystem::path& file) const {
    if (file.has_parent_path()) {
        std::filesystem::create_directories(file.parent_path());
    }
    // Serialised in memory, then written whole or not at all: libtorch's file writer throws from its destructor
    // when a write fails (a full disk aborted the process and left a torn model).
    std::ostringstream bytes;
    impl_->module.save(bytes);
    try {
        write_record(file, bytes.view());
    } catch (const record_error& e) {
        throw std::runtime_error(fmt::format("cannot write the model {}: {}", file.string(), first_line(e)));
    }
}

const input_spec& q_model::input() const noexcept {
    return impl_->input;
}

model_head q_model::head() const noexcept {
    return impl_->head;
}

std::size_t q_model::outputs() const noexcept {
    return head_outputs(impl_->head, impl_->input);
}

std::size_t q_model::memory_bytes() const {
    std::size_t bytes = impl_->pass_bytes;
    for (const auto& p : impl_->module.parameters()) {
        bytes += static_cast<std::size_t>(p.numel()) * p.element_size();
    }
    return bytes;
}

std::size_t q_model::parameter_count() const {
    std::size_t n = 0;
    for (const auto& p : impl_->module.parameters()) {
        n += static_cast<std::size_t>(p.numel());
    }
    return n;
}

}  // namespace maf::learning
