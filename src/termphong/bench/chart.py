"""The speed/accuracy charts of a sweep, drawn with matplotlib's Agg backend so no display is
needed: error against time per model (the Pareto front and auto's picks marked) for each frame
size, and the ambient occlusion trade-off (`write_ao_chart`).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from termphong.util.files import atomic_write  # noqa: E402

README_SIZE = (640, 480)


def _label(n: int) -> str:
    return f"{n / 1000:.0f}k" if n >= 10000 else (f"{n / 1000:.1f}k" if n >= 1000 else str(n))


def _chart(rows, size: tuple[int, int], path: Path) -> None:
    width, height = size
    here = [r for r in rows if (r.width, r.height) == size]
    models = list(dict.fromkeys(r.model for r in here))
    colours = {m: plt.cm.tab10(i % 10) for i, m in enumerate(models)}
    fig = plt.figure(figsize=(14, 10), dpi=100)
    grid = fig.add_gridspec(2, 3, height_ratios=(1.6, 1.0))
    main = fig.add_subplot(grid[0, :])
    for m in models:
        fixed = sorted((r for r in here if r.model == m and r.tessellation == "fixed"),
                       key=lambda r: r.triangles)
        main.plot([r.ms_median for r in fixed], [r.err_mean for r in fixed], "o-",
                  color=colours[m], label=m, ms=4, lw=1.2)
        for r in fixed:
            main.annotate(_label(r.triangles), (r.ms_median, r.err_mean), fontsize=7,
                          xytext=(3, 3), textcoords="offset points", color=colours[m])
        for r in (r for r in here if r.model == m and r.tessellation == "auto"):
            main.plot(r.ms_median, r.err_mean, "*", color=colours[m], ms=14, mec="black")
    front = sorted((r for r in here if r.pareto), key=lambda r: r.ms_median)
    main.step([r.ms_median for r in front], [r.err_mean for r in front], where="post",
              color="black", ls="--", lw=1, label="Pareto front")
    main.plot([], [], "*", color="grey", mec="black", ms=12, label='segments = "auto"')
    main.set(xscale="log", yscale="log", xlabel="ms per frame (median, whole pipeline)",
             ylabel="mean |error| vs true sphere (interior px)",
             title=f"Speed against accuracy, {width}x{height}: UV sphere 8-256 rings, "
                   "points labelled by triangles")
    main.grid(True, which="both", alpha=0.3)
    main.legend(fontsize=8, ncol=2)

    ax_tri = fig.add_subplot(grid[1, 0])
    ax_time = fig.add_subplot(grid[1, 1])
    ax_px = fig.add_subplot(grid[1, 2])
    for m in models:
        fixed = sorted((r for r in here if r.model == m and r.tessellation == "fixed"),
                       key=lambda r: r.triangles)
        ax_tri.plot([r.triangles for r in fixed], [r.err_mean for r in fixed], "o-",
                    color=colours[m], ms=3, label=m)
        ax_time.plot([r.triangles for r in fixed], [r.ms_median for r in fixed], "o-",
                     color=colours[m], ms=3, label=m)
        by_tris: dict[int, list] = {}
        for r in rows:
            if r.model == m and r.tessellation == "fixed":
                by_tris.setdefault(r.rings, []).append(r)
        for rings in (min(by_tris), max(by_tris)) if by_tris else ():
            pts = sorted(by_tris[rings], key=lambda r: r.pixels)
            ax_px.plot([r.pixels for r in pts], [r.ms_median for r in pts],
                       "o-" if rings == max(by_tris) else "o:", color=colours[m], ms=3)
    ax_tri.set(xscale="log", yscale="log", xlabel="triangles", ylabel="mean |error|",
               title="error vs triangles (slope -1/2: flat; -1: smooth)")
    ax_time.set(xscale="log", yscale="log", xlabel="triangles", ylabel="ms per frame",
                title="time vs triangles")
    ax_px.set(xscale="log", yscale="log", xlabel="pixels", ylabel="ms per frame",
              title="time vs pixels (solid: finest mesh, dotted: coarsest)")
    for ax in (ax_tri, ax_time, ax_px):
        ax.grid(True, which="both", alpha=0.3)
    ax_tri.legend(fontsize=7)
    fig.tight_layout()
    try:  # atomic: a full disk leaves neither a partial chart nor a temporary file
        atomic_write(path, lambda f: fig.savefig(f, format="png"))
    finally:
        plt.close(fig)


def write_charts(rows, out: Path) -> list[Path]:
    """Write the charts into `out`; returns their paths (chart.png first)."""
    sizes = list(dict.fromkeys((r.width, r.height) for r in rows))
    paths = []
    for size in sizes:
        path = out / f"chart_{size[0]}x{size[1]}.png"
        _chart(rows, size, path)
        paths.append(path)
    readme = README_SIZE if README_SIZE in sizes else sizes[-1]
    main = out / "chart.png"
    _chart(rows, readme, main)
    return [main, *paths]


def write_ao_chart(rows, path: Path) -> Path:
    """The ambient occlusion trade-off (bench/occlusion.py): mean error per pixel against ms
    per frame (log-log, points labelled by samples), and the worst ring's error against
    samples with issue 10's goals (raytraced 0.02 of the formula, ssao 0.12)."""
    fig, (ax_ms, ax_ring) = plt.subplots(1, 2, figsize=(14, 6), dpi=100)
    size = f"{rows[0].width}x{rows[0].height}" if rows else ""
    lines = [("raytraced", "formula", None)] + [
        ("ssao", "raytraced", radius)
        for radius in dict.fromkeys(r.radius for r in rows if r.method == "ssao"
                                    and r.against == "raytraced")]
    for i, (method, against, radius) in enumerate(lines):
        pts = sorted((r for r in rows if r.method == method and r.against == against
                      and not r.accumulated and (radius is None or r.radius == radius)),
                     key=lambda r: r.samples)
        if not pts:
            continue
        colour = plt.cm.tab10(i % 10)
        label = (f"raytraced, one frame, vs formula (radius {pts[0].radius:g} R)"
                 if radius is None else f"ssao vs converged raytraced, radius {radius:g} R")
        ax_ms.plot([r.ms for r in pts], [r.err_mean for r in pts], "o-", color=colour,
                   label=label, ms=4)
        for r in pts:
            ax_ms.annotate(str(r.samples), (r.ms, r.err_mean), fontsize=7, xytext=(3, 3),
                           textcoords="offset points", color=colour)
        ax_ring.plot([r.samples for r in pts], [r.ring_max for r in pts], "o-", color=colour,
                     label=label, ms=4)
    for r in (r for r in rows if r.accumulated):
        ax_ms.plot(r.ms, r.err_mean, "*", ms=14, color="black",
                   label=f"raytraced accumulated, {r.samples} rays/px, vs formula")
        ax_ring.axhline(r.ring_max, color="black", ls=":", lw=1,
                        label=f"raytraced accumulated ({r.samples} rays/px)")
    ax_ring.axhline(0.02, color="tab:blue", ls="--", lw=1, label="goal: raytraced 0.02")
    ax_ring.axhline(0.12, color="tab:orange", ls="--", lw=1, label="goal: ssao 0.12")
    ax_ms.set(xscale="log", yscale="log", xlabel="ms per frame for the AO term (median)",
              ylabel="mean |AO error| per plane pixel (1.05 R - 3 R)",
              title=f"AO speed against accuracy, sphere on a plane, {size}; "
                    "points labelled by samples")
    ax_ring.set(xscale="log", yscale="log", xlabel="samples per pixel and frame",
                ylabel="worst ring's |mean AO error| (rings 0.1 R wide)",
                title="ring means against the reference")
    counts = sorted({r.samples for r in rows if not r.accumulated})
    ax_ring.set_xticks(counts, [str(n) for n in counts])
    ax_ring.minorticks_off()
    for ax in (ax_ms, ax_ring):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    try:
        atomic_write(path, lambda f: fig.savefig(f, format="png"))
    finally:
        plt.close(fig)
    return path
