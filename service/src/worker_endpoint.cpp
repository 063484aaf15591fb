// The worker endpoint: a Slurm job's `granulard worker` delivers its run's records here, on
// a server apart from the public API (its own port, body limit and authentication). A request
// is taken only with the run's current attempt and that attempt's token; every record carries
// k, the number of records of the attempt before it, so a record resent after a lost answer
// (or ingested from the spool after it arrived) is taken once and a gap is refused.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "granular/api/api.hpp"
#include "granular/api/request.hpp"
#include "granular/service/event_types.hpp"
#include "granular/service/scheduler.hpp"
#include "frames.hpp"
#include "slurm_internal.hpp"

namespace granular::service {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

WorkerAnswer problem(int status, const std::string& detail) {
  WorkerAnswer a;
  a.status = status;
  a.content_type = "application/problem+json";
  a.body = json{{"status", status}, {"detail", detail}}.dump();
  return a;
}

WorkerAnswer ok(json body = json::object()) {
  WorkerAnswer a;
  a.body = body.dump();
  return a;
}

template <class T>
std::optional<T> number_of(const std::map<std::string, std::string>& q, const std::string& key) {
  auto it = q.find(key);
  if (it == q.end()) return std::nullopt;
  T v{};
  const auto& s = it->second;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

// The types a worker may record: what drive_run emits. The submission, the cancel and the
// executor's own job events are the daemon's.
bool worker_may_emit(const std::string& type) {
  static const char* const kTypes[] = {"started",     "resumed", "progress", "completed", "failed",
                                       "interrupted", "warning", "checkpoint_skipped"};
  for (const char* t : kTypes)
    if (type == t) return true;
  return is_domain_event_type(type);
}

std::vector<double> doubles(const json& a, const char* name, std::size_t n) {
  if (!a.contains(name) || !a[name].is_array() || a[name].size() != n)
    throw std::invalid_argument(std::string("frame field '") + name + "' must be an array of one entry per sphere");
  std::vector<double> out;
  out.reserve(n);
  for (const auto& v : a[name]) {
    if (!v.is_number()) throw std::invalid_argument(std::string("frame field '") + name + "' must hold numbers");
    out.push_back(v.get<double>());
  }
  return out;
}

storage::TrajectoryFrame frame_from_json(const json& f) {
  if (!f.is_object() || !f.contains("step") || !f["step"].is_number_integer() || !f.contains("t") ||
      !f["t"].is_number() || !f.contains("x") || !f["x"].is_array())
    throw std::invalid_argument("a frame needs integer 'step', number 't' and arrays");
  storage::TrajectoryFrame out;
  out.step = f["step"].get<std::int64_t>();
  out.t = f["t"].get<double>();
  const std::size_t n = f["x"].size();
  out.x = doubles(f, "x", n);
  out.y = doubles(f, "y", n);
  out.vx = doubles(f, "vx", n);
  out.vy = doubles(f, "vy", n);
  out.wz = doubles(f, "wz", n);
  out.radius = doubles(f, "radius", n);
  for (double g : doubles(f, "grain", n)) out.grain.push_back(static_cast<std::int64_t>(g));
  for (double k : doubles(f, "kind", n)) out.kind.push_back(k == 0 ? 0 : 1);
  return out;
}

}  // namespace

fs::path attempt_spool(const fs::path& run_dir, int attempt) { return run_dir / ("a" + std::to_string(attempt)); }

std::string encode_spooled(const WorkerOp& op) {
  return json{{"kind", op.kind}, {"k", op.k}, {"query", op.query}}.dump() + "\n" + op.body;
}

std::optional<WorkerOp> decode_spooled(const std::string& text) {
  const auto nl = text.find('\n');
  if (nl == std::string::npos) return std::nullopt;
  const json h = json::parse(text.substr(0, nl), nullptr, false);
  if (!h.is_object() || !h.contains("kind") || !h["kind"].is_string() || !h.contains("k") ||
      !h["k"].is_number_integer() || !h.contains("query") || !h["query"].is_object())
    return std::nullopt;
  WorkerOp op;
  op.kind = h["kind"].get<std::string>();
  op.k = h["k"].get<std::int64_t>();
  for (const auto& [key, v] : h["query"].items())
    if (v.is_string()) op.query[key] = v.get<std::string>();
  op.body = text.substr(nl + 1);
  return op;
}

WorkerAnswer Scheduler::worker_op(const WorkerOp& op, bool spooled) {
  std::shared_ptr<RunState> st;
  {
    std::lock_guard lock(mu_);
    auto it = runs_.find(op.run_id);
    if (it != runs_.end()) st = it->second;
  }
  if (!st) return problem(404, "run " + op.run_id + " has no job of this daemon (ended, cancelled or unknown)");
  std::lock_guard lock(st->m);
  if (!spooled && !api::constant_time_equal(api::sha256_hex(op.token), st->token_sha256))
    return problem(401, "the token is not this run's");
  if (op.attempt != st->attempt || st->job_id.empty())
    return problem(409, "attempt " + std::to_string(op.attempt) + " is not the run's current one (" +
                            std::to_string(st->attempt) + "): another job has taken the run over");
  // After a cancel the executor's scancel ends the job and records "cancelled": what the
  // worker sends until then is taken and dropped, so that it does not exit on a refusal
  // first (a job that ends by itself is FAILED or COMPLETED in Slurm, not CANCELLED).
  if (st->cancel && op.kind != "start" && op.kind != "get_checkpoint") return ok({{"cancelled", true}});
  const std::string& id = op.run_id;
  try {
    if (op.kind == "start") {
      const auto row = store_.run(id);
      if (!row) return problem(404, "no run " + id);
      const auto& o = options_;
      return ok({{"params", json::parse(row->params)}, {"status", row->status}, {"progress", row->progress},
                 {"records", st->worker_records}, {"threads_per_run", o.threads_per_run},
                 {"trajectory_bytes", store_.trajectory_info(id).bytes},
                 {"max_body", options_.slurm->worker_max_body}, {"options", recording_options_to_json(o)}});
    }
    if (op.kind == "get_checkpoint") {
      const auto back = number_of<int>(op.query, "back");
      if (!back || *back < 0) return problem(400, "query 'back' must be an integer >= 0");
      std::optional<storage::Checkpoint> cp;
      try {
        cp = store_.checkpoint_back(id, *back);
      } catch (const storage::CorruptCheckpointError& e) {
        return problem(422, std::string("corrupt: ") + e.what());
      }
      if (!cp) return problem(404, "no checkpoint " + std::to_string(*back) + " back");
      WorkerAnswer a;
      a.content_type = "application/octet-stream";
      a.body.assign(cp->blob.begin(), cp->blob.end());
      char t[40];
      std::snprintf(t, sizeof t, "%.17g", cp->sim_time);
      a.headers = {{"X-Step", std::to_string(cp->step)}, {"X-Sim-Time", t}};
      return a;
    }
    if (op.kind == "frames") {
      const json body = json::parse(op.body, nullptr, false);
      if (!body.is_object() || !body.contains("frames") || !body["frames"].is_array())
        return problem(400, "body must be {\"frames\": [...]}");
      std::vector<storage::TrajectoryFrame> frames;
      for (const auto& f : body["frames"]) frames.push_back(frame_from_json(f));
      store_.put_frames(id, frames);  // a frame stored already is replaced: a resend is harmless
      return ok();
    }
    if (op.kind == "live") {
      // The job's live picture (GET /runs/{id}/frame.json), as a local run's: memory only.
      const json body = json::parse(op.body, nullptr, false);
      live_->publish(id, scene_frame(frame_from_json(body)));
      return ok();
    }
    if (op.kind == "discard_frames") {
      const auto after = number_of<std::int64_t>(op.query, "after");
      if (!after) return problem(400, "query 'after' must be an integer");
      store_.discard_frames_after(id, *after);
      return ok();
    }
    if (op.kind != "event" && op.kind != "samples" && op.kind != "checkpoint")
      return problem(404, "no worker request '" + op.kind + "'");
    if (op.k < 0) return problem(400, "query 'k' (the attempt's records before this one) is required");
    if (op.k < st->worker_records) return ok({{"duplicate", true}});
    if (op.k > st->worker_records)
      return problem(409, "record " + std::to_string(op.k) + " arrived before record " +
                              std::to_string(st->worker_records));
    storage::EventRecord rec;
    if (op.kind == "event") {
      const json body = json::parse(op.body, nullptr, false);
      if (!body.is_object() || !body.contains("type") || !body["type"].is_string() || !body.contains("payload") ||
          !body["payload"].is_object())
        return problem(400, "body must be {\"type\": string, \"payload\": object}");
      const auto type = body["type"].get<std::string>();
      if (!worker_may_emit(type)) return problem(422, "a worker does not record '" + type + "' events");
      rec = store_.append(id, st->version, type, body["payload"].dump());
    } else if (op.kind == "samples") {
      const json body = json::parse(op.body, nullptr, false);
      if (!body.is_object() || !body.contains("samples") || !body["samples"].is_array())
        return problem(400, "body must be {\"samples\": [[name, t, value], ...]}");
      std::vector<storage::SampleRow> rows;
      for (const auto& s : body["samples"]) {
        if (!s.is_array() || s.size() != 3 || !s[0].is_string() || !s[1].is_number() || !s[2].is_number())
          return problem(400, "a sample is [name, t, value]");
        rows.push_back({s[0].get<std::string>(), s[1].get<double>(), s[2].get<double>()});
      }
      rec = store_.append_samples(id, st->version, rows);
    } else {
      const auto step = number_of<std::int64_t>(op.query, "step");
      const auto it = op.query.find("sim_time");
      char* end = nullptr;
      const double sim_time = it == op.query.end() ? NAN : std::strtod(it->second.c_str(), &end);
      if (!step || *step < 0 || !std::isfinite(sim_time) || !end || *end != '\0')
        return problem(400, "queries 'step' (integer >= 0) and 'sim_time' (finite) are required");
      storage::Checkpoint cp{id, *step, sim_time, std::vector<std::uint8_t>(op.body.begin(), op.body.end())};
      rec = store_.put_checkpoint(id, st->version, cp);
    }
    took(*st, id, rec);
    ++st->worker_records;
    // The run is over in the store: frame.json shows its saved state from now on, not the
    // live picture the slot would keep until it notices the job's end.
    if (op.kind == "event" && (rec.type == "completed" || rec.type == "failed" || rec.type == "interrupted"))
      live_->retire(id);
    return ok({{"seq", rec.seq}});
  } catch (const storage::InvalidInputError& e) {
    return problem(422, e.what());
  } catch (const storage::ConflictError& e) {
    return problem(409, e.what());
  } catch (const storage::BusyError& e) {
    return problem(503, e.what());
  } catch (const std::invalid_argument& e) {
    return problem(400, e.what());
  } catch (const nlohmann::json::exception& e) {
    return problem(400, e.what());
  }
}

void Scheduler::ingest_spool(const std::string& id, int attempt) {
  const auto dir = attempt_spool(run_spool(*options_.slurm, id), attempt);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".op") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  int taken = 0;
  for (const auto& f : files) {
    auto op = decode_spooled(read_whole_file(f));
    if (!op) {
      std::fprintf(stderr, "granulard: run %s: spooled record %s is unreadable; left in place\n", id.c_str(),
                   f.filename().c_str());
      break;
    }
    op->run_id = id;
    op->attempt = attempt;
    const auto a = worker_op(*op, true);
    if (a.status != 200) {
      std::fprintf(stderr, "granulard: run %s: spooled record %s refused (%d %s)\n", id.c_str(),
                   f.filename().c_str(), a.status, a.body.c_str());
      break;
    }
    fs::remove(f, ec);
    ++taken;
  }
  if (taken) std::fprintf(stderr, "granulard: run %s: ingested %d spooled record(s) of attempt %d\n", id.c_str(), taken, attempt);
}

void install_worker_endpoint(httplib::Server& server, Scheduler& scheduler, const SlurmOptions& options) {
  server.set_payload_max_length(options.worker_max_body);
  server.set_read_timeout(60, 0);
  server.set_write_timeout(60, 0);
  const std::size_t max_body = options.worker_max_body;
  auto to_op = [](const httplib::Request& req, const std::string& kind) {
    WorkerOp op;
    op.run_id = req.matches[1];
    op.kind = kind;
    const auto auth = req.get_header_value("Authorization");
    if (auth.rfind("Bearer ", 0) == 0) op.token = auth.substr(7);
    const auto attempt = req.get_header_value("X-Granulard-Attempt");
    std::from_chars(attempt.data(), attempt.data() + attempt.size(), op.attempt);
    for (const auto& [k, v] : req.params) op.query[k] = v;
    if (auto k = number_of<std::int64_t>(op.query, "k")) op.k = *k;
    return op;
  };
  auto answer = [](httplib::Response& res, const WorkerAnswer& a) {
    res.status = a.status;
    for (const auto& [k, v] : a.headers) res.set_header(k, v);
    res.set_content(a.body, a.content_type);
  };
  const std::string prefix = R"(/worker/v1/runs/(r[0-9a-f]{16})/)";
  server.Get(prefix + "(start|checkpoint)", [&scheduler, to_op, answer](const httplib::Request& req, httplib::Response& res) {
    answer(res, scheduler.worker_op(to_op(req, req.matches[2] == "start" ? "start" : "get_checkpoint")));
  });
  server.Post(prefix + "(events|samples|checkpoint|frames|discard_frames|live)",
              [&scheduler, to_op, answer, max_body](const httplib::Request& req, httplib::Response& res,
                                                    const httplib::ContentReader& read) {
                auto op = to_op(req, req.matches[2] == "events" ? "event" : std::string(req.matches[2]));
                bool over = false;
                // read() is false when httplib itself refused the body: a Content-Length over
                // the limit (it skips the body and would answer 413, but this answer wins) or
                // a broken connection. Either way there is no record to take.
                const bool whole = read([&](const char* data, std::size_t n) {
                  if (op.body.size() + n > max_body) return !(over = true);
                  op.body.append(data, n);
                  return true;
                });
                if (over || !whole)
                  return answer(res, problem(413, "the body is over --worker-max-body (" + std::to_string(max_body) +
                                                      " bytes) or was cut off"));
                answer(res, scheduler.worker_op(op));
              });
  server.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
    res.status = 500;
    res.set_content(R"({"status":500,"detail":"internal error; see the daemon's log"})", "application/problem+json");
  });
}

}  // namespace granular::service
