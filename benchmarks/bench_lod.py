"""Benchmark level of detail on a big mesh: opening it, cold and from the cache, and the viewer.

The mesh is the test bunny subdivided twice with trimesh (1,111,216 triangles), written to a
temporary folder as binary PLY (it is not shipped). Each open runs in a fresh process: the scene
load (reading the file) plus its detail chain, first with an empty cache folder (the chain is
built and cached), then again (read back). Then the accuracy of what `lod = "auto"` draws,
against the file's whole mesh, at 200x120 and 640x480 (blinn): still (the accurate rule) and
spinning while playing (about one triangle per pixel; tessellation.lod_level), beside how
much the whole mesh's own frame changes from one frame to the next while it spins (30 degrees
a second at 50 fps). The viewer then runs on a 200x60 pty with the bunny spinning,
`--exit-after S`, once with `lod = "auto"` and once with a fixed `lod` count; its own JSON
stats line gives fps and the triangles drawn, the child's resource usage the peak RSS.

Run: python benchmarks/bench_lod.py [--seconds 10] [--runs 3]
"""

from __future__ import annotations

import argparse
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
from bench_viewer import _stats_line  # noqa: E402

import termphong  # noqa: E402
from ptyterm import DrainSession, child_env  # noqa: E402

COLS, ROWS = 200, 60
BUNNY = ROOT / "tests" / "meshes" / "stanford-bunny.obj"
OPEN = """
import sys, time
t0 = time.perf_counter()
import termphong
from termphong.mesh import lod
scene = termphong.load_scene(sys.argv[1])
t1 = time.perf_counter()
chain = lod.chain(scene.objects[0].mesh_path)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1, len(chain.levels))
"""


def big_bunny(folder: Path) -> Path:
    mesh = termphong.mesh.load_file(BUNNY)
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


def _frame(scene, w: int, h: int, playing: bool):
    from termphong.renderer import pipeline
    from termphong.shading.registry import get_shader

    model = get_shader("blinn")
    setup = pipeline.prepare(scene, w, h, model, playing=playing)
    packed = pipeline.pack(setup.items)
    _, tri_id, bary = pipeline.rasterize(setup, packed)
    image = np.clip(pipeline.shade(setup, packed, tri_id, bary, model), 0.0, 1.0)
    return image, tri_id >= 0, setup.triangles


def _difference(a, b) -> str:
    """Silhouette mismatch (% of b's covered pixels) and mean shading difference (/255)."""
    (image_a, cover_a, _), (image_b, cover_b, _) = a, b
    silhouette = np.count_nonzero(cover_a ^ cover_b) / max(np.count_nonzero(cover_b), 1)
    shading = np.abs(image_a - image_b)[cover_a & cover_b].mean() * 255
    return f"silhouette {100 * silhouette:4.2f}%, shading {shading:5.2f}/255"


def accuracy(mesh: Path) -> None:
    """What auto draws, still and spinning, against the whole mesh (the issue's bounds: 1% of
    the covered pixels, 1/255)."""
    scene = termphong.scene.scene_from_mesh(mesh)
    obj = scene.objects[0]
    obj.spin = 30.0
    for w, h in ((200, 120), (640, 480)):
        obj.lod = "full"
        full = _frame(scene, w, h, False)
        obj.angle = 30.0 / 50.0  # the next frame at 50 fps
        turned = _frame(scene, w, h, False)
        obj.angle, obj.lod = 0.0, "auto"
        print(f"{w:>4}x{h:<3} whole mesh, next frame of the spin: {_difference(turned, full)}")
        for playing in (False, True):
            level = _frame(scene, w, h, playing)
            label = "auto spinning" if playing else "auto still"
            print(f"{w:>4}x{h:<3} {label:>13}: {level[2]:>9,} triangles, "
                  f"{_difference(level, full)}")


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
    parser.add_argument("--runs", type=int, default=3, help="viewer runs of each (median)")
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
        os.environ["TERMPHONG_CACHE_DIR"] = env["TERMPHONG_CACHE_DIR"]  # the chain just built
        accuracy(mesh)
        runs: dict[int | str, list[dict]] = {"auto": [], args.count: []}
        for _ in range(args.runs):  # alternating, so a load that comes and goes hits both
            for lod in runs:
                runs[lod].append(viewer(spinning_scene(mesh, lod, folder), args.seconds, env))
        for lod, all_stats in runs.items():
            stats = sorted(all_stats, key=lambda s: s["fps"])[len(all_stats) // 2]
            fps = ", ".join(f"{s['fps']:.1f}" for s in all_stats)
            print(f"viewer lod={lod!s:>6}: {stats['fps']:6.1f} fps (median of {fps}), "
                  f"{stats['triangles']:,} triangles drawn, render {stats['render_ms']:.1f} ms, "
                  f"peak RSS {stats['rss_mb']:.0f} MB, exit {stats['status']}")


if __name__ == "__main__":
    main()
