# tests for engine (owner fills in)
