# tests for e2e (owner fills in)
