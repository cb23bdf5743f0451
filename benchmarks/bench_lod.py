"""Benchmark level of detail on a big mesh: opening it, cold and from the cache, and the viewer.

The mesh is the test bunny subdivided twice with trimesh (1,111,216 triangles), written to a
temporary folder as binary PLY (it is not shipped). Each open runs in a fresh process: the scene
load (reading the file) plus its detail chain, first with an empty cache folder (the chain is
built and cached), then again (read back). The viewer then runs on a 200x60 pty with the bunny
spinning, `--exit-after S`, once with `lod = "auto"` and once with a fixed `lod` count; its own
JSON stats line gives fps and the triangles drawn, the child's resource usage the peak RSS.

Run: python benchmarks/bench_lod.py [--seconds 10]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
import termphong  # noqa: E402
from ptyterm import DrainSession, child_env  # noqa: E402

COLS, ROWS = 200, 60
BUNNY = ROOT / "tests" / "meshes" / "stanford-bunny.obj"
OPEN = """
import sys, time
t0 = time.perf_counter()
import termphong
from termphong import lod
scene = termphong.load_scene(sys.argv[1])
t1 = time.perf_counter()
chain = lod.chain(scene.objects[0].mesh_path)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1, len(chain.levels))
"""


def big_bunny(folder: Path) -> Path:
    mesh = termphong.meshes.load_file(BUNNY)
    tm = trimesh.Trimesh(np.array(mesh.positions), np.array(mesh.faces), process=False)
    tm = tm.subdivide().subdivide()
    path = folder / "bunny-1.1m.ply"
    tm.export(path)
    return path


def open_seconds(path: Path, env: dict) -> tuple[float, float, int]:
    """(scene load, chain) seconds in a fresh process, and the number of levels."""
    out = subprocess.run([sys.executable, "-c", OPEN, str(path)], env=env, check=True,
                         capture_output=True, text=True).stdout.split()
    return float(out[0]), float(out[1]), int(out[2])


def _stats_line(raw: bytes) -> dict:
    for line in reversed(raw.decode("utf-8", "replace").splitlines()):
        start = line.find('{"frames"')
        if start >= 0:
            return json.loads(line[start:line.rindex("}") + 1])
    raise RuntimeError("the viewer printed no stats line")


def viewer(scene: Path, seconds: float, env: dict) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    argv = [sys.executable, "-m", "termphong", str(scene), "--exit-after", str(seconds),
            "--colors", "truecolor"]
    session = DrainSession(argv, COLS, ROWS, env=child_env(env))
    status = session.wait_exit(seconds + 300)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    stats = _stats_line(session.raw())
    session.close()
    stats.update(status=status, rss_mb=round(after.ru_maxrss / 1024, 1),
                 cpu_seconds=round((after.ru_utime - before.ru_utime)
                                   + (after.ru_stime - before.ru_stime), 2))
    return stats


def spinning_scene(mesh: Path, lod: int | str, folder: Path) -> Path:
    scene = termphong.scene.scene_from_mesh(mesh)
    obj = scene.objects[0]
    obj.spin, obj.axis, obj.lod = 30.0, (0.0, 1.0, 0.0), lod
    path = folder / f"spin-{lod}.toml"
    termphong.save_scene(scene, path)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--count", type=int, default=15000, help="the fixed lod count run")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        env = dict(os.environ, TERMPHONG_CACHE_DIR=str(folder / "cache"))
        t = time.perf_counter()
        mesh = big_bunny(folder)
        print(f"mesh: {mesh.stat().st_size / 1e6:.1f} MB PLY, made in "
              f"{time.perf_counter() - t:.1f} s")
        for label in ("first open", "from the cache"):
            load, chain, levels = open_seconds(mesh, env)
            print(f"{label:>15}: {load + chain:5.2f} s (scene load {load:.2f} s, detail chain "
                  f"{chain:.2f} s, {levels} levels)")
        for lod in ("auto", args.count):
            stats = viewer(spinning_scene(mesh, lod, folder), args.seconds, env)
            print(f"viewer lod={lod!s:>6}: {stats['fps']:6.1f} fps, {stats['triangles']:,} "
                  f"triangles drawn, render {stats['render_ms']:.1f} ms, peak RSS "
                  f"{stats['rss_mb']:.0f} MB, exit {stats['status']}")


if __name__ == "__main__":
    main()
