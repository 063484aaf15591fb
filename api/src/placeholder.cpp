namespace granular::api {}
