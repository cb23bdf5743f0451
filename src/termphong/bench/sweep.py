"""`termphong bench [--quick] [--out DIR]`: speed against accuracy, model x tessellation x size.

For every discovered model, UV-sphere tessellation and frame size: ms per frame, the error
against the true sphere, the highlight's temporal swing, the difference from Mesa where an
OpenGL context can be made, and what `segments = "auto"` picks; then ambient occlusion's
trade-off. What each column means: docs/speed-accuracy.md.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import math
import os
import platform
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from termphong.bench import occlusion as ao_bench
from termphong.bench import references
from termphong.cli.args import ArgumentParser
from termphong.renderer import pipeline, tessellation
from termphong.scene import Camera, Light, MaterialSpec, Scene, SceneObject
from termphong.scene.materials import Material
from termphong.shading import ShadingModel
from termphong.shading.registry import discover
from termphong.util.files import atomic_write
from termphong.util.text import safe_text

SECTORS_PER_RING = 2  # square quads at the equator: ~15% less error per triangle than 1 (measured)

# The bench scene: one sphere filling ~70% of the frame height, one light above-right-front.
# Exponent 32 (shininess 0.25 x scale 128), as FIELD-NOTES' accuracy table.
SPHERE_SCALE = 2.0
CAMERA_DISTANCE = 3.2
BENCH_MATERIAL = Material((0.05, 0.05, 0.05), (0.5, 0.3, 0.2), (0.45, 0.45, 0.45), 0.25)
HIGHLIGHT_MATERIAL = Material((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 0.25)


@dataclass(frozen=True)
class Plan:
    """What one run sweeps (quick for CI, full for the README chart)."""

    rings: tuple[int, ...]
    sizes: tuple[tuple[int, int], ...]
    repeats: int  # timed frames per configuration (after one warm-up frame)
    stability_steps: int  # rotation steps through one slice
    stability_sizes: tuple[tuple[int, int], ...]  # sizes at which stability is measured
    stability_max_rings: int = 256  # popping is a coarse-mesh effect: skip finer meshes
    time_budget_s: float = 10.0  # stop timing a configuration after this long (min 2 frames)
    ao: ao_bench.AOPlan = ao_bench.AO_FULL  # the ambient occlusion part


QUICK = Plan(rings=(8, 16, 32, 64, 128, 256), sizes=((200, 120), (640, 480)), repeats=3,
             stability_steps=6, stability_sizes=((640, 480),), stability_max_rings=64,
             time_budget_s=0.5, ao=ao_bench.AO_QUICK)
FULL = Plan(rings=(8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256),
            sizes=((200, 120), (320, 240), (640, 480), (1280, 960)), repeats=7,
            stability_steps=12, stability_sizes=((200, 120), (640, 480)))


def bench_scene(rings: int | None = None, angle: float = 0.0,
                material: Material = BENCH_MATERIAL, scale: float = SPHERE_SCALE,
                distance: float = CAMERA_DISTANCE) -> Scene:
    """The sphere the sweep renders; rings=None means segments = "auto"."""
    segments: tuple[int, int] | str = "auto" if rings is None else (rings,
                                                                     SECTORS_PER_RING * rings)
    return Scene(
        title="bench sphere",
        camera=Camera(position=(0.0, 0.0, distance)),
        lights=[Light(position=(3.0, 4.0, 6.0), lamp=0.0)],
        objects=[SceneObject(name="sphere", mesh="sphere", scale=(scale,) * 3,
                             axis=(0.0, 1.0, 0.0), angle=angle, segments=segments,
                             material=MaterialSpec("custom", custom=material))],
    )


@dataclass
class Row:
    """One measured configuration (one line of results.csv)."""

    model: str
    distribution: str
    stage: str
    tessellation: str  # 'fixed' or 'auto'
    rings: int
    sectors: int
    triangles: int
    width: int
    height: int
    pixels: int
    ms_median: float
    ms_min: float
    err_mean: float
    err_max: float
    silhouette_px: int
    silhouette_fraction: float
    peak_ratio_min: float = float("nan")
    peak_ratio_max: float = float("nan")
    peak_swing: float = float("nan")
    gl_mean: float = float("nan")
    gl_max: float = float("nan")
    pareto: bool = False
    auto_threshold: float = float("nan")


@dataclass
class Progress:
    """A text progress bar on stderr (redrawn in place on a terminal, every 10% otherwise)."""

    total: int
    done: int = 0
    start: float = field(default_factory=time.perf_counter)
    _last_decile: int = -1

    def step(self, label: str) -> None:
        self.done += 1
        frac = self.done / max(self.total, 1)
        elapsed = time.perf_counter() - self.start
        eta = elapsed / frac - elapsed if frac > 0 else 0.0
        bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
        line = (f"[{bar}] {self.done}/{self.total} {elapsed:5.1f}s eta {eta:4.0f}s  "
                f"{label[:40]:<40}")
        if sys.stderr.isatty():
            sys.stderr.write("\r" + line)
            if self.done == self.total:
                sys.stderr.write("\n")
        elif int(10 * frac) != self._last_decile:
            self._last_decile = int(10 * frac)
            sys.stderr.write(line.rstrip() + "\n")
        sys.stderr.flush()


def time_frames(scene: Scene, width: int, height: int, model: ShadingModel, repeats: int,
                budget_s: float = 10.0) -> tuple[float, float]:
    """(median, min) ms per `render` call, after one untimed warm-up call.

    At least two timed frames; fewer than `repeats` once `budget_s` is spent (slow meshes).
    """
    pipeline.render(scene, width, height, model)
    times: list[float] = []
    while len(times) < repeats and (len(times) < 2 or sum(times) < 1e3 * budget_s):
        t0 = time.perf_counter()
        pipeline.render(scene, width, height, model)
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times), min(times)


def highlight_peaks(rings: int, sectors: int, width: int, height: int, model: ShadingModel,
                    steps: int, true_peak: float) -> np.ndarray:
    """The specular-only peak over a turn through one slice, relative to the true peak."""
    peaks = []
    for k in range(steps):
        scene = bench_scene(rings, angle=360.0 / sectors * k / steps,
                            material=HIGHLIGHT_MATERIAL)
        frame = pipeline.render(scene, width, height, model)
        peaks.append(float(frame.mean(axis=2).max()) / true_peak)
    return np.array(peaks)


def measure_one(model: ShadingModel, scene: Scene, width: int, height: int,
                ref: references.ReferenceFrame, plan: Plan, gl) -> Row:
    """Time and error of one configuration (no stability)."""
    setup = pipeline.prepare(scene, width, height, model)
    frame, covered = references.render_with_coverage(setup, model)
    err = references.measure(frame, covered, ref)
    ms, ms_min = time_frames(scene, width, height, model, plan.repeats, plan.time_budget_s)
    seg = scene.objects[0].segments
    if isinstance(seg, tuple):
        rings, sectors = seg
    else:  # what the pipeline picked for the model that draws the frame
        rings, sectors = tessellation.auto_segments(scene, scene.objects[0], width, height,
                                                    model)
    row = Row(model.name, model.distribution, model.stage.value,
              "fixed" if isinstance(seg, tuple) else "auto", rings, sectors, setup.triangles,
              width, height, width * height, ms, ms_min, err.mean, err.max, err.silhouette_px,
              err.silhouette_fraction)
    if gl is not None:
        diff = references.gl_difference(gl, setup, model, frame, covered)
        if diff is not None:
            row.gl_mean, row.gl_max = diff["mean_abs"], diff["max_abs"]
    return row


def pareto_flags(points: list[tuple[float, float]]) -> list[bool]:
    """True for points no other point beats on both coordinates (lower is better)."""
    flags = []
    for i, (x, y) in enumerate(points):
        dominated = any((x2 <= x and y2 <= y) and (x2 < x or y2 < y)
                        for j, (x2, y2) in enumerate(points) if j != i)
        flags.append(not dominated)
    return flags


def run(plan: Plan, models: list[ShadingModel], progress: bool = True) -> list[Row]:
    """Measure every model x tessellation x size of `plan` (plus auto's pick per model/size)."""
    gl = references.gl_oracle_module()
    per_size = len(plan.rings) + 1
    bar = Progress(len(models) * len(plan.sizes) * per_size) if progress else None
    rows: list[Row] = []
    for width, height in plan.sizes:
        base = bench_scene(8)
        prims, gbuf = references.geometry(base, width, height)
        hl_scene = bench_scene(8, material=HIGHLIGHT_MATERIAL)
        hl_prims, hl_gbuf = references.geometry(hl_scene, width, height)
        for model in models:
            ref = references.shade_reference(base, prims, gbuf, model)
            hl_ref = references.shade_reference(hl_scene, hl_prims, hl_gbuf, model)
            true_peak = float(hl_ref.rgb.mean(axis=2)[hl_ref.covered].max())
            for rings in [*plan.rings, None]:
                scene = bench_scene(rings)
                row = measure_one(model, scene, width, height, ref, plan, gl)
                if row.tessellation == "auto":
                    row.auto_threshold = tessellation.shading_threshold(
                        tessellation.projected_radius_px(scene, scene.objects[0], height))
                if ((width, height) in plan.stability_sizes and true_peak > 0.0
                        and row.rings <= plan.stability_max_rings):
                    peaks = highlight_peaks(row.rings, row.sectors, width, height, model,
                                            plan.stability_steps, true_peak)
                    row.peak_ratio_min, row.peak_ratio_max = float(peaks.min()), float(
                        peaks.max())
                    row.peak_swing = row.peak_ratio_max - row.peak_ratio_min
                rows.append(row)
                if bar is not None:
                    label = "auto" if rings is None else f"{rings} rings"
                    bar.step(f"{model.name} {label} {width}x{height}")
    for width, height in plan.sizes:
        group = [r for r in rows if (r.width, r.height) == (width, height)]
        for r, flag in zip(group, pareto_flags([(r.ms_median, r.err_mean) for r in group]),
                           strict=True):
            r.pareto = flag
    return rows


def run_occlusion(plan: ao_bench.AOPlan, progress: bool = True) -> list[ao_bench.AORow]:
    """The AO part of a run (bench/occlusion.py), with its own progress bar."""
    count = (len(plan.samples) + 1 + len(plan.radii) * len(plan.samples)
             + (ao_bench.FORMULA_RADIUS in plan.radii))
    bar = Progress(count) if progress else None
    return ao_bench.run(plan, None if bar is None else bar.step)


def savings(rows: list[Row]) -> list[dict]:
    """Per model and size: auto's pick against the fixed meshes.

    `fine` is the finest fixed mesh of the sweep; `equal_error` is the coarsest fixed mesh whose
    mean error is no larger than auto's (None if none is).
    """
    out = []
    for auto in (r for r in rows if r.tessellation == "auto"):
        fixed = sorted((r for r in rows if r.tessellation == "fixed" and r.model == auto.model
                        and (r.width, r.height) == (auto.width, auto.height)),
                       key=lambda r: r.triangles)
        fine = fixed[-1]
        equal = next((r for r in fixed if r.err_mean <= auto.err_mean), None)
        out.append({
            "model": auto.model, "width": auto.width, "height": auto.height,
            "auto_rings": auto.rings, "auto_sectors": auto.sectors,
            "auto_triangles": auto.triangles, "auto_err_mean": auto.err_mean,
            "auto_threshold": auto.auto_threshold, "auto_ms": auto.ms_median,
            "auto_on_pareto": auto.pareto,
            "fine_rings": fine.rings, "fine_triangles": fine.triangles,
            "fine_err_mean": fine.err_mean, "fine_ms": fine.ms_median,
            "saved_vs_fine": 1.0 - auto.triangles / fine.triangles,
            "equal_error_rings": equal.rings if equal else None,
            "equal_error_triangles": equal.triangles if equal else None,
        })
    return out


def _write_csv(path: Path, kind, rows: list) -> Path:
    names = [f.name for f in dataclasses.fields(kind)]
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(names)
    for r in rows:
        writer.writerow([_cell(getattr(r, n)) for n in names])
    return atomic_write(path, lambda f: f.write(text.getvalue().encode("utf-8")))


def write_results(rows: list[Row], extra: dict, out: Path,
                  ao_rows: list[ao_bench.AORow] | None = None) -> list[Path]:
    """results.csv, results.json (AO rows under "ambient_occlusion") and, with AO rows,
    ao_results.csv; each written atomically."""
    written = [_write_csv(out / "results.csv", Row, rows)]
    json_path = out / "results.json"
    doc = {**extra, "rows": [_jsonable(dataclasses.asdict(r)) for r in rows]}
    if ao_rows is not None:
        written.append(_write_csv(out / "ao_results.csv", ao_bench.AORow, ao_rows))
        doc["ambient_occlusion"] = [dataclasses.asdict(r) for r in ao_rows]
    data = (json.dumps(_jsonable(doc), indent=1) + "\n").encode("utf-8")
    atomic_write(json_path, lambda f: f.write(data))
    return [*written[:1], json_path, *written[1:]]


def _cell(v):
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return v


def _jsonable(v):
    """NaN is not JSON: write null."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    return v


def summary(rows: list[Row], saved: list[dict]) -> str:
    """The terminal table: one line per configuration, then auto's picks."""
    head = (f"{'model':<9} {'size':>9} {'tess':>8} {'tris':>7} {'ms':>7} {'err mean':>9} "
            f"{'err max':>8} {'silh px':>7} {'peak/true':>11} {'vs GL':>8} {'pareto':>6}")
    lines = [head, "-" * len(head)]
    for r in rows:
        tess = ("A" if r.tessellation == "auto" else "") + f"{r.rings}x{r.sectors}"
        swing = ("" if math.isnan(r.peak_swing)
                 else f"{r.peak_ratio_min:.0%}-{r.peak_ratio_max:.0%}")
        gl = "" if math.isnan(r.gl_mean) else f"{r.gl_mean:.1e}"
        lines.append(f"{r.model:<9} {f'{r.width}x{r.height}':>9} {tess:>8} {r.triangles:>7} "
                     f"{r.ms_median:>7.2f} {r.err_mean:>9.2e} {r.err_max:>8.2e} "
                     f"{r.silhouette_px:>7} {swing:>11} {gl:>8} {'*' if r.pareto else '':>6}")
    lines += ["", "auto tessellation (A = auto; threshold = mean error allowed at this size):"]
    for s in saved:
        eq = ("none as good" if s["equal_error_triangles"] is None
              else f"{s['equal_error_triangles']} tris fixed at equal error")
        lines.append(
            f"  {s['model']:<9} {s['width']}x{s['height']}: {s['auto_rings']}x"
            f"{s['auto_sectors']} = {s['auto_triangles']} tris, err {s['auto_err_mean']:.2e} "
            f"(threshold {s['auto_threshold']:.2e}), {s['saved_vs_fine']:.1%} fewer than "
            f"{s['fine_rings']} rings ({s['fine_triangles']} tris); {eq}"
            f"{'; on the Pareto front' if s['auto_on_pareto'] else ''}")
    return "\n".join(lines)


def _ao_only(plan: ao_bench.AOPlan, out: Path, no_chart: bool, start: float) -> int:
    """`--ao-only`: the AO part alone, its CSV and chart (results.csv/json left as they are)."""
    ao_rows = run_occlusion(plan)
    try:
        written = [_write_csv(out / "ao_results.csv", ao_bench.AORow, ao_rows)]
        if not no_chart:
            from termphong.bench import chart

            written.append(chart.write_ao_chart(ao_rows, out / "chart_ao.png"))
    except OSError as exc:
        print(f"termphong bench: {safe_text(exc.filename or out)}: cannot write: "
              f"{exc.strerror or exc}", file=sys.stderr)
        return 2
    print("ambient occlusion, sphere on a plane (bench/occlusion.py):")
    print(ao_bench.summary(ao_rows))
    print(f"\n{len(ao_rows)} configurations in {time.perf_counter() - start:.1f} s; wrote "
          + ", ".join(str(p) for p in written))
    return 0


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = ArgumentParser(
        prog="termphong bench",
        description="Speed against accuracy: every shading model x sphere tessellation x frame "
                    "size, against the true sphere. Writes results.csv, results.json and "
                    "chart PNGs.")
    parser.add_argument("--quick", action="store_true",
                        help="fewer tessellations, sizes and repeats (~1 minute, for CI)")
    parser.add_argument("--out", default="bench-results", metavar="DIR",
                        help="folder for the results (created if missing; default "
                             "./bench-results)")
    parser.add_argument("--shader", action="append", metavar="NAME",
                        help="only these shading models (repeatable; default: all discovered)")
    parser.add_argument("--no-chart", action="store_true", help="skip the PNG charts")
    ao = parser.add_mutually_exclusive_group()
    ao.add_argument("--no-ao", action="store_true",
                    help="skip the ambient occlusion part (ssao, raytraced, formula)")
    ao.add_argument("--ao-only", action="store_true",
                    help="only the ambient occlusion part: ao_results.csv and chart_ao.png")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Entry point of `termphong bench`; returns the exit status (2 for bad arguments)."""
    try:
        args = parse_args(list(sys.argv[1:] if argv is None else argv))
    except SystemExit as exc:  # argparse has printed its one-line message
        return int(exc.code or 0)
    out = Path(args.out).expanduser()
    if out.exists() and not out.is_dir():
        print(f"termphong bench: --out {args.out}: exists and is not a directory",
              file=sys.stderr)
        return 2
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"termphong bench: --out {args.out}: cannot create: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    if not os.access(out, os.W_OK):
        print(f"termphong bench: --out {args.out}: not writable", file=sys.stderr)
        return 2
    found, errors = discover()
    for e in errors:
        print(f"termphong bench: skipping {safe_text(e)}", file=sys.stderr)
    models = list(found.values())
    if args.shader:
        unknown = [n for n in args.shader if n not in found]
        if unknown:
            print(f"termphong bench: unknown shader {safe_text(', '.join(map(repr, unknown)))} "
                  f"(available: {', '.join(found) or 'none'})", file=sys.stderr)
            return 2
        models = [found[n] for n in args.shader]
    if not models:
        print("termphong bench: no shading models are installed", file=sys.stderr)
        return 2
    plan = QUICK if args.quick else FULL
    start = time.perf_counter()
    if args.ao_only:
        return _ao_only(plan.ao, out, args.no_chart, start)
    rows = run(plan, models)
    saved = savings(rows)
    ao_rows = None if args.no_ao else run_occlusion(plan.ao)
    duration = time.perf_counter() - start
    extra = {
        "plan": "quick" if args.quick else "full",
        "duration_s": duration,
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count()},
        "scene": {"sphere_diameter": SPHERE_SCALE, "camera_distance": CAMERA_DISTANCE,
                  "exponent": BENCH_MATERIAL.shininess * 128.0,
                  "sectors_per_ring": SECTORS_PER_RING},
        "auto": saved,
        "ao_scene": {"sphere_radius": ao_bench.SPHERE, "elevation_deg": ao_bench.ELEVATION,
                     "camera_distance": ao_bench.DISTANCE, "segments": ao_bench.SEGMENTS,
                     "formula_radius": ao_bench.FORMULA_RADIUS},
    }
    try:  # a full disk or a device in the way: one line, and no temporary file left
        written = write_results(rows, extra, out, ao_rows)
        if not args.no_chart:
            from termphong.bench import chart  # matplotlib is slow to import: only to chart

            written += chart.write_charts(rows, out)
            if ao_rows:
                written.append(chart.write_ao_chart(ao_rows, out / "chart_ao.png"))
    except OSError as exc:
        print(f"termphong bench: {safe_text(exc.filename or args.out)}: cannot write: "
              f"{exc.strerror or exc}", file=sys.stderr)
        return 2
    print(summary(rows, saved))
    if ao_rows:
        print("\nambient occlusion, sphere on a plane (bench/occlusion.py):")
        print(ao_bench.summary(ao_rows))
    print(f"\n{len(rows) + len(ao_rows or [])} configurations in {duration:.1f} s; wrote "
          + ", ".join(str(p) for p in written))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
