// The OpenAPI entries of the frame routes (routes_frames.cpp), kept beside them.
#include "routes.hpp"

namespace granular::api::detail {

void add_frame_paths(json& paths, const json& run_id) {
  auto problem = [] { return json{{"$ref", "#/components/responses/Problem"}}; };
  auto errors = [&](std::initializer_list<int> codes) {
    json r = json::object();
    for (int c : codes) r[std::to_string(c)] = problem();
    return r;
  };
  auto ok = [&](const std::string& what, const std::string& type, std::initializer_list<int> codes) {
    json r = errors(codes);
    r["200"] = {{"description", what}, {"content", {{type, {{"schema", {{"type", type == "application/json" ? "object" : "string"}}}}}}}};
    return r;
  };
  const json frame_fields =
      "{run_id, source, t, step, spheres, x[], y[], radius[], vx[], vy[], wz[] (angular velocity, 1/T), "
      "grain[] (-1 for walls), kind[] (grain_sphere or wall)}";
  paths["/runs/{id}/frame.json"]["get"] = {
      {"operationId", "liveFrame"},
      {"summary", "The latest picture of the grains: while the run runs, the frame the daemon keeps at the sampling "
                  "interval (source live); else the latest saved state (source saved), or for a run that "
                  "ended before any save its last live frame while the daemon keeps it (source last). " + frame_fields.get<std::string>()},
      {"parameters", json::array({run_id})},
      {"responses", ok("the frame", "application/json", {401, 404})}};
  paths["/runs/{id}/trajectory"]["get"] = {
      {"operationId", "trajectoryInfo"},
      {"summary", "The recorded trajectory (/output/trajectory_interval): interval, frames, bytes, max_spheres, links"},
      {"parameters", json::array({run_id})},
      {"responses", ok("frame count and size", "application/json", {401, 404})}};
  paths["/runs/{id}/trajectory/frames/{k}"]["get"] = {
      {"operationId", "trajectoryFrame"},
      {"summary", "Frame k (0 = the first) of the trajectory as JSON, as frame.json: what the web page plays"},
      {"parameters", json::array({run_id, {{"name", "k"}, {"in", "path"}, {"required", true},
                                           {"schema", {{"type", "integer"}, {"minimum", 0}}}}})},
      {"responses", ok("the frame", "application/json", {400, 401, 404})}};
  const json window = json::array(
      {run_id,
       {{"name", "from"}, {"in", "query"}, {"required", false}, {"description", "first simulated time (inclusive)"}, {"schema", {{"type", "number"}}}},
       {{"name", "to"}, {"in", "query"}, {"required", false}, {"description", "last simulated time (inclusive)"}, {"schema", {{"type", "number"}}}}});
  paths["/runs/{id}/trajectory.xyz"]["get"] = {
      {"operationId", "trajectoryXyz"},
      {"summary", "Every recorded frame as extended XYZ, streamed (ASE, OVITO): species C (grain sphere) or Fe (wall), "
                  "Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3:omega:R:3:grain_id:I:1:kind:S:1, Lattice and "
                  "Origin around the frame, pbc=\"F F F\", Time, Step; the sphere count may change between frames"},
      {"parameters", window},
      {"responses", ok("extended XYZ", "chemical/x-extxyz", {401, 404})}};
  paths["/runs/{id}/trajectory.lammpstrj"]["get"] = {
      {"operationId", "trajectoryLammps"},
      {"summary", "Every recorded frame as a LAMMPS dump, streamed (OVITO, ParaView, MDAnalysis): ITEM: TIMESTEP, "
                  "NUMBER OF ATOMS, BOX BOUNDS ff ff ff, ATOMS id type mol x y z radius vx vy vz omegax omegay omegaz "
                  "(type 1 grain sphere, 2 wall; mol = grain id + 1, 0 for walls; ids follow a sphere across frames)"},
      {"parameters", window},
      {"responses", ok("LAMMPS dump", "text/plain", {401, 404})}};
}

}  // namespace granular::api::detail
