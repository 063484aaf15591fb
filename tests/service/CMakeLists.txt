# tests for service (owner fills in)
