namespace granular::storage {}
