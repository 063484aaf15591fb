-- Schema v2: checkpoints, idempotency keys, the cancel flag, a convenience view.
-- Checkpoint blobs and idempotency keys are not projections: they are kept data
-- (the checkpoint event in the log names step, size and checksum of each blob).
CREATE TABLE checkpoints (
  run_id   TEXT    NOT NULL,
  seq      INTEGER NOT NULL,                  -- seq of its "checkpoint" event
  step     INTEGER NOT NULL,
  sim_time REAL    NOT NULL,
  blob     BLOB    NOT NULL,
  PRIMARY KEY (run_id, seq)
);
CREATE TABLE idempotency_keys (
  key        TEXT PRIMARY KEY,
  body_hash  TEXT    NOT NULL,
  run_id     TEXT    NOT NULL,
  created_ms INTEGER NOT NULL
);
-- v1 had no cancel flag; the marker at the end of this comment makes the migrator rebuild the projections
-- afterwards, which fills it in from the cancel_requested events. @rebuild-projections
ALTER TABLE runs ADD COLUMN cancel_requested INTEGER NOT NULL DEFAULT 0;
-- For sqlite3 users: samples by run and observable name.
CREATE VIEW samples_v AS
  SELECT s.run_id AS run_id, s.name AS name, x.t AS t, x.value AS value
  FROM series s JOIN samples x ON x.series_id = s.id;
