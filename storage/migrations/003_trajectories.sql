-- Schema v3: trajectory frames. Kept data like checkpoints (not a projection): one row per
-- frame, the spheres' arrays packed in `data` (storage/src/store_frames.cpp: 53 bytes per
-- sphere). In the database, so a run's trajectory travels with its events and results.
CREATE TABLE trajectory_frames (
  run_id  TEXT    NOT NULL,
  step    INTEGER NOT NULL,
  t       REAL    NOT NULL,
  spheres INTEGER NOT NULL,
  data    BLOB    NOT NULL,
  PRIMARY KEY (run_id, step)
);
