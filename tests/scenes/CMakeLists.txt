# tests for scenes (owner fills in)
