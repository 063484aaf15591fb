-- Schema v1: the event log and the projections kept from it.
-- Events are the source of truth; every other table here is rebuilt from them.
CREATE TABLE events (
  seq          INTEGER PRIMARY KEY,           -- global; gapless because one writer assigns it
  run_id       TEXT    NOT NULL,
  version      INTEGER NOT NULL CHECK (version >= 1),
  type         TEXT    NOT NULL,
  payload      TEXT    NOT NULL CHECK (json_valid(payload)),
  timestamp_ms INTEGER NOT NULL,
  UNIQUE (run_id, version)                    -- the optimistic-concurrency guard
);
CREATE INDEX events_run_seq ON events (run_id, seq);

-- Projection: one row per run.
CREATE TABLE runs (
  id             TEXT PRIMARY KEY,
  scenario       TEXT,
  status         TEXT    NOT NULL,
  grain_model    TEXT,
  params         TEXT    NOT NULL DEFAULT '{}',
  progress       TEXT    NOT NULL DEFAULT '{}',
  summary        TEXT    NOT NULL DEFAULT '{}',
  failure_reason TEXT    NOT NULL DEFAULT '',
  param_hash     TEXT    NOT NULL DEFAULT '',
  seed,
  engine_version,
  version        INTEGER NOT NULL,
  last_seq       INTEGER NOT NULL,
  created_ms     INTEGER NOT NULL,
  updated_ms     INTEGER NOT NULL
);
CREATE INDEX runs_created ON runs (created_ms DESC, id DESC);
CREATE INDEX runs_status ON runs (status, created_ms);
CREATE INDEX runs_scenario ON runs (scenario, created_ms);
CREATE INDEX runs_hash ON runs (param_hash);

-- Projection: observable series (run, name) and their samples.
CREATE TABLE series (
  id     INTEGER PRIMARY KEY,
  run_id TEXT NOT NULL,
  name   TEXT NOT NULL,
  t_last REAL,                                -- latest sample time, NULL while empty
  UNIQUE (run_id, name)
);
CREATE TABLE samples (
  series_id INTEGER NOT NULL,
  t         REAL    NOT NULL,
  value     REAL    NOT NULL,
  PRIMARY KEY (series_id, t)
) WITHOUT ROWID;
-- Per-batch blocks of at most 64 consecutive samples, so that bucketed reads touch
-- ~1/64 of the rows. Blocks of one series are disjoint intervals [t_first, t_last].
CREATE TABLE sample_blocks (
  series_id INTEGER NOT NULL,
  t_first   REAL    NOT NULL,
  t_last    REAL    NOT NULL,
  n         INTEGER NOT NULL,
  vmin      REAL    NOT NULL,
  vmax      REAL    NOT NULL,
  vsum      REAL    NOT NULL,
  PRIMARY KEY (series_id, t_first)
) WITHOUT ROWID;

-- Projection: avalanches, one row per avalanche event.
CREATE TABLE avalanches (
  seq         INTEGER PRIMARY KEY,            -- the event's seq
  run_id      TEXT NOT NULL,
  t           REAL,
  size_grains INTEGER,
  mass        REAL
);
CREATE INDEX avalanches_run ON avalanches (run_id, t);
