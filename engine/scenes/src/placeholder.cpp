namespace granular::scenes {}
