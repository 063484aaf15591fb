// POST /runs body -> ScenarioParams. Order of precedence: defaults, then the preset,
// then the user's fields. Everything the user sends must be known to the parameter
// table of the chosen scenario; every problem names its field by JSON pointer.
#include "granular/api/request.hpp"

#include <cctype>
#include <cmath>
#include <algorithm>
#include <cstdio>
#include <functional>
#include <limits>
#include <optional>
#include <map>
#include <set>

#include "granular/engine/simulation.hpp"

namespace granular::api {
namespace {

using nlohmann::json;

// Fields handled here rather than through the parameter table (they pick the base).
constexpr std::string_view kScenarioField = "scenario";
constexpr std::string_view kPresetField = "preset";
constexpr std::string_view kSeedField = "seed";
constexpr std::string_view kExecutionField = "execution";
constexpr std::int64_t kMaxInt64 = std::numeric_limits<std::int64_t>::max();

std::string escape_token(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out.push_back(c);
  }
  return out;
}

// Keeps user text in messages short and printable (it is echoed back in JSON).
std::string quote(const std::string& s) {
  std::string out = "'";
  for (std::size_t i = 0; i < s.size() && i < 40; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    out.push_back(c >= 0x20 && c < 0x7f ? static_cast<char>(c) : '?');
  }
  if (s.size() > 40) out += "...";
  return out + "'";
}

std::string type_name(const json& v) {
  switch (v.type()) {
    case json::value_t::null: return "null";
    case json::value_t::object: return "an object";
    case json::value_t::array: return "an array";
    case json::value_t::string: return "a string";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned: return "an integer";
    case json::value_t::number_float: return "a number";
    default: return "an unsupported value";
  }
}

std::string fmt_num(double v) {
  json j = v;
  return j.dump();
}

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (i) out += ", ";
    out += items[i];
  }
  return out;
}

bool has_bounds(const scenes::ParamInfo& info) { return info.max > info.min; }

std::string bounds_text(const scenes::ParamInfo& info) {
  // Built by append: GCC 12 warns falsely (-Wrestrict) on "literal" + std::string&&.
  std::string out = "[";
  out += fmt_num(info.min);
  out += ", ";
  out += fmt_num(info.max);
  out += "]";
  if (!info.unit.empty()) {
    out += ' ';
    out += info.unit;
  }
  return out;
}

struct Walker {
  const std::map<std::string, const scenes::ParamInfo*>& table;
  const std::set<std::string>& other_groups;  // groups only other scenarios have
  scenes::ScenarioParams& params;
  std::vector<Issue> structural;  // 400
  std::vector<Issue> values;      // 422
  std::set<std::string> given;    // pointers the user set

  bool is_group(const std::string& ptr) const {
    auto it = table.lower_bound(ptr + "/");
    return it != table.end() && it->first.compare(0, ptr.size() + 1, ptr + "/") == 0;
  }

  std::vector<std::string> children(const std::string& prefix) const {
    std::set<std::string> names;
    for (auto it = table.lower_bound(prefix + "/"); it != table.end(); ++it) {
      if (it->first.compare(0, prefix.size() + 1, prefix + "/") != 0) break;
      const std::string rest = it->first.substr(prefix.size() + 1);
      names.insert(rest.substr(0, rest.find('/')));
    }
    return {names.begin(), names.end()};
  }

  void walk(const json& obj, const std::string& prefix, int depth) {
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      const std::string& key = it.key();
      if (depth == 0 && (key == kScenarioField || key == kPresetField || key == kExecutionField))
        continue;  // handled by the caller
      const std::string ptr = prefix + "/" + escape_token(key);
      const auto found = table.find(ptr);
      if (found != table.end()) {
        leaf(*found->second, it.value(), ptr);
      } else if (is_group(ptr)) {
        if (!it.value().is_object()) {
          structural.push_back({ptr, "", "must be an object, got " + type_name(it.value())});
        } else if (depth < 4) {
          walk(it.value(), ptr, depth + 1);
        }
      } else if (depth == 0 && other_groups.count(key)) {
        structural.push_back({ptr, "", "unknown field for this scenario: " + quote(key) +
                                           " belongs to another scenario"});
      } else {
        auto known = children(prefix);
        if (depth == 0)
          for (const auto f : {kScenarioField, kPresetField, kExecutionField})
            if (std::find(known.begin(), known.end(), f) == known.end()) known.emplace_back(f);
        structural.push_back({ptr, "", "unknown field " + quote(key) + "; known here: " + join(known)});
      }
    }
  }

  void leaf(const scenes::ParamInfo& info, const json& v, const std::string& ptr) {
    using scenes::ParamType;
    // Each refusal names the field: a wrong JSON type is structural (400), a wrong value of
    // the right type is a value issue (422); a case ends with `return wrong_type(...)`.
    const auto wrong_type = [&](const std::string& expected) {
      structural.push_back({ptr, "", "must be " + expected + ", got " + type_name(v)});
    };
    const auto bad_value = [&](const std::string& message) { values.push_back({ptr, "", message}); };
    switch (info.type) {
      case ParamType::number: {
        if (!v.is_number()) return wrong_type("a number");
        const double d = v.get<double>();
        if (!std::isfinite(d)) return bad_value("must be a finite number");
        if (has_bounds(info) && (d < info.min || d > info.max))
          return bad_value("out of bounds: " + fmt_num(d) + " not in " + bounds_text(info));
        // -0.0 is 0: the same run, so the same canonical JSON and hash.
        scenes::set_param(params, info, scenes::ParamValue{d == 0.0 ? 0.0 : d});
        break;
      }
      case ParamType::integer: {
        std::int64_t n = 0;
        if (v.is_number_unsigned()) {
          const auto u = v.get<std::uint64_t>();
          if (u > static_cast<std::uint64_t>(kMaxInt64)) return bad_value("integer too large");
          n = static_cast<std::int64_t>(u);
        } else if (v.is_number_integer()) {
          n = v.get<std::int64_t>();
        } else if (v.is_number_float()) {
          const double d = v.get<double>();
          // Accept 300.0 for 300, but nothing fractional or beyond int64.
          if (!std::isfinite(d) || d != std::floor(d) || std::fabs(d) > 9.0e15) {
            structural.push_back({ptr, "", "must be an integer, got " + fmt_num(d)});
            return;
          }
          n = static_cast<std::int64_t>(d);
        } else {
          return wrong_type("an integer");
        }
        if (has_bounds(info) && (double(n) < info.min || double(n) > info.max))
          return bad_value("out of bounds: " + std::to_string(n) + " not in " + bounds_text(info));
        scenes::set_param(params, info, scenes::ParamValue{n});
        break;
      }
      case ParamType::boolean:
        if (!v.is_boolean()) return wrong_type("true or false");
        scenes::set_param(params, info, scenes::ParamValue{v.get<bool>()});
        break;
      case ParamType::choice: {
        if (!v.is_string()) return wrong_type("one of " + join(info.choices));
        const auto s = v.get<std::string>();
        if (std::find(info.choices.begin(), info.choices.end(), s) == info.choices.end())
          return bad_value("unknown value " + quote(s) + "; one of " + join(info.choices));
        scenes::set_param(params, info, scenes::ParamValue{s});
        break;
      }
      case ParamType::text:
        if (!v.is_string()) return wrong_type("a string");
        if (v.get_ref<const std::string&>().size() > 200) return bad_value("longer than 200 characters");
        scenes::set_param(params, info, scenes::ParamValue{v.get<std::string>()});
        break;
    }
    given.insert(ptr);
  }
};

/// The request's /execution: how the daemon's executor runs it, which changes no result. So
/// far only /execution/slurm, the run's own Slurm job options over the daemon's --slurm-*
/// flags. Names are what sbatch takes without quoting (letters, digits, _ . -; at most 64),
/// so nothing a request sends reaches sbatch's command line as another option.
struct Execution {
  json value = json::object();
  std::vector<Issue> structural, values;  // 400, 422

  void check(const json& v, const RunLimits& limits) {
    const std::string top = "/" + std::string(kExecutionField);
    if (!v.is_object()) return structural.push_back({top, "", "must be an object, got " + type_name(v)});
    for (const auto& [key, sub] : v.items()) {
      if (key != "slurm") {
        structural.push_back({top + "/" + escape_token(key), "", "unknown field " + quote(key) + "; known here: slurm"});
        continue;
      }
      if (!sub.is_object()) {
        structural.push_back({top + "/slurm", "", "must be an object, got " + type_name(sub)});
        continue;
      }
      if (!limits.slurm_executor)
        values.push_back({top + "/slurm", "", "this daemon's executor is local: Slurm job options need a daemon started "
                                              "with granulard serve --executor slurm"});
      slurm(sub, top + "/slurm");
    }
  }

  void slurm(const json& o, const std::string& at) {
    for (const auto& [key, v] : o.items()) {
      const std::string ptr = at + "/" + escape_token(key);
      if (key == "partition" || key == "account" || key == "qos") {
        if (!v.is_string()) {
          structural.push_back({ptr, "", "must be a string, got " + type_name(v)});
          continue;
        }
        const auto& s = v.get_ref<const std::string&>();
        const bool safe = !s.empty() && s.size() <= 64 && std::all_of(s.begin(), s.end(), [](unsigned char c) {
          return std::isalnum(c) || c == '_' || c == '.' || c == '-';
        });
        if (!safe) values.push_back({ptr, "", "must be 1 to 64 letters, digits, '_', '.' or '-'"});
        else value["slurm"][key] = s;
      } else if (key == "time_limit_minutes") {
        // A year at most: a larger --time is the cluster's to refuse, not a number to overflow.
        if (!v.is_number_integer() && !(v.is_number_float() && v.get<double>() == std::floor(v.get<double>()))) {
          structural.push_back({ptr, "", "must be an integer, got " + type_name(v)});
          continue;
        }
        const double m = v.get<double>();
        if (m < 1 || m > 527040) values.push_back({ptr, "", "out of bounds: " + fmt_num(m) + " not in [1, 527040] minutes"});
        else value["slurm"][key] = static_cast<std::int64_t>(m);
      } else {
        structural.push_back({ptr, "", "unknown field " + quote(key) + "; known here: account, partition, qos, time_limit_minutes"});
      }
    }
  }
};

/// Thrown by DuplicateKeys past kMaxJsonDepth.
struct TooDeep {};

/// A request nests 3 levels (/drum/diameter); anything far deeper is refused as it is read.
/// Each open level keeps its JSON pointer, so 1e5 levels (a body of '[') cost 1e10 bytes.
constexpr std::size_t kMaxJsonDepth = 64;

/// Finds the first key given twice in one object while the body is parsed (JSON allows it
/// and the library keeps the last; a request that says two things is refused instead).
struct DuplicateKeys {
  std::vector<std::string> pointers;  // of each open object or array
  std::vector<bool> is_object;
  std::vector<std::set<std::string>> seen;
  std::string last_key;
  std::optional<std::string> duplicate;

  bool operator()(int, json::parse_event_t event, json& parsed) {
    using E = json::parse_event_t;
    if (event == E::object_start || event == E::array_start) {
      if (pointers.size() >= kMaxJsonDepth) throw TooDeep{};
      std::string ptr;
      if (!pointers.empty()) ptr = pointers.back() + "/" + (is_object.back() ? escape_token(last_key) : std::string("-"));
      pointers.push_back(std::move(ptr));
      is_object.push_back(event == E::object_start);
      seen.emplace_back();
    } else if (event == E::object_end || event == E::array_end) {
      if (!pointers.empty()) pointers.pop_back(), is_object.pop_back(), seen.pop_back();
    } else if (event == E::key && !seen.empty()) {
      last_key = parsed.is_string() ? parsed.get<std::string>() : std::string();
      if (!seen.back().insert(last_key).second && !duplicate) duplicate = pointers.back() + "/" + escape_token(last_key);
    }
    return true;
  }
};

std::map<std::string, const scenes::ParamInfo*> table_map(std::string_view s) {
  std::map<std::string, const scenes::ParamInfo*> m;
  for (const auto& info : scenes::parameter_table(s)) m[info.pointer] = &info;
  return m;
}

std::set<std::string> top_groups(std::string_view s) {
  std::set<std::string> g;
  for (const auto& info : scenes::parameter_table(s)) {
    const auto rest = info.pointer.substr(1);
    const auto slash = rest.find('/');
    if (slash != std::string::npos) g.insert(rest.substr(0, slash));
  }
  return g;
}

std::vector<std::string> scenario_names() { return scenes::scene_names(); }

json value_to_json(const scenes::ParamValue& v) {
  return std::visit([](const auto& x) { return json(x); }, v);
}

}  // namespace

std::variant<ParsedRequest, Problem> parse_run_request(std::string_view body, const RunLimits& limits) {
  json doc;
  DuplicateKeys dup;
  try {
    doc = json::parse(body.begin(), body.end(), std::ref(dup));
  } catch (const TooDeep&) {
    return field_problem(400, "Malformed JSON",
                         {{"", "", "the body nests objects and arrays deeper than " + std::to_string(kMaxJsonDepth) +
                                       " levels"}});
  } catch (const json::parse_error& e) {
    // Our own words and the byte offset; the library's message is not for users.
    return field_problem(400, "Malformed JSON",
                         {{"", "", "the body is not valid JSON (error near byte " + std::to_string(e.byte) + ")"}});
  } catch (const std::exception&) {
    return field_problem(400, "Malformed JSON", {{"", "", "the body is not valid JSON"}});
  }
  if (!doc.is_object())
    return field_problem(400, "Invalid request", {{"", "", "the body must be a JSON object, got " + type_name(doc)}});
  if (dup.duplicate)
    return field_problem(400, "Invalid request", {{*dup.duplicate, "", "given more than once; each field may appear once"}});

  const auto scen_it = doc.find(std::string(kScenarioField));
  if (scen_it == doc.end())
    return field_problem(400, "Invalid request",
                         {{"/scenario", "", "required; one of " + join(scenario_names())}});
  if (!scen_it->is_string())
    return field_problem(400, "Invalid request",
                         {{"/scenario", "", "must be a string (" + join(scenario_names()) + "), got " + type_name(*scen_it)}});
  const std::string scenario = scen_it->get<std::string>();
  if (!scenes::find_scene(scenario))
    return field_problem(422, "Invalid parameters",
                         {{"/scenario", "", "unknown scenario " + quote(scen_it->get<std::string>()) +
                                                "; one of " + join(scenario_names())}});

  const scenes::ScenarioParams defaults{};
  std::string preset_name = defaults.preset;
  bool preset_given = false;
  if (auto p = doc.find(std::string(kPresetField)); p != doc.end()) {
    if (!p->is_string())
      return field_problem(400, "Invalid request", {{"/preset", "", "must be a string, got " + type_name(*p)}});
    preset_name = p->get<std::string>();
    preset_given = true;
  }
  scenes::ScenarioParams params;
  if (auto base = scenes::preset(scenario, preset_name)) {
    params = *base;
  } else if (preset_given) {
    return field_problem(422, "Invalid parameters",
                         {{"/preset", "", "unknown preset " + quote(preset_name) + "; one of " + join(scenes::preset_names())}});
  } else {
    params = scenes::default_params(scenario);
  }
  params.scenario = scenario;
  params.preset = preset_name;
  params.threads = limits.default_threads > 0 ? limits.default_threads : limits.max_threads;

  // The grain model chooses its own defaults (the paper's grains for it: sphere = R ~ N(1, 1)
  // on [0.5, 2] with Haff-Werner friction, scenes::use_model), under the fields given.
  if (auto g = doc.find("grains"); g != doc.end() && g->is_object())
    if (auto m = g->find("model"); m != g->end() && m->is_string()) {
      if (*m == "sphere") scenes::use_model(params, scenes::GrainModel::sphere);
      else if (*m == "composite") scenes::use_model(params, scenes::GrainModel::composite);
    }

  const auto table = table_map(scenario);
  std::set<std::string> other_groups;
  for (const auto& other : scenes::scene_names())
    for (const auto& g : top_groups(other))
      if (!top_groups(scenario).count(g)) other_groups.insert(g);

  Walker w{table, other_groups, params, {}, {}, {}};
  w.walk(doc, "", 0);
  Execution exec;
  if (auto e = doc.find(std::string(kExecutionField)); e != doc.end()) exec.check(*e, limits);
  w.structural.insert(w.structural.end(), exec.structural.begin(), exec.structural.end());
  w.values.insert(w.values.end(), exec.values.begin(), exec.values.end());
  if (!w.structural.empty()) return field_problem(400, "Invalid request", std::move(w.structural));
  if (!w.values.empty()) return field_problem(422, "Invalid parameters", std::move(w.values));

  // Daemon limits, then the scene's own rules (bounds, cross-field).
  std::vector<Issue> limit_issues;
  if (params.grains.count > limits.max_grains)
    limit_issues.push_back({"/grains/count", "", "this daemon accepts at most " + std::to_string(limits.max_grains) +
                                                     " grains per run, got " + std::to_string(params.grains.count)});
  if (w.given.count("/threads") && params.threads > limits.max_threads)
    limit_issues.push_back({"/threads", "", "this daemon grants at most " + std::to_string(limits.max_threads) +
                                                " threads per run (" + limits.threads_source + ")"});
  if (!limit_issues.empty()) return field_problem(422, "Limit exceeded", std::move(limit_issues));

  std::vector<Issue> rule_issues;
  for (const auto& e : scenes::validate(params)) rule_issues.push_back({e.pointer, "", e.message});
  if (!rule_issues.empty()) return field_problem(422, "Invalid parameters", std::move(rule_issues));
  if (auto setup = setup_limit_issues(params, limits); !setup.empty())
    return field_problem(422, "Limit exceeded", std::move(setup));

  ParsedRequest out;
  out.params = params;
  out.resolved = params_to_json(params);
  if (!exec.value.empty()) out.resolved[std::string(kExecutionField)] = exec.value;
  out.param_hash = param_hash(out.resolved, engine::engine_version());
  return out;
}

std::vector<Issue> setup_limit_issues(const scenes::ScenarioParams& params, const RunLimits& limits) {
  const auto c = scenes::setup_cost(params);
  std::vector<Issue> out;
  auto count = [](double v) { return v < 9e18 ? std::to_string(std::llround(v)) : fmt_num(v); };
  auto secs = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.3g", v);
    return std::string(b);
  };
  // The grains or the walls, whichever makes more of the cost, are what to change.
  const std::string driver = c.wall_spheres > c.grain_spheres && !c.wall_pointer.empty() ? c.wall_pointer : "/grains/count";
  if (c.wall_spheres > limits.max_wall_spheres)
    out.push_back({c.wall_pointer.empty() ? "/grains/size_mean" : c.wall_pointer, "",
                   "the walls would take about " + count(c.wall_spheres) + " spheres of the mean grain size; this daemon builds at most " +
                       count(limits.max_wall_spheres) + " (--max-wall-spheres): a smaller " + c.wall_pointer +
                       " or larger /grains/size_mean"});
  else if (c.spheres > limits.max_spheres)
    out.push_back({driver, "", "the scene would hold about " + count(c.spheres) + " spheres (walls and grains); this daemon builds at most " +
                                   count(limits.max_spheres) + " (--max-spheres)"});
  else if (c.seconds > limits.max_setup_seconds)
    out.push_back({driver, "", "building the scene would take about " + secs(c.seconds) + " s; this daemon allows " +
                                   secs(limits.max_setup_seconds) + " s (--max-setup-seconds)"});
  else if (c.bytes > limits.max_setup_bytes)
    out.push_back({driver, "", "the built scene would take about " + count(c.bytes) + " bytes; this daemon allows " +
                                   count(limits.max_setup_bytes) + " (--max-setup-bytes)"});
  return out;
}

json params_to_json(const scenes::ScenarioParams& params) {
  json j = json::object();
  j[std::string(kScenarioField)] = params.scenario;
  j[std::string(kPresetField)] = params.preset;
  j[std::string(kSeedField)] = params.seed;
  for (const auto& info : scenes::parameter_table(params.scenario))
    j[json::json_pointer(info.pointer)] = value_to_json(scenes::get_param(params, info));
  return j;
}

scenes::ScenarioParams params_from_json(const json& resolved) {
  scenes::ScenarioParams p;
  p.scenario = resolved.at(std::string(kScenarioField)).get<std::string>();
  if (!scenes::find_scene(p.scenario)) throw std::runtime_error("stored parameters name an unknown scenario");
  if (resolved.contains(std::string(kPresetField))) p.preset = resolved.at(std::string(kPresetField)).get<std::string>();
  if (resolved.contains(std::string(kSeedField))) p.seed = resolved.at(std::string(kSeedField)).get<std::uint64_t>();
  for (const auto& info : scenes::parameter_table(p.scenario)) {
    const json::json_pointer ptr(info.pointer);
    if (!resolved.contains(ptr)) continue;
    const json& v = resolved.at(ptr);
    switch (info.type) {
      case scenes::ParamType::number: scenes::set_param(p, info, scenes::ParamValue{v.get<double>()}); break;
      case scenes::ParamType::integer: scenes::set_param(p, info, scenes::ParamValue{v.get<std::int64_t>()}); break;
      case scenes::ParamType::boolean: scenes::set_param(p, info, scenes::ParamValue{v.get<bool>()}); break;
      case scenes::ParamType::choice:
      case scenes::ParamType::text: scenes::set_param(p, info, scenes::ParamValue{v.get<std::string>()}); break;
    }
  }
  return p;
}

std::string param_hash(const json& resolved, std::string_view engine_version) {
  json p = resolved;
  // None changes the physics: threads must not (deterministic engine) and the preset
  // name is only a shorthand for values that are all resolved here.
  p.erase(std::string(kPresetField));
  p.erase("threads");
  p.erase(std::string(kExecutionField));  // where the run executes, not what it computes
  json seed = p.contains(std::string(kSeedField)) ? p[std::string(kSeedField)] : json();
  const json identity = {{"params", p}, {"seed", seed}, {"engine_version", std::string(engine_version)}};
  return sha256_hex(identity.dump(-1, ' ', false, json::error_handler_t::replace));
}

std::string canonical_body(std::string_view body) {
  json doc = json::parse(body.begin(), body.end(), nullptr, false);
  if (doc.is_discarded()) return "";
  return doc.dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace granular::api
