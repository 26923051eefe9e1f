#include "record/compare.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <fmt/format.h>

#include "record/metrics.hpp"
#include "record/plot.hpp"

namespace maf::record {

using nlohmann::json;

namespace {

double distance(swarm::vec2 a, swarm::vec2 b) {
    return std::hypot(a.x - b.x, a.y - b.y);
}

/// b's position at time t by linear interpolation; none outside b's span.
std::optional<swarm::vec2> at(const track& b, double t) {
    if (b.t.empty() || t < b.t.front() - 1e-9 || t > b.t.back() + 1e-9) {
        return std::nullopt;
    }
    const auto hi = std::lower_bound(b.t.begin(), b.t.end(), t);
    if (hi == b.t.begin()) {
        return b.p.front();
    }
    if (hi == b.t.end()) {
        return b.p.back();
    }
    const auto k = static_cast<std::size_t>(hi - b.t.begin());
    if (b.t[k] == t) {
        return b.p[k];  // a sample: exactly, so that a run compares to itself as 0
    }
    const double span = b.t[k] - b.t[k - 1];
    const double w = span > 0 ? (t - b.t[k - 1]) / span : 1;
    return swarm::vec2{b.p[k - 1].x + w * (b.p[k].x - b.p[k - 1].x), b.p[k - 1].y + w * (b.p[k].y - b.p[k - 1].y)};
}

/// Pairs (a's point, b's point at the same time + offset) over their common span.
std::pair<std::vector<swarm::vec2>, std::vector<swarm::vec2>> aligned(const track& a, const track& b, double offset) {
    std::pair<std::vector<swarm::vec2>, std::vector<swarm::vec2>> out;
    for (std::size_t i = 0; i < a.t.size(); ++i) {
        if (const auto q = at(b, a.t[i] + offset)) {
            out.first.push_back(a.p[i]);
            out.second.push_back(*q);
        }
    }
    return out;
}

std::vector<swarm::vec2> subsample(const std::vector<swarm::vec2>& v, std::size_t most) {
    if (v.size() <= most) {
        return v;
    }
    std::vector<swarm::vec2> out;
    for (std::size_t k = 0; k < most; ++k) {
        out.push_back(v[k * (v.size() - 1) / (most - 1)]);
    }
    return out;
}

double median_interval(const tracks& a) {
    std::vector<double> d;
    for (const auto& [id, t] : a) {
        for (std::size_t i = 1; i < t.t.size(); ++i) {
            d.push_back(t.t[i] - t.t[i - 1]);
        }
    }
    if (d.empty()) {
        return 0.1;
    }
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    return std::max(d[d.size() / 2], 1e-3);
}

}  // namespace

tracks tracks_of(const recording& r) {
    tracks out;
    for_each_frame(r, [&](const frame& f) {
        for (const auto& s : f.samples) {
            auto& tr = out[r.ids[s.agent]];
            tr.t.push_back(f.t);
            tr.p.push_back(s.position);
        }
    });
    return out;
}

tracks read_sim_tracks(const std::filesystem::path& file) {
    csv_reader in(file, "time_s,uri,x,y,z,yaw,flying,locked");
    tracks out;
    std::vector<std::string_view> row;
    while (in.next(row)) {
        auto& tr = out[std::string(row[1])];
        tr.t.push_back(in.time(row[0]));
        tr.p.push_back({in.number(row[2], "x"), in.number(row[3], "y")});
    }
    return out;
}

double estimate_offset(const tracks& a, const tracks& b, double max_offset_s) {
    const double step = median_interval(a) / 4;
    const auto lags = static_cast<long>(std::floor(max_offset_s / step));
    double best = 0;
    double best_score = -std::numeric_limits<double>::infinity();
    for (long k = -lags; k <= lags; ++k) {
        const double lag = static_cast<double>(k) * step;
        // Pearson correlation of the two runs' coordinates, over every shared agent and common time
        double sa = 0;
        double sb = 0;
        double saa = 0;
        double sbb = 0;
        double sab = 0;
        double n = 0;
        for (const auto& [id, ta] : a) {
            const auto it = b.find(id);
            if (it == b.end()) {
                continue;
            }
            const auto [pa, pb] = aligned(ta, it->second, lag);
            for (std::size_t i = 0; i < pa.size(); ++i) {
                for (const auto& [u, v] : {std::pair(pa[i].x, pb[i].x), std::pair(pa[i].y, pb[i].y)}) {
                    sa += u;
                    sb += v;
                    saa += u * u;
                    sbb += v * v;
                    sab += u * v;
                    n += 1;
                }
            }
        }
        if (n < 4) {
            continue;
        }
        const double cov = sab / n - (sa / n) * (sb / n);
        const double var =
            std::sqrt(std::max(saa / n - (sa / n) * (sa / n), 0.0) * std::max(sbb / n - (sb / n) * (sb / n), 0.0));
        const double score = var > 0 ? cov / var : -std::numeric_limits<double>::infinity();
        // the best correlation; a nearer lag wins a tie (a still swarm correlates equally at every lag)
        if (score > best_score + 1e-12 || (std::abs(score - best_score) <= 1e-12 && std::abs(lag) < std::abs(best))) {
            best_score = score;
            best = lag;
        }
    }
    return best;
}

double frechet_distance(const std::vector<swarm::vec2>& a, const std::vector<swarm::vec2>& b) {
    if (a.empty() || b.empty()) {
        return std::numeric_limits<double>::quiet_NaN();
    }
    std::vector<double> prev(b.size());
    std::vector<double> row(b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        for (std::size_t j = 0; j < b.size(); ++j) {
            const double d = distance(a[i], b[j]);
            double reach = 0;
            if (i == 0 && j == 0) {
                reach = d;
            } else if (i == 0) {
                reach = std::max(row[j - 1], d);
            } else if (j == 0) {
                reach = std::max(prev[0], d);
            } else {
                reach = std::max(std::min({prev[j], prev[j - 1], row[j - 1]}), d);
            }
            row[j] = reach;
        }
        std::swap(prev, row);
    }
    return prev.back();
}

double dtw_distance(const std::vector<swarm::vec2>& a, const std::vector<swarm::vec2>& b) {
    if (a.empty() || b.empty()) {
        return std::numeric_limits<double>::quiet_NaN();
    }
    // cost and length of the best warping path to each cell
    struct cell {
        double cost;
        std::size_t steps;
    };
    std::vector<cell> prev(b.size());
    std::vector<cell> row(b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        for (std::size_t j = 0; j < b.size(); ++j) {
            const double d = distance(a[i], b[j]);
            cell from{0, 0};
            if (i > 0 || j > 0) {
                from = {std::numeric_limits<double>::infinity(), 0};
                for (const cell* c : {i > 0 ? &prev[j] : nullptr, i > 0 && j > 0 ? &prev[j - 1] : nullptr,
                                      j > 0 ? &row[j - 1] : nullptr}) {
                    if (c != nullptr && c->cost < from.cost) {
                        from = *c;
                    }
                }
            }
            row[j] = {from.cost + d, from.steps + 1};
        }
        std::swap(prev, row);
    }
    return prev.back().cost / static_cast<double>(prev.back().steps);
}

json compare_tracks(const tracks& a, const tracks& b, double offset_s) {
    json agents = json::object();
    for (const auto& [id, ta] : a) {
        const auto it = b.find(id);
        if (it == b.end()) {
            continue;
        }
        const auto [pa, pb] = aligned(ta, it->second, offset_s);
        if (pa.empty()) {
            agents[id] = {{"samples", 0}};
            continue;
        }
        double sq = 0;
        double worst = 0;
        for (std::size_t i = 0; i < pa.size(); ++i) {
            const double d = distance(pa[i], pb[i]);
            sq += d * d;
            worst = std::max(worst, d);
        }
        constexpr std::size_t most = 4000;  // the O(n m) programs: 16 million cells at most
        const auto sa = subsample(pa, most);
        const auto sb = subsample(pb, most);
        agents[id] = {{"samples", pa.size()},
                      {"rmse_m", std::sqrt(sq / static_cast<double>(pa.size()))},
                      {"max_error_m", worst},
                      {"dtw_m", dtw_distance(sa, sb)},
                      {"frechet_m", frechet_distance(sa, sb)}};
    }
    return agents;
}

json compare_runs(const std::filesystem::path& a, const std::filesystem::path& b, double max_offset_s,
                  const std::map<std::string, std::string>& pairs, const std::filesystem::path& plot) {
    const recording ra = read_recording(a);
    const bool b_is_sim = std::filesystem::is_regular_file(b);
    const std::optional<recording> rb = b_is_sim ? std::nullopt : std::optional<recording>(read_recording(b));
    const tracks ta = tracks_of(ra);
    tracks tb = b_is_sim ? read_sim_tracks(b) : tracks_of(*rb);
    if (!pairs.empty()) {  // B's agents under the ids of A they are paired with
        std::map<std::string, std::string, std::less<>> a_of;
        for (const auto& [id_a, id_b] : pairs) {
            if (!ta.contains(id_a) || !tb.contains(id_b)) {
                throw std::runtime_error(fmt::format("--pair {}={}: {} has no agent \"{}\"", id_a, id_b,
                                                     ta.contains(id_a) ? "B" : "A", ta.contains(id_a) ? id_b : id_a));
            }
            a_of[id_b] = id_a;
        }
        tracks renamed;
        for (auto& [id, t] : tb) {
            if (const auto it = a_of.find(id); it != a_of.end()) {
                renamed[it->second] = std::move(t);
            } else if (!pairs.contains(id)) {  // an id of A now given to another agent of B is left out
                renamed.emplace(id, std::move(t));
            }
        }
        tb = std::move(renamed);
    }
    if (ta.empty() || tb.empty()) {
        throw std::runtime_error(
            fmt::format("{} has no recorded positions: nothing to compare", (ta.empty() ? a : b).string()));
    }
    if (std::none_of(ta.begin(), ta.end(), [&](const auto& t) { return tb.contains(t.first); })) {
        const auto some = [](const tracks& t) {
            return t.size() == 1 ? t.begin()->first : fmt::format("{} and {} more", t.begin()->first, t.size() - 1);
        };
        throw std::runtime_error(
            fmt::format("A and B have no agent in common (A has {}, B has {}): pair them with --pair ID_A=ID_B",
                        some(ta), some(tb)));
    }
    const double offset = estimate_offset(ta, tb, max_offset_s);
    json out{{"a", a.string()}, {"b", b.string()}, {"offset_s", offset}};
    out["agents"] = compare_tracks(ta, tb, offset);
    json a_only = json::array();
    json b_only = json::array();
    for (const auto& [id, t] : ta) {
        if (!tb.contains(id)) {
            a_only.push_back(id);
        }
    }
    for (const auto& [id, t] : tb) {
        if (!ta.contains(id)) {
            b_only.push_back(id);
        }
    }
    out["unmatched"] = {{"a_only", a_only}, {"b_only", b_only}};
    json mean = json::object();
    for (const char* key : {"rmse_m", "max_error_m", "dtw_m", "frechet_m"}) {
        double sum = 0;
        std::size_t n = 0;
        for (const auto& [id, f] : out["agents"].items()) {
            if (f.contains(key) && f[key].is_number()) {
                sum += f[key].get<double>();
                ++n;
            }
        }
        mean[key] = n > 0 ? json(sum / static_cast<double>(n)) : json();
    }
    out["mean"] = mean;
    if (rb) {
        const auto fa = summary_figures(run_metrics(a));
        const auto fb = summary_figures(run_metrics(b));
        json swarm = json::object();
        const auto value = [](double v) { return std::isfinite(v) ? json(v) : json(); };
        for (std::size_t k = 0; k < fa.size(); ++k) {
            swarm[fa[k].first] = {{"a", value(fa[k].second)},
                                  {"b", value(fb[k].second)},
                                  {"difference", value(fb[k].second - fa[k].second)}};
        }
        out["swarm"] = swarm;
    }
    if (!plot.empty()) {
        // both runs in one recording, each agent twice: "<id> (A)" and "<id> (B)"
        recording both = ra;
        both.experiment = fmt::format("{} (A) against {} (B), B shifted by {:.2f} s", a.filename().string(),
                                      b.filename().string(), offset);
        both.ids.clear();
        both.frames.clear();
        for (const auto& [side, tr] :
             {std::pair<const char*, const tracks*>("A", &ta), std::pair<const char*, const tracks*>("B", &tb)}) {
            for (const auto& [id, t] : *tr) {
                both.ids.push_back(fmt::format("{} ({})", id, side));
                const std::size_t k = both.ids.size() - 1;
                for (std::size_t i = 0; i < t.t.size(); ++i) {
                    both.frames.push_back(frame{*side == 'B' ? t.t[i] - offset : t.t[i], {sample{k, t.p[i], ""}}});
                }
            }
        }
        std::stable_sort(both.frames.begin(), both.frames.end(),
                         [](const frame& x, const frame& y) { return x.t < y.t; });
        both.fields.clear();
        write_trajectories(both, plot);
        out["plot"] = plot.string();
    }
    return out;
}

}  // namespace maf::record
