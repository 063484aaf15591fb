// Text forms of frames: extended XYZ (ASE, OVITO) and the LAMMPS dump (OVITO, ParaView,
// MDAnalysis), one frame at a time so a trajectory is written while it is read; and the
// JSON form the web page draws and plays.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "granular/scenes/scenario.hpp"
#include "granular/storage/store.hpp"

namespace granular::api::detail {

/// Element symbols per kind, because readers accept only chemical symbols as species; the
/// kind itself is the `kind` property (grain_sphere, wall).
inline constexpr const char* kSpecies[] = {"C", "Fe"};
inline constexpr const char* kKindNames[] = {"grain_sphere", "wall"};

/// Appends one extended XYZ frame (count line, comment line, one line per sphere).
void append_xyz_frame(std::string& out, const storage::TrajectoryFrame& f, const std::string& run_id);
/// Appends one LAMMPS dump frame (ITEM: TIMESTEP ... ITEM: ATOMS id type mol x y z ...).
void append_lammps_frame(std::string& out, const storage::TrajectoryFrame& f);

nlohmann::json frame_json(const storage::TrajectoryFrame& f);
nlohmann::json frame_json(const scenes::Frame& f);

}  // namespace granular::api::detail
