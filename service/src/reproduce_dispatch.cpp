// `granulard reproduce --url`: submits the plan's runs to a daemon and reads back what it
// stored. Each request carries an Idempotency-Key made from its resolved parameters and seed,
// so a rerun after an interruption is answered the run it made before (finished, or still
// queued or running in the daemon) and no finished run is computed twice. The daemon's
// --max-queued is the back-pressure: a 429 waits for its Retry-After and submits again.
#include "reproduce_dispatch.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <stdexcept>
#include <thread>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "granular/api/request.hpp"
#include "granular/scenes/scenario.hpp"

namespace granular::service {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double number_or_nan(const json& v) { return v.is_number() ? v.get<double>() : std::nan(""); }

class Daemon {
 public:
  Daemon(std::string url, std::string token, std::ostream& log)
      : cli_(url), url_(std::move(url)), log_(log) {
    cli_.set_connection_timeout(5, 0);
    cli_.set_read_timeout(300, 0);
    if (!token.empty()) headers_.emplace("Authorization", "Bearer " + token);
  }

  /// One exchange, retried while the daemon cannot be reached, answers 5xx or 429 (after its
  /// Retry-After): reproduce outlives a daemon restart. Other answers are returned.
  httplib::Response call(const std::string& method, const std::string& path, const std::string& body = {},
                         const httplib::Headers& extra = {}) {
    httplib::Headers h = headers_;
    h.insert(extra.begin(), extra.end());
    for (double wait = 0.5;; wait = std::min(wait * 2, 10.0)) {
      auto r = method == "POST" ? cli_.Post(path, h, body, "application/json") : cli_.Get(path, h);
      if (r && r->status != 429 && r->status < 500) return *r;
      if (!r) {
        if (!unreachable_) log_ << "reproduce: the daemon at " << url_ << " does not answer; retrying\n" << std::flush;
        unreachable_ = true;
      } else if (r->status == 429 && r->has_header("Retry-After")) {
        wait = std::clamp(std::atof(r->get_header_value("Retry-After").c_str()), 0.2, 30.0);
      }
      if (r) unreachable_ = false;
      std::this_thread::sleep_for(std::chrono::duration<double>(wait));
    }
  }
  json get(const std::string& path) {
    const auto r = call("GET", path);
    if (r.status != 200) throw std::runtime_error("GET " + path + ": " + std::to_string(r.status) + " " + r.body);
    return json::parse(r.body);
  }

 private:
  httplib::Client cli_;
  std::string url_;
  std::ostream& log_;
  httplib::Headers headers_;
  bool unreachable_ = false;
};

bool terminal(const std::string& status) { return status == "succeeded" || status == "failed" || status == "cancelled"; }

/// What the report reads of a finished run, from the daemon's store.
void read_back(Daemon& d, const std::string& id, const json& run, studies::RunOutput& out) {
  const std::string base = "/runs/" + id;
  if (run.value("status", "") != "succeeded")
    out.error = run.value("status", "") + ": " + run.value("failure_reason", std::string("(no reason)"));
  if (auto s = run.find("summary"); s != run.end() && s->is_object())
    for (const auto& [k, v] : s->items()) out.summary.emplace_back(k, number_or_nan(v));
  if (auto p = run.find("progress"); p != run.end() && p->is_object()) out.wall_seconds = p->value("wall_seconds", 0.0);
  // Each answer is held in a variable: a range-for over a member of a temporary dangles.
  const json listed = d.get(base + "/observables");
  for (const auto& o : listed.at("observables")) {
    if (!o.value("has_samples", false)) continue;
    const std::string name = o.at("name").get<std::string>();
    const json series = d.get(base + "/observables/" + name);
    for (const auto& pt : series.at("points"))
      out.samples.push_back({name, pt.at("t").get<double>(), pt.at("value").get<double>()});
  }
  std::string types;
  for (const auto& info : scenes::domain_event_types()) types += (types.empty() ? "" : ",") + info.type;
  for (std::int64_t after = 0;;) {
    const json page = d.get(base + "/events?limit=1000&types=" + types + "&after=" + std::to_string(after));
    for (const auto& e : page.at("events")) {
      scenes::DomainEvent de{e.at("type").get<std::string>(), 0.0, {}};
      for (const auto& [k, v] : e.at("payload").items()) {
        if (k == "t") de.t = number_or_nan(v);
        else de.fields.emplace_back(k, number_or_nan(v));
      }
      out.events.push_back(std::move(de));
    }
    if (!page.value("more", false)) break;
    after = page.at("next_after").get<std::int64_t>();
  }
  // A run's status turns terminal a moment before its executor retires the live picture;
  // the final frame is the saved state, so a "live" answer is asked again.
  auto fr = d.call("GET", base + "/frame.json");
  for (int i = 0; i < 100 && fr.status == 200 && json::parse(fr.body).value("source", "") == "live"; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    fr = d.call("GET", base + "/frame.json");
  }
  if (fr.status == 200) {
    const json f = json::parse(fr.body);
    auto& o = out.final_frame;
    o.t = f.at("t").get<double>();
    o.step = f.at("step").get<std::uint64_t>();
    f.at("x").get_to(o.x), f.at("y").get_to(o.y), f.at("vx").get_to(o.vx), f.at("vy").get_to(o.vy);
    f.at("radius").get_to(o.radius), f.at("wz").get_to(o.wz), f.at("grain").get_to(o.grain);
    for (const auto& k : f.at("kind")) o.kind.push_back(k == "wall" ? scenes::SphereKind::wall : scenes::SphereKind::grain);
  }
}

}  // namespace

std::string reproduce_key(const std::string& body) { return "reproduce-" + api::sha256_hex(api::canonical_body(body)); }

studies::PlanRunner daemon_runner(std::string url, std::string token, std::ostream& log) {
  return [url, token, &log](const std::vector<studies::Job>& jobs,
                            const std::function<void(std::size_t, const studies::RunOutput&)>& on_done) {
    Daemon d(url, token, log);
    std::vector<studies::RunOutput> out(jobs.size());
    std::vector<std::size_t> order(jobs.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    // Dearest first, as run_pool does, so the executor does not end on one long run.
    std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return jobs[a].cost > jobs[b].cost; });
    std::map<std::size_t, std::string> pending;  // job -> run id
    int replayed = 0, finished_before = 0;
    for (const std::size_t i : order) {
      json body = api::params_to_json(jobs[i].params);
      if (body.value("preset", "").empty()) body.erase("preset");  // every field is given anyway
      const std::string text = body.dump();
      const auto r = d.call("POST", "/runs", text, {{"Idempotency-Key", reproduce_key(text)}});
      out[i].params = jobs[i].params;
      out[i].tag = jobs[i].tag;
      if (r.status / 100 != 2) {
        out[i].error = "refused by the daemon (" + std::to_string(r.status) + "): " + r.body;
        on_done(i, out[i]);
        continue;
      }
      const json run = json::parse(r.body);
      if (r.get_header_value("Idempotent-Replayed") == "true") {
        ++replayed;
        finished_before += terminal(run.value("status", ""));
      }
      pending[i] = run.at("id").get<std::string>();
    }
    log << "reproduce: " << pending.size() << " runs at " << url << ": " << replayed
        << " submitted before (" << finished_before << " of them finished), "
        << pending.size() - static_cast<std::size_t>(replayed) << " new\n"
        << std::flush;
    while (!pending.empty()) {
      for (auto it = pending.begin(); it != pending.end();) {
        const json run = d.get("/runs/" + it->second);
        if (!terminal(run.value("status", ""))) {
          ++it;
          continue;
        }
        try {
          read_back(d, it->second, run, out[it->first]);
        } catch (const std::exception& e) {
          out[it->first].error = std::string("reading run ") + it->second + " back: " + e.what();
        }
        on_done(it->first, out[it->first]);
        it = pending.erase(it);
      }
      if (!pending.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    return out;
  };
}

}  // namespace granular::service
