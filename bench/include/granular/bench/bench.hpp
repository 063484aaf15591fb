// Benchmarks behind `granulard bench <name>`; each prints JSON with --json.
#pragma once

namespace granular::bench {

int bench_throughput(int argc, char** argv);
int bench_store(int argc, char** argv);
int bench_api(int argc, char** argv);
int bench_accuracy(int argc, char** argv);
int bench_stability(int argc, char** argv);
int bench_peers(int argc, char** argv);
int bench_stored(int argc, char** argv);

}  // namespace granular::bench
