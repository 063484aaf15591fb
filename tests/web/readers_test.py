#!/usr/bin/python3
"""Trajectories read back by the readers researchers use, from Debian's packages: ASE reads
the extended XYZ of a drum and of a heap whose sphere count grows (frame count, positions and
radii equal to the frames the API serves as JSON, which are the run's own arrays), MDAnalysis
reads the LAMMPS dump of the drum (frames and positions). Debian's modules belong to
/usr/bin/python3.

usage: readers_test.py GRANULARD_BINARY ARTEFACT_DIR
"""
import os
import sys
import time
import urllib.request

import numpy as np
import ase.io
import MDAnalysis as mda

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from web_common import start_daemon, call, check, finish  # noqa: E402

BINARY, ARTEFACTS = sys.argv[1], sys.argv[2]
os.makedirs(ARTEFACTS, exist_ok=True)
DRUM = {"scenario": "drum", "seed": 7, "preset": "quick", "grains": {"model": "composite", "count": 8},
        "drum": {"diameter": 36, "settle_max_time": 0.5}, "duration": {"sim_time": 1},
        "integrator": {"safety": 0.5}, "output": {"trajectory_interval": 0.25}}
HEAP = {"scenario": "heap", "seed": 3, "preset": "quick", "grains": {"model": "sphere", "count": 10},
        "heap": {"platform_length": 30}, "integrator": {"safety": 0.5}, "output": {"trajectory_interval": 0.5}}


def download(url, path, name):
    with urllib.request.urlopen(url + path, timeout=60) as r:
        data = r.read()
    out = os.path.join(ARTEFACTS, name)
    with open(out, "wb") as f:
        f.write(data)
    return out


def wait_done(url, run_id, timeout=120):
    deadline = time.time() + timeout
    while time.time() < deadline:
        status = call(url, "/runs/" + run_id)[1]["status"]
        if status in ("succeeded", "failed", "cancelled"):
            return status
        time.sleep(0.2)
    return "timeout"


def api_frames(url, run_id):
    info = call(url, "/runs/%s/trajectory" % run_id)[1]
    return [call(url, "/runs/%s/trajectory/frames/%d" % (run_id, k))[1] for k in range(info["frames"])]


def compare_ase(name, frames, atoms_list):
    check(len(atoms_list) == len(frames) and len(frames) > 1,
          "%s: ASE reads %d frames, the run recorded %d" % (name, len(atoms_list), len(frames)))
    exact = True
    for f, a in zip(frames, atoms_list):
        pos = a.get_positions()
        exact = exact and len(a) == f["spheres"] and np.array_equal(pos[:, 0], np.array(f["x"])) \
            and np.array_equal(pos[:, 1], np.array(f["y"])) and np.array_equal(a.arrays["radius"], np.array(f["radius"])) \
            and list(a.arrays["grain_id"]) == f["grain"] and list(a.arrays["kind"]) == f["kind"] \
            and abs(a.info["Time"] - f["t"]) == 0
    check(exact, "%s: every frame's positions, radii, grain ids, kinds and time equal the API's, bit for bit" % name)
    return [len(a) for a in atoms_list]


def main():
    t0 = time.time()
    daemon, url = start_daemon(BINARY, [])
    try:
        code, dry = call(url, "/runs?dry_run=true", DRUM)
        est = dry["estimate"]["trajectory"]
        check(code == 200 and est["frames"] >= 2 and est["bytes"] > 0,
              "the dry run shows the trajectory: %s frames, %s bytes" % (est.get("frames"), est.get("bytes")))
        code, drum = call(url, "/runs", DRUM)
        code2, heap = call(url, "/runs", HEAP)
        check(code == 202 and code2 == 202, "drum and heap submitted")
        check(wait_done(url, drum["id"]) == "succeeded", "the drum succeeded")
        check(wait_done(url, heap["id"]) == "succeeded", "the heap succeeded")

        # Drum: extended XYZ through ASE.
        xyz = download(url, "/runs/%s/trajectory.xyz" % drum["id"], "drum.xyz")
        frames = api_frames(url, drum["id"])
        counts = compare_ase("drum", frames, ase.io.read(xyz, index=":", format="extxyz"))
        check(counts[-1] > counts[0], "drum: the count grows while grains are poured (%d to %d)" % (counts[0], counts[-1]))
        times = [f["t"] for f in frames]
        # Frames fall on the run's check steps (every 0.02 T at most), like samples.
        steps = [f["step"] for f in frames]
        check(len(set(b - a for a, b in zip(steps, steps[1:]))) == 1 and all(abs((b - a) - 0.25) <= 0.02 for a, b in zip(times, times[1:])),
              "drum: frames every 0.25 T of simulated time, a fixed number of steps apart (%s)" % times[:5])

        # Heap: a count that grows between frames.
        xyz = download(url, "/runs/%s/trajectory.xyz" % heap["id"], "heap.xyz")
        hframes = api_frames(url, heap["id"])
        hcounts = compare_ase("heap", hframes, ase.io.read(xyz, index=":", format="extxyz"))
        check(len(set(hcounts)) > 1, "heap: the sphere count changes between frames (%d to %d)" % (min(hcounts), max(hcounts)))

        # Drum: LAMMPS dump through MDAnalysis, which needs a fixed count: the frames from the
        # last pour on (?from=), when every grain is in the drum (float32 positions).
        full = next(f["t"] for f in frames if f["spheres"] == frames[-1]["spheres"])
        frames = [f for f in frames if f["t"] >= full]
        dump = download(url, "/runs/%s/trajectory.lammpstrj?from=%r" % (drum["id"], full), "drum.lammpstrj")
        u = mda.Universe(dump, format="LAMMPSDUMP", topology_format="LAMMPSDUMP")
        check(len(u.trajectory) == len(frames), "drum: MDAnalysis reads %d frames of %d" % (len(u.trajectory), len(frames)))
        close = True
        for ts, f in zip(u.trajectory, frames):
            # MDAnalysis orders atoms by id; the dump's ids put walls first, then grains' spheres.
            want = np.column_stack([f["x"], f["y"], np.zeros(len(f["x"]))])
            ids = u.atoms.ids
            order = np.argsort(ids)
            walls = [i for i, k in enumerate(f["kind"]) if k == "wall"]
            grains = [i for i, k in enumerate(f["kind"]) if k != "wall"]
            g = np.array(f["grain"])
            grains.sort(key=lambda i: (g[i], i))
            want = want[walls + grains]
            # MDAnalysis moves the box's low corner to the origin: add it back.
            lo = np.array([min(x - r for x, r in zip(f["x"], f["radius"])), min(y - r for y, r in zip(f["y"], f["radius"])),
                           -max(max(f["radius"]), 0.5)])
            got = ts.positions[order] + lo
            close = close and got.shape == want.shape and np.allclose(got, want, rtol=1e-6, atol=1e-4)
        check(close, "drum: MDAnalysis positions equal the run's (float32)")
    finally:
        daemon.terminate()
        daemon.wait(20)
    finish("readers test", t0)


main()
