// The engine's checkpoint: the versioned layout of a run's full state (configuration, Gear
// derivatives, walls, friction history, energy books) written and read with codec.hpp.
//
// Versions: 1; 2 added integrator.tolerance and the intra-grain overlap; 3 the renumbering
// interval; 4 the normal law's keyword and own parameters (older blobs: "linear"); 5 the implicit
// solver's tolerance (older blobs: 0, the relative criterion they ran with); 6 the gravity ramp
// and its work (older blobs: none); 7 the literal damping's two books, written only for a run
// of that law (older blobs: zero, their runs' net alone); 8 implicit_damping's last v_1/2, from
// which the next step's first solve starts (older blobs: a cold start). Every older version still loads (tests/engine/fixtures holds blobs of engine 1.3.0).
#include <cmath>
#include <cstddef>
#include <cstring>
#include <stdexcept>
#include <string>

#include "simulation_impl.hpp"

namespace granular::engine {

namespace {

constexpr std::uint32_t kMagic = 0x4C4E5247;  // "GRNL"

// GrainInfo has padding bytes; a raw copy would put indeterminate bytes in the blob, so
// equal states could give unequal blobs. Same layout (ByteReader::vec reads it back), padding zeroed.
void put_grains(ByteWriter& w, const std::vector<GrainInfo>& v) {
  w.put<std::uint64_t>(v.size());
  for (const GrainInfo& g : v) {
    std::uint8_t image[sizeof(GrainInfo)] = {};
    std::memcpy(image + offsetof(GrainInfo, id), &g.id, sizeof g.id);
    std::memcpy(image + offsetof(GrainInfo, composite), &g.composite, sizeof g.composite);
    std::memcpy(image + offsetof(GrainInfo, first_sphere), &g.first_sphere, sizeof g.first_sphere);
    std::memcpy(image + offsetof(GrainInfo, sphere_count), &g.sphere_count, sizeof g.sphere_count);
    w.raw(image, sizeof image);
  }
}

void write_config(ByteWriter& w, const SimulationConfig& c) {
  w.put(c.contact.Y); w.put(c.contact.gamma); w.put<std::uint8_t>(c.contact.clip_attractive);
  w.put(c.contact.gamma_s); w.put(c.contact.mu); w.put(c.contact.k_t);
  w.put(c.spring.alpha); w.put(c.spring.gamma_sp);
  w.put(c.gravity.x); w.put(c.gravity.y);
  w.put<std::uint8_t>(c.effects.gravity); w.put<std::uint8_t>(c.effects.springs);
  w.put<std::int32_t>(static_cast<std::int32_t>(c.effects.friction));
  w.put<std::uint8_t>(c.effects.rotation); w.put<std::uint8_t>(c.effects.moving_walls);
  w.put<std::int32_t>(static_cast<std::int32_t>(c.integrator.scheme));
  w.put<std::int32_t>(static_cast<std::int32_t>(c.integrator.corrector));
  w.put(c.integrator.dt); w.put(c.integrator.safety);
  w.put(c.health.max_overlap_fraction); w.put(c.health.max_energy_gain);
  w.put<std::int32_t>(c.threads);
  w.put(c.integrator.tolerance);
  w.put<std::uint64_t>(c.reorder_interval);
  w.str(c.contact.normal_law);
  w.put<std::uint64_t>(c.contact.normal_params.size());
  for (const auto& [name, value] : c.contact.normal_params) {
    w.str(name);
    w.put(value);
  }
  w.put(c.integrator.solver_tolerance);
  w.put(c.gravity_ramp);
}

SimulationConfig read_config(ByteReader& rd) {
  SimulationConfig c;
  c.contact.Y = rd.get<double>(); c.contact.gamma = rd.get<double>(); c.contact.clip_attractive = rd.get<std::uint8_t>() != 0;
  c.contact.gamma_s = rd.get<double>(); c.contact.mu = rd.get<double>(); c.contact.k_t = rd.get<double>();
  c.spring.alpha = rd.get<double>(); c.spring.gamma_sp = rd.get<double>();
  c.gravity.x = rd.get<double>(); c.gravity.y = rd.get<double>();
  c.effects.gravity = rd.get<std::uint8_t>() != 0; c.effects.springs = rd.get<std::uint8_t>() != 0;
  const auto fr = rd.get<std::int32_t>();
  if (fr < 0 || fr > 2) rd.fail("bad friction model");
  c.effects.friction = static_cast<FrictionModel>(fr);
  c.effects.rotation = rd.get<std::uint8_t>() != 0; c.effects.moving_walls = rd.get<std::uint8_t>() != 0;
  const auto sc = rd.get<std::int32_t>();
  if (sc < 0 || sc > 5) rd.fail("bad scheme");
  c.integrator.scheme = static_cast<Scheme>(sc);
  const auto co = rd.get<std::int32_t>();
  if (co < 0 || co > 1) rd.fail("bad corrector");
  c.integrator.corrector = static_cast<Corrector>(co);
  c.integrator.dt = rd.get<double>(); c.integrator.safety = rd.get<double>();
  c.health.max_overlap_fraction = rd.get<double>(); c.health.max_energy_gain = rd.get<double>();
  c.threads = rd.get<std::int32_t>();
  if (rd.version() >= 2) c.integrator.tolerance = rd.get<double>();
  if (rd.version() >= 3) c.reorder_interval = rd.get<std::uint64_t>();
  if (rd.version() >= 4) {
    c.contact.normal_law = rd.str();
    const auto count = rd.get<std::uint64_t>();
    if (count > 64) rd.fail("bad normal law parameter count");
    for (std::uint64_t k = 0; k < count; ++k) {
      std::string name = rd.str();
      c.contact.normal_params[std::move(name)] = rd.get<double>();
    }
    try {
      (void)resolve_normal_law(c.contact);
    } catch (const std::invalid_argument& e) {
      rd.fail(e.what());
    }
  }
  c.integrator.solver_tolerance = rd.version() >= 5 ? rd.get<double>() : 0.0;
  if (rd.version() >= 6) {
    c.gravity_ramp = rd.get<double>();
    if (!(c.gravity_ramp >= 0.0) || !std::isfinite(c.gravity_ramp)) rd.fail("bad gravity ramp");
  }
  return c;
}

}  // namespace

std::vector<std::uint8_t> SimulationImpl::save() const {
  ByteWriter w(kMagic, kCheckpointVersion);
  write_config(w, cfg);
  w.put(dt_); w.put(time_); w.put(step_);
  w.put<std::uint8_t>(prepared); w.put<std::uint8_t>(derivs_ready); w.put<std::uint8_t>(prepared_dirty);
  w.put(ps.next_grain_id); w.put(ps.next_uid);
  put_grains(w, ps.grains); w.vec(ps.grain_L);
  w.vec(ps.x); w.vec(ps.y); w.vec(ps.vx); w.vec(ps.vy); w.vec(ps.r); w.vec(ps.m);
  for (int k = 0; k < ps.nd; ++k) { w.vec(ps.dx[k]); w.vec(ps.dy[k]); }
  if (rotation()) { w.vec(ps.th); w.vec(ps.om); for (int k = 0; k < ps.nd; ++k) w.vec(ps.dth[k]); }
  w.vec(ps.grain_id); w.vec(ps.grain_index); w.vec(ps.uid);
  w.vec(walls.wx); w.vec(walls.wy); w.vec(walls.wr); w.vec(walls.wx0); w.vec(walls.wy0); w.vec(walls.wmotion);
  if (moving()) { w.vec(walls.wvx); w.vec(walls.wvy); w.vec(walls.wspin); }
  w.vec(walls.motions); w.vec(walls.motion_phi);
  // Friction springs, keyed by stable ids (the list itself is rebuilt on load).
  w.vec(history() && nl_valid ? ContactHistory::collect(nl, ps.uid, hist.slot) : hist.store);
  w.put(skin);
  w.put(books.dissipated); w.put(books.wall_work); w.put(books.inserted); w.put(books.removed);
  w.put(books.E_start); w.put(books.E_grav_start); w.put(books.E_free_start);
  w.put(last_max_ovl); w.put(last_mean_ovl); w.put<std::uint64_t>(last_contacts);
  w.put(last_max_intra_ovl);
  w.put(books.gravity_work);
  if (injects) {
    w.put(books.literal_dissipated);
    w.put(books.literal_injected);
  }
  w.vec(user_data);
  // Only where the next step reads it (implicit_step.cpp: frictionless or without Haff-Werner).
  const bool vhalf = cfg.integrator.scheme == Scheme::implicit_damping && cfg.effects.friction != FrictionModel::haff_werner &&
                     imp.vhalf_uid == ps.uid && imp.ox.size() == ps.n();
  w.put<std::uint8_t>(vhalf);
  if (vhalf) {
    w.vec(imp.ox); w.vec(imp.oy);
    if (rotation()) w.vec(imp.ou);
  }
  return std::move(w).take();
}

std::unique_ptr<SimulationImpl> SimulationImpl::load(std::span<const std::uint8_t> blob) {
  ByteReader rd(blob, kMagic, 1, kCheckpointVersion, "checkpoint");
  auto s = std::make_unique<SimulationImpl>(read_config(rd));
  Particles& p = s->ps;
  Walls& w = s->walls;
  s->dt_ = rd.get<double>(); s->time_ = rd.get<double>(); s->step_ = rd.get<std::uint64_t>();
  s->prepared = rd.get<std::uint8_t>() != 0; s->derivs_ready = rd.get<std::uint8_t>() != 0;
  s->prepared_dirty = rd.get<std::uint8_t>() != 0;
  p.next_grain_id = rd.get<std::int64_t>(); p.next_uid = rd.get<std::uint32_t>();
  rd.vec(p.grains); rd.vec(p.grain_L);
  rd.vec(p.x); rd.vec(p.y); rd.vec(p.vx); rd.vec(p.vy); rd.vec(p.r); rd.vec(p.m);
  for (int k = 0; k < p.nd; ++k) { rd.vec(p.dx[k]); rd.vec(p.dy[k]); }
  if (s->rotation()) { rd.vec(p.th); rd.vec(p.om); for (int k = 0; k < p.nd; ++k) rd.vec(p.dth[k]); }
  rd.vec(p.grain_id); rd.vec(p.grain_index); rd.vec(p.uid);
  rd.vec(w.wx); rd.vec(w.wy); rd.vec(w.wr); rd.vec(w.wx0); rd.vec(w.wy0); rd.vec(w.wmotion);
  if (s->moving()) { rd.vec(w.wvx); rd.vec(w.wvy); rd.vec(w.wspin); }
  rd.vec(w.motions); rd.vec(w.motion_phi);
  rd.vec(s->hist.store);
  s->skin = rd.get<double>();
  EnergyBooks& b = s->books;
  b.dissipated = rd.get<double>(); b.wall_work = rd.get<double>();
  b.inserted = rd.get<double>(); b.removed = rd.get<double>();
  b.E_start = rd.get<double>(); b.E_grav_start = rd.get<double>(); b.E_free_start = rd.get<double>();
  s->last_max_ovl = rd.get<double>(); s->last_mean_ovl = rd.get<double>();
  s->last_contacts = static_cast<std::size_t>(rd.get<std::uint64_t>());
  if (rd.version() >= 2) s->last_max_intra_ovl = rd.get<double>();
  if (rd.version() >= 6) b.gravity_work = rd.get<double>();
  if (rd.version() >= 7 && s->injects) {
    b.literal_dissipated = rd.get<double>();
    b.literal_injected = rd.get<double>();
  }
  rd.vec(s->user_data);
  const std::size_t N = p.x.size();
  if (rd.version() >= 8 && rd.get<std::uint8_t>() != 0) {
    auto& m = s->imp;
    rd.vec(m.ox); rd.vec(m.oy);
    if (s->rotation()) rd.vec(m.ou);
    if (m.ox.size() != N || m.oy.size() != N || m.ou.size() != (s->rotation() ? N : 0)) rd.fail("inconsistent v_1/2 sizes");
    m.vhalf_uid = p.uid;
  }
  bool ok = p.y.size() == N && p.vx.size() == N && p.vy.size() == N && p.r.size() == N && p.m.size() == N &&
            p.grain_id.size() == N && p.grain_index.size() == N && p.uid.size() == N &&
            p.grain_L.size() == p.grains.size();
  for (int k = 0; k < p.nd; ++k) ok = ok && p.dx[k].size() == N && p.dy[k].size() == N;
  if (!ok) rd.fail("inconsistent array sizes");
  // The grain table as the builders make it: contiguous grains of 1 sphere (round) or
  // GrainInfo::kMaxSpheres (composite), covering every sphere. The per-grain arrays of the
  // steps (the implicit solve's blocks, the force gathers) are sized by that bound.
  std::size_t next = 0;
  for (std::size_t q = 0; q < p.grains.size() && ok; ++q) {
    const GrainInfo& g = p.grains[q];
    ok = g.sphere_count == (g.composite ? GrainInfo::kMaxSpheres : 1u) && g.first_sphere == next;
    next += g.sphere_count;
    for (std::size_t i = g.first_sphere; ok && i < next && i < N; ++i) ok = p.grain_index[i] == q;
  }
  if (!ok || next != N) rd.fail("inconsistent grain table (a grain has 1 or 5 contiguous spheres)");
  p.derive_inverses();
  return s;
}

}  // namespace granular::engine
