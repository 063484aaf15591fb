// A run's observables, their plots and its snapshots: GET /runs/{id}/observables[/{name}]
// (JSON or CSV, raw or bucketed), /plots/{name}.svg, /snapshot.svg and /snapshot.xyz.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <set>
#include <sstream>

#include "granular/api/api.hpp"
#include "granular/api/request.hpp"
#include "granular/plot/svg.hpp"
#include "routes.hpp"

namespace granular::api::detail {
namespace {

// A stored run of a scenario this build does not know lists no declared observables.
const std::vector<scenes::ObservableInfo>& scene_observables(const std::string& scenario) {
  static const std::vector<scenes::ObservableInfo> none;
  return scenes::find_scene(scenario) ? scenes::observables(scenario) : none;
}

const scenes::ObservableInfo* find_observable(const std::string& s, const std::string& name) {
  for (const auto& o : scene_observables(s))
    if (o.name == name) return &o;
  return nullptr;
}

struct ObservableQuery {
  std::optional<double> from, to;
  std::optional<int> max_points;
  bool csv = false;
};

bool parse_observable_query(const Request& req, Response& res, ObservableQuery& q, bool allow_format) {
  if (allow_format ? !check_query(req, res, {"from", "to", "max_points", "format"})
                   : !check_query(req, res, {"from", "to", "max_points"}))
    return false;
  if (!parse_time_bounds(req, res, q.from, q.to)) return false;
  if (q.from && q.to && *q.from > *q.to) {
    param_problem(res, 400, "from", "must not be greater than 'to'");
    return false;
  }
  if (req.has_param("max_points")) {
    const auto v = parse_int(req.get_param_value("max_points"));
    if (!v || *v < 1 || *v > 100000) {
      param_problem(res, 400, "max_points", "must be an integer in [1, 100000]");
      return false;
    }
    q.max_points = static_cast<int>(*v);
  }
  if (req.has_param("format")) {
    const auto f = req.get_param_value("format");
    if (f != "csv" && f != "json") {
      param_problem(res, 400, "format", "must be 'json' or 'csv'");
      return false;
    }
    q.csv = f == "csv";
  } else if (allow_format) {
    const auto accept = req.get_header_value("Accept");
    q.csv = accept.find("text/csv") != std::string::npos && accept.find(kJson) == std::string::npos;
  }
  return true;
}

// What an observable route (p = {id, name}) reads: the run, the observable's unit and the
// query. load_observable answers the problem itself (400 query, 404 run or observable).
struct ObservableTarget {
  storage::RunRow row;
  std::string unit;
  ObservableQuery query;
};

std::optional<ObservableTarget> load_observable(const RouteContext& ctx, const Request& req, Response& res,
                                                const PathParams& p, bool allow_format) {
  ObservableTarget target;
  if (!parse_observable_query(req, res, target.query, allow_format)) return std::nullopt;
  auto row = ctx.load_run(p[0], res);
  if (!row) return std::nullopt;
  target.row = std::move(*row);
  if (const auto* o = find_observable(target.row.scenario, p[1])) {
    target.unit = o->unit;
    return target;
  }
  const auto stored = ctx.backend.store().observable_names(target.row.id);
  if (std::find(stored.begin(), stored.end(), p[1]) != stored.end()) return target;
  param_problem(res, 404, "name", "no observable '" + p[1].substr(0, 60) + "' in this run; see /runs/" + p[0] + "/observables");
  return std::nullopt;
}

void send_buckets(Response& res, json head, const std::vector<storage::Bucket>& buckets, const ObservableQuery& q) {
  if (q.csv) {
    std::string csv = "t_start,t_end,min,max,mean,last,count\n";
    for (const auto& b : buckets)
      csv += fmt17(b.t_start) + "," + fmt17(b.t_end) + "," + fmt17(b.min) + "," + fmt17(b.max) + "," +
             fmt17(b.mean) + "," + fmt17(b.last) + "," + std::to_string(b.count) + "\n";
    res.status = 200;
    return res.set_content(csv, "text/csv");
  }
  json arr = json::array();
  for (const auto& b : buckets)
    arr.push_back({{"t_start", b.t_start}, {"t_end", b.t_end}, {"min", b.min}, {"max", b.max},
                   {"mean", b.mean}, {"last", b.last}, {"count", b.count}});
  head["downsampled"] = true;
  head["max_points"] = *q.max_points;
  head["count"] = arr.size();
  head["buckets"] = std::move(arr);
  send_json(res, 200, head);
}

void send_points(Response& res, json head, const std::vector<storage::SamplePoint>& points, bool csv) {
  if (csv) {
    std::string text = "t,value\n";
    text.reserve(points.size() * 40 + 8);
    for (const auto& pt : points) text += fmt17(pt.t) + "," + fmt17(pt.value) + "\n";
    res.status = 200;
    return res.set_content(text, "text/csv");
  }
  json arr = json::array();
  for (const auto& pt : points) arr.push_back({{"t", pt.t}, {"value", pt.value}});
  head["downsampled"] = false;
  head["count"] = arr.size();
  head["points"] = std::move(arr);
  send_json(res, 200, head);
}

// A full series of more than a page is streamed from the store page by page (chunked), with
// the same bytes send_points() makes, instead of being built in memory: a series of 1e7
// samples took about 7 times its answer's size in RSS.
constexpr int kPage = 4096;

class ReadSlot {  // one of --max-large-reads (taken by the caller), given back with the answer
 public:
  explicit ReadSlot(std::atomic<int>& n) : n_(n) {}
  ReadSlot(const ReadSlot&) = delete;
  ReadSlot& operator=(const ReadSlot&) = delete;
  ~ReadSlot() { --n_; }

 private:
  std::atomic<int>& n_;
};

// Takes over the --max-large-reads slot the caller counted.
void stream_points(const RouteContext& ctx, Response& res, json head, const std::string& run_id,
                   const std::string& name, std::optional<double> from, std::optional<double> to_param, bool csv) {
  auto slot = std::make_shared<ReadSlot>(ctx.large_reads);
  // The exact count (for "count") and the last t, at which the pages stop while the run
  // appends more.
  const auto extent = ctx.backend.store().series_extent(run_id, name, from, to_param);
  std::string prefix, suffix;
  if (csv) {
    prefix = "t,value\n";
  } else {
    head["downsampled"] = false;
    head["count"] = extent.count;
    head["points"] = json::array();
    const auto text = dump(head);
    const auto at = text.find("\"points\":[]");
    prefix = text.substr(0, at + 10);
    suffix = text.substr(at + 10);
  }
  auto after = std::make_shared<double>(from ? std::nextafter(*from, -HUGE_VAL) : -HUGE_VAL);
  auto first = std::make_shared<bool>(true);
  Backend& backend = ctx.backend;
  const double to = extent.t_last;
  res.status = 200;
  res.set_chunked_content_provider(csv ? "text/csv" : kJson, [=, &backend](std::size_t, httplib::DataSink& sink) {
    (void)slot;
    std::string out = *first ? prefix : std::string();
    const auto page = backend.store().series_page(run_id, name, *after, to, kPage);
    out.reserve(out.size() + page.size() * 48);
    for (const auto& pt : page) {
      if (csv) {
        out += fmt17(pt.t) + "," + fmt17(pt.value) + "\n";
      } else {
        if (!*first) out += ',';
        out += dump(json{{"t", pt.t}, {"value", pt.value}});
      }
      *first = false;
    }
    *first = false;
    if (!page.empty()) *after = page.back().t;
    const bool last = page.size() < static_cast<std::size_t>(kPage) || *after >= to;
    if (last) out += suffix;
    if (!out.empty() && !sink.write(out.data(), out.size())) return false;
    if (last) sink.done();
    return true;
  });
}

std::string xyz_of(const scenes::Frame& f, const std::string& run_id) {
  std::ostringstream os;
  const std::size_t n = f.x.size();
  double xmin = 0, xmax = 0, ymin = 0, ymax = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = i < f.radius.size() ? f.radius[i] : 0.0;
    if (i == 0 || f.x[i] - r < xmin) xmin = f.x[i] - r;
    if (i == 0 || f.x[i] + r > xmax) xmax = f.x[i] + r;
    if (i == 0 || f.y[i] - r < ymin) ymin = f.y[i] - r;
    if (i == 0 || f.y[i] + r > ymax) ymax = f.y[i] + r;
  }
  const double lx = std::max(xmax - xmin, 1.0), ly = std::max(ymax - ymin, 1.0);
  os << n << "\n";
  // Extended XYZ comment line: a non-periodic cell around the frame so OVITO/ParaView size
  // the view; species W = wall sphere, G = sphere of a grain.
  os << "Lattice=\"" << fmt17(lx) << " 0 0 0 " << fmt17(ly) << " 0 0 0 1\" Origin=\"" << fmt17(xmin) << " "
     << fmt17(ymin) << " -0.5\" Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3:grain_id:I:1 Time="
     << fmt17(f.t) << " pbc=\"F F F\" run_id=" << run_id << "\n";
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t g = i < f.grain.size() ? f.grain[i] : -1;
    os << (g < 0 ? "W " : "G ") << fmt17(f.x[i]) << " " << fmt17(f.y[i]) << " 0 "
       << fmt17(i < f.radius.size() ? f.radius[i] : 0.0) << " " << fmt17(i < f.vx.size() ? f.vx[i] : 0.0) << " "
       << fmt17(i < f.vy.size() ? f.vy[i] : 0.0) << " 0 " << g << "\n";
  }
  return os.str();
}

}  // namespace

void add_observable_routes(Router& router, const RouteContext& ctx) {
  router.add("GET", "/runs/{id}/observables", [ctx](const Request& req, Response& res, const PathParams& p) {
    if (!check_query(req, res, {})) return;
    const auto row = ctx.load_run(p[0], res);
    if (!row) return;
    const auto stored = ctx.backend.store().observable_names(p[0]);
    json list = json::array();
    std::set<std::string> seen;
    for (const auto& o : scene_observables(row->scenario)) {
      seen.insert(o.name);
      const bool has = std::find(stored.begin(), stored.end(), o.name) != stored.end();
      list.push_back({{"name", o.name}, {"unit", o.unit}, {"description", o.description}, {"has_samples", has},
                      {"links", {{"series", "/runs/" + p[0] + "/observables/" + o.name},
                                 {"csv", "/runs/" + p[0] + "/observables/" + o.name + "?format=csv"},
                                 {"plot", "/runs/" + p[0] + "/plots/" + o.name + ".svg"}}}});
    }
    for (const auto& n : stored)
      if (!seen.count(n))
        list.push_back({{"name", n}, {"unit", ""}, {"description", ""}, {"has_samples", true},
                        {"links", {{"series", "/runs/" + p[0] + "/observables/" + n}}}});
    send_json(res, 200, {{"run_id", p[0]}, {"observables", list}});
  });

  router.add("GET", "/runs/{id}/observables/{name}", [ctx](const Request& req, Response& res, const PathParams& p) {
    const auto target = load_observable(ctx, req, res, p, true);
    if (!target) return;
    const auto& q = target->query;
    json head = {{"run_id", p[0]}, {"name", p[1]}, {"unit", target->unit}};
    if (q.from) head["from"] = *q.from;
    if (q.to) head["to"] = *q.to;
    if (q.max_points)
      return send_buckets(res, std::move(head), ctx.backend.store().series_buckets(p[0], p[1], q.from, q.to, *q.max_points), q);
    // Counting stops past a page, so a refused read costs a page of rows, not the series.
    if (ctx.backend.store().series_extent(p[0], p[1], q.from, q.to, kPage + 1).count <= kPage)
      return send_points(res, std::move(head), ctx.backend.store().series(p[0], p[1], q.from, q.to), q.csv);
    if (++ctx.large_reads > ctx.config.max_large_reads) {
      --ctx.large_reads;
      res.set_header("Retry-After", "1");
      return param_problem(res, 429, "max_points",
                           "this daemon streams at most " + std::to_string(ctx.config.max_large_reads) +
                               " full series at once (--max-large-reads); retry, or ask for buckets with max_points");
    }
    stream_points(ctx, res, std::move(head), p[0], p[1], q.from, q.to, q.csv);
  });

  router.add("GET", "/runs/{id}/plots/{name}.svg", [ctx](const Request& req, Response& res, const PathParams& p) {
    const auto target = load_observable(ctx, req, res, p, false);
    if (!target) return;
    const auto& q = target->query;
    // Plot the bucket means (and the envelope) so the SVG stays small for long runs.
    const auto buckets = ctx.backend.store().series_buckets(p[0], p[1], q.from, q.to, q.max_points.value_or(1000));
    plot::Series mean{p[1], {}, {}, {}, false};
    for (const auto& b : buckets) {
      if (b.count == 0) continue;
      mean.x.push_back(0.5 * (b.t_start + b.t_end));
      mean.y.push_back(b.mean);
    }
    plot::PlotSpec spec;
    spec.title = p[1] + " of run " + p[0] + " (" + target->row.scenario + ", " + target->row.grain_model + ")";
    spec.x_label = "t (T)";
    spec.y_label = target->unit.empty() ? p[1] : p[1] + " (" + target->unit + ")";
    spec.series.push_back(std::move(mean));
    res.status = 200;
    res.set_content(plot::render_plot(spec), "image/svg+xml");
  });

  auto frame_of = [ctx](const Request& req, Response& res, const PathParams& p,
                        std::optional<storage::RunRow>& row) -> std::optional<scenes::Frame> {
    if (!check_query(req, res, {"t"})) return std::nullopt;
    std::optional<double> t;
    if (req.has_param("t")) {
      t = parse_double(req.get_param_value("t"));
      if (!t) {
        param_problem(res, 400, "t", "must be a finite number (simulated time, unit T)");
        return std::nullopt;
      }
    }
    row = ctx.load_run(p[0], res);
    if (!row) return std::nullopt;
    const auto cp = t ? ctx.backend.store().checkpoint_nearest(p[0], *t) : ctx.backend.store().latest_checkpoint(p[0]);
    if (!cp) {
      Problem pr = problem(404, "Not Found", "no saved state of this run yet; states are saved periodically and at the end");
      pr.extra = {{"run_id", p[0]}, {"current_state", row->status}};
      send_problem(res, pr);
      return std::nullopt;
    }
    const auto params = params_from_json(parse_or(row->params, json::object()));
    return scenes::ScenarioRun::restore(params, cp->blob).frame();
  };

  router.add("GET", "/runs/{id}/snapshot.svg", [frame_of](const Request& req, Response& res, const PathParams& p) {
    std::optional<storage::RunRow> row;
    const auto frame = frame_of(req, res, p, row);
    if (!frame) return;
    res.status = 200;
    // render_snapshot appends the frame's time to the title.
    res.set_content(plot::render_snapshot({frame->t, frame->x, frame->y, frame->radius, frame->grain},
                                          "run " + p[0] + " (" + row->scenario + ", " + row->grain_model + ")"),
                    "image/svg+xml");
  });

  router.add("GET", "/runs/{id}/snapshot.xyz", [frame_of](const Request& req, Response& res, const PathParams& p) {
    std::optional<storage::RunRow> row;
    const auto frame = frame_of(req, res, p, row);
    if (!frame) return;
    res.status = 200;
    res.set_header("Content-Disposition", "attachment; filename=\"" + p[0] + ".xyz\"");
    res.set_content(xyz_of(*frame, p[0]), "chemical/x-xyz");
  });
}

}  // namespace granular::api::detail
