# tests for storage (owner fills in)
