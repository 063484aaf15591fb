// Subcommands of the single `granulard` binary. Each returns the process exit code.
#pragma once

namespace granular::service {

int cmd_serve(int argc, char** argv);      // HTTP daemon
int cmd_run(int argc, char** argv);        // offline run of a scene file
int cmd_rebuild(int argc, char** argv);    // rebuild projections from events
int cmd_reproduce(int argc, char** argv);  // the paper's figures and table
int cmd_worker(int argc, char** argv);     // one run of a Slurm job (slurm executor)

}  // namespace granular::service
