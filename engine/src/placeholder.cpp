namespace granular::engine {}
