# tests for api (owner fills in)
