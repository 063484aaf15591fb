// Frames of a run: the live frame (GET /runs/{id}/frame.json), the recorded trajectory as
// JSON frames for the web page's player, and streamed as extended XYZ and LAMMPS dump; plus
// the trajectory's share of a submit's estimate and its limit.
#include <cmath>
#include <cstdio>

#include "granular/storage/store.hpp"
#include "routes.hpp"
#include "trajectory_format.hpp"

namespace granular::api::detail {
namespace {

// About 1 MB of stored frames per page read from the store while streaming (decoded, about
// 3 MB of arrays), written frame by frame: a request holds a few MB whatever the trajectory's
// size, and each server thread's malloc arena keeps no more than that.
int frames_per_page(std::int64_t max_spheres) {
  const double per_frame = static_cast<double>(std::max<std::int64_t>(1, max_spheres)) * storage::kTrajectoryBytesPerSphere;
  return static_cast<int>(std::clamp(1e6 / per_frame, 1.0, 256.0));
}

struct TrajectoryStream {
  std::string run_id;
  int page = 1;
  std::int64_t after_step = -1;
  bool xyz = true;
  double from = -1e308, to = 1e308;
};

bool time_window(const Request& req, Response& res, double& from, double& to) {
  std::optional<double> f, t;
  if (!check_query(req, res, {"from", "to"}) || !parse_time_bounds(req, res, f, t)) return false;
  from = f.value_or(-1e308), to = t.value_or(1e308);
  return true;
}

void stream_trajectory(Response& res, Backend& backend, const std::string& run_id, bool xyz, double from, double to) {
  const auto info = backend.store().trajectory_info(run_id);
  auto st = std::make_shared<TrajectoryStream>(TrajectoryStream{run_id, frames_per_page(info.max_spheres), -1, xyz, from, to});
  Backend* b = &backend;
  res.set_header("Content-Disposition",
                 "attachment; filename=\"" + run_id + (xyz ? ".xyz\"" : ".lammpstrj\""));
  res.set_chunked_content_provider(
      xyz ? "chemical/x-extxyz" : "text/plain",
      [st, b](std::size_t, httplib::DataSink& sink) {
        try {
          const auto frames = b->store().frames(st->run_id, st->after_step, st->page, st->from, st->to);
          if (frames.empty() || b->stopping()) {
            sink.done();
            return true;
          }
          std::string text;
          for (const auto& f : frames) {
            text.clear();
            if (st->xyz) append_xyz_frame(text, f, st->run_id);
            else append_lammps_frame(text, f);
            st->after_step = f.step;
            if (!sink.write(text.data(), text.size())) return false;
          }
          return true;
        } catch (const std::exception& e) {
          std::fprintf(stderr, "granulard: trajectory of run %s ended: %s\n", st->run_id.c_str(), e.what());
          return false;
        }
      },
      [st](bool) {});
}

}  // namespace

bool parse_time_bounds(const Request& req, Response& res, std::optional<double>& from, std::optional<double>& to) {
  for (const char* key : {"from", "to"}) {
    if (!req.has_param(key)) continue;
    const auto v = parse_double(req.get_param_value(key));
    if (!v) {
      param_problem(res, 400, key, "must be a finite number (simulated time, unit T)");
      return false;
    }
    (key[0] == 'f' ? from : to) = *v;
  }
  return true;
}

std::optional<Problem> trajectory_estimate(const scenes::ScenarioParams& params, const scenes::Estimate& e,
                                           double max_bytes, json& estimate) {
  const double interval = params.output.trajectory_interval;
  if (!(interval > 0)) {
    estimate["trajectory"] = {{"frames", 0}, {"bytes", 0}};
    return std::nullopt;
  }
  // A frame at t = 0 and one per interval after it (the frames fall on check steps, up to
  // 0.02 T earlier each: a few more); per frame the estimate's mean moving spheres and the
  // wall spheres, which a frame carries too.
  const double frames = std::floor(e.sim_time / interval + 1e-9) + 1.0;
  const double spheres = static_cast<double>(e.spheres) + scenes::setup_cost(params).wall_spheres;
  const double bytes = frames * spheres * storage::kTrajectoryBytesPerSphere;
  estimate["trajectory"] = {{"frames", frames}, {"bytes", std::round(bytes)}, {"interval", interval}, {"spheres", std::round(spheres)}};
  if (bytes <= max_bytes) return std::nullopt;
  char text[320];
  std::snprintf(text, sizeof text,
                "the trajectory would be %.0f frames of about %.0f spheres, %.3g bytes; this daemon stores at most %.3g "
                "bytes per run (--max-trajectory-bytes): raise the interval or shorten the run",
                frames, spheres, bytes, max_bytes);
  return field_problem(422, "Limit exceeded", {{"/output/trajectory_interval", "", text}});
}

void add_frame_routes(Router& router, const RouteContext& ctx) {
  router.add("GET", "/runs/{id}/frame.json", [ctx](const Request& req, Response& res, const PathParams& p) {
    if (!check_query(req, res, {})) return;
    const auto row = ctx.load_run(p[0], res);
    if (!row) return;
    res.set_header("Cache-Control", "no-store");
    bool running = false;
    const auto live = ctx.backend.live_frame(p[0], running);
    if (live && running) {
      json j = frame_json(*live);
      j["run_id"] = p[0], j["source"] = "live";
      return send_json(res, 200, j);
    }
    const auto cp = ctx.backend.store().latest_checkpoint(p[0]);
    if (!cp && live) {  // a run that ended before any save: its last live frame, while kept
      json j = frame_json(*live);
      j["run_id"] = p[0], j["source"] = "last";
      return send_json(res, 200, j);
    }
    if (!cp) {
      Problem pr = problem(404, "Not Found", "no frame of this run: it has not started, or it ended before a state was saved "
                                          "and its last live frame is no longer kept");
      pr.extra = {{"run_id", p[0]}, {"current_state", row->status}};
      return send_problem(res, pr);
    }
    const auto params = params_from_json(parse_or(row->params, json::object()));
    json j = frame_json(scenes::ScenarioRun::restore(params, cp->blob).frame());
    j["run_id"] = p[0], j["source"] = "saved";
    send_json(res, 200, j);
  });

  router.add("GET", "/runs/{id}/trajectory", [ctx](const Request& req, Response& res, const PathParams& p) {
    if (!check_query(req, res, {})) return;
    const auto row = ctx.load_run(p[0], res);
    if (!row) return;
    const auto info = ctx.backend.store().trajectory_info(p[0]);
    const auto params = parse_or(row->params, json::object());
    const auto interval = params.contains("output") ? params["output"].value("trajectory_interval", 0.0) : 0.0;
    const std::string base = "/runs/" + p[0] + "/trajectory";
    send_json(res, 200,
              {{"run_id", p[0]}, {"interval", interval}, {"frames", info.frames}, {"bytes", info.bytes},
               {"max_spheres", info.max_spheres},
               {"links", {{"xyz", base + ".xyz"}, {"lammps", base + ".lammpstrj"}, {"frame", base + "/frames/{k}"}}}});
  });

  router.add("GET", "/runs/{id}/trajectory/frames/{k}", [ctx](const Request& req, Response& res, const PathParams& p) {
    if (!check_query(req, res, {})) return;
    if (!ctx.load_run(p[0], res)) return;
    const auto k = parse_int(p[1]);
    if (!k || *k < 0) return param_problem(res, 400, "k", "must be a frame index 0, 1, ...");
    const auto f = ctx.backend.store().frame_at(p[0], *k);
    if (!f) return param_problem(res, 404, "k", "the run has no frame " + p[1] + " (GET /runs/{id}/trajectory counts them)");
    json j = frame_json(*f);
    j["run_id"] = p[0], j["index"] = *k;
    send_json(res, 200, j);
  });

  router.add("GET", "/runs/{id}/trajectory.xyz", [ctx](const Request& req, Response& res, const PathParams& p) {
    double from = -1e308, to = 1e308;
    if (!time_window(req, res, from, to)) return;
    if (!ctx.load_run(p[0], res)) return;
    stream_trajectory(res, ctx.backend, p[0], true, from, to);
  });

  router.add("GET", "/runs/{id}/trajectory.lammpstrj", [ctx](const Request& req, Response& res, const PathParams& p) {
    double from = -1e308, to = 1e308;
    if (!time_window(req, res, from, to)) return;
    if (!ctx.load_run(p[0], res)) return;
    stream_trajectory(res, ctx.backend, p[0], false, from, to);
  });
}

}  // namespace granular::api::detail
