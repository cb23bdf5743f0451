"""Benchmark the half-block encoder: ms per frame and bytes per full repaint.

Frames: a 200x120-pixel (200x60-cell) Phong-shaded sphere with a moving light, and random noise.
For each mode: median ms of 20 warm encodes, and the bytes Textual would write for a full repaint
compared with a naive repaint (one ``▀`` segment with its own colour pair per cell).

Then the real renderer's frames, as the viewer makes them: the seed scene and a spinning close-up
sphere that fills the view (~8,000 segments a frame, the encoder's worst realistic case), one
encoder over consecutive frames: ms per encode, and per encode + ``Strip.render`` of the changed
rows as Textual's compositor does it (the view hands it the encoder's own strips, whose escapes
the encoder has already written: the render is a cache hit), beside what Textual's own
rendering of the same segments would cost and write (``textual``).

Run: python benchmarks/bench_encoder.py [--profile]
"""

from __future__ import annotations

import cProfile
import pstats
import statistics
import sys
import time
from io import StringIO
from pathlib import Path

import numpy as np
from rich.color import Color
from rich.console import Console
from rich.segment import Segment
from rich.style import Style
from textual.strip import Strip

import termphong
from termphong.terminal import HalfBlockEncoder
from termphong.terminal.quantize import quantize

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from screen import bytes_written  # noqa: E402  (tests/: a reader the viewer never needs)

WIDTH, HEIGHT, RUNS = 200, 120, 20
CONFIGS = [("truecolor", 8), ("truecolor", 5), ("256", 8), ("16", 8), ("mono", 8)]
SYSTEMS = {"truecolor": "truecolor", "256": "256", "16": "standard", "mono": "standard"}
CLOSE_UP = Path(__file__).with_name("close-up.toml")  # every cell changes each frame


def sphere_frame(t: float, width: int = WIDTH, height: int = HEIGHT) -> np.ndarray:
    """A Phong-lit orange sphere on a flat teal background; the light circles with time t."""
    y, x = np.mgrid[0:height, 0:width].astype(np.float64)
    r = 0.45 * height
    nx, ny = (x + 0.5 - width / 2) / r, (height / 2 - y - 0.5) / r
    inside = nx**2 + ny**2 < 1.0
    nz = np.sqrt(np.clip(1.0 - nx**2 - ny**2, 0.0, 1.0))
    light = np.array([np.cos(t), 0.6, np.sin(t) + 1.2])
    light /= np.linalg.norm(light)
    ndotl = np.clip(nx * light[0] + ny * light[1] + nz * light[2], 0.0, None)
    rz = 2 * ndotl * nz - light[2]  # R.V with V = (0, 0, 1)
    spec = np.where(ndotl > 0, np.clip(rz, 0.0, None) ** 32, 0.0)
    colour = 0.1 + np.array([1.0, 0.55, 0.2]) * ndotl[..., None] + 0.8 * spec[..., None]
    frame = np.where(inside[..., None], colour, np.array([0.2, 0.3, 0.3]))
    return (np.clip(frame, 0.0, 1.0) * 255 + 0.5).astype(np.uint8)


def rich_color(code: int, mode: str) -> Color:
    """The Rich colour of a colour code (packed 0xRRGGBB in truecolor, else a palette index)."""
    if mode == "truecolor":
        return Color.from_rgb(code >> 16, (code >> 8) & 0xFF, code & 0xFF)
    return Color.from_ansi(code)


def naive_strips(rgb8: np.ndarray, mode: str, bits: int) -> list[Strip]:
    """One segment per cell with its own (upper, lower) colour pair: the baseline to beat."""
    codes = quantize(rgb8, mode, bits)
    strips = []
    for r in range(codes.shape[0] // 2):
        segments = []
        for u, lo in zip(codes[2 * r].tolist(), codes[2 * r + 1].tolist(), strict=True):
            style = Style.from_color(rich_color(u, mode), rich_color(lo, mode))
            segments.append(Segment("▀", style))
        strips.append(Strip(segments, codes.shape[1]))
    return strips


def median_ms(encoder: HalfBlockEncoder, frames: list[np.ndarray], full: bool) -> float:
    """Median ms per encode; ``full`` resets first so every row is re-encoded."""
    times = []
    for frame in frames:
        if full:
            encoder.reset()
        start = time.perf_counter()
        encoder.encode(frame)
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def scene_frames(scene: termphong.Scene, count: int) -> list[np.ndarray]:
    """Consecutive 60 fps frames of a scene, as the viewer renders them."""
    return [
        termphong.to_rgb8(termphong.render(scene, WIDTH, HEIGHT, time=i / 60), scene.gamma)
        for i in range(count)
    ]


def encode_and_render(encoder: HalfBlockEncoder, frames: list[np.ndarray], mode: str):
    """Median ms per encode, per encode + Strip.render of the changed rows; median segments."""
    console = Console(file=StringIO(), force_terminal=True, color_system=SYSTEMS[mode])
    encode_ms, total_ms, textual_ms, segments, ours, theirs = [], [], [], [], 0, 0
    for frame in frames:
        start = time.perf_counter()
        strips = encoder.encode(frame)
        mid = time.perf_counter()
        for r in encoder.changed_rows:  # what the compositor does with the view's strips
            ours += len(strips[r].render(console).encode())
        end = time.perf_counter()
        for r in encoder.changed_rows:  # Textual rendering the segments itself
            theirs += len(Strip(strips[r], strips[r].cell_length).render(console).encode())
        textual_ms.append((time.perf_counter() - end) * 1e3)
        encode_ms.append((mid - start) * 1e3)
        total_ms.append((end - start) * 1e3)
        segments.append(sum(len(strips[r]) for r in encoder.changed_rows))
    return (statistics.median(encode_ms), statistics.median(total_ms),
            statistics.median(textual_ms), statistics.median(segments), ours / max(theirs, 1))


def real_frames(profile: bool) -> None:
    seed = termphong.load_scene(termphong.scene.scenes_dir() / "seed.toml")
    close_up = termphong.load_scene(CLOSE_UP)
    scenes = {"seed": scene_frames(seed, 60), "close-up": scene_frames(close_up, 240)}
    print(f"\nRenderer frames, {WIDTH}x{HEIGHT // 2} cells, one encoder over consecutive frames")
    print(f"{'scene':<10}{'mode':<22}{'encode':>10}{'+ render':>11}{'textual':>10}"
          f"{'segments':>10}{'bytes vs textual':>18}")
    configs = [
        ("truecolor", 8, True),
        ("truecolor", 6, False),
        ("truecolor", 5, False),
        ("256", 8, True),
        ("16", 8, True),
    ]
    for name, frames in scenes.items():
        for mode, bits, dither in configs:
            label = f"{mode} {bits}-bit" + ("" if dither else " no dither")
            if mode != "truecolor":
                label = mode
            encoder = HalfBlockEncoder(mode, bits, dither=dither)
            enc, total, textual, segments, ratio = encode_and_render(encoder, frames, mode)
            print(f"{name:<10}{label:<22}{enc:>8.2f}ms{total:>9.2f}ms{textual:>8.2f}ms"
                  f"{segments:>10.0f}{ratio:>18.1%}")
    if profile:
        profiler = cProfile.Profile()
        profiler.enable()
        encode_and_render(HalfBlockEncoder(), scenes["close-up"], "truecolor")
        profiler.disable()
        print("\nProfile: close-up, truecolor 8-bit, encode + Strip.render")
        pstats.Stats(profiler).sort_stats("tottime").print_stats(12)


def main() -> None:
    rng = np.random.default_rng(1)
    sphere = [sphere_frame(0.05 * i) for i in range(RUNS)]
    noise = rng.integers(0, 256, (HEIGHT, WIDTH, 3), dtype=np.uint8)
    fresh_noise = [rng.integers(0, 256, (HEIGHT, WIDTH, 3), dtype=np.uint8) for _ in range(RUNS)]
    print(f"{WIDTH}x{HEIGHT} px = {WIDTH}x{HEIGHT // 2} cells, median of {RUNS} warm encodes\n")
    header = (
        f"{'mode':<14}{'sphere full':>12}{'sphere anim':>12}{'noise':>9}{'new noise':>10}"
        f"{'sphere KB':>11}{'naive KB':>10}{'ratio':>7}{'noise KB':>10}{'naive KB':>10}"
    )
    print(header)
    print("-" * len(header))
    for mode, bits in CONFIGS:
        label = f"{mode} {bits}-bit" if mode == "truecolor" else mode
        enc = HalfBlockEncoder(mode, bits)
        for frame in sphere[:5] + [noise]:  # compile, fill the style cache
            enc.reset()
            enc.encode(frame)
        full = median_ms(enc, sphere, full=True)
        enc.reset()
        anim = median_ms(enc, sphere, full=False)  # only changed rows rebuilt
        noise_ms = median_ms(enc, [noise] * RUNS, full=True)
        new_noise = median_ms(HalfBlockEncoder(mode, bits), fresh_noise, full=True)
        enc.reset()
        sphere_bytes = bytes_written(enc.encode(sphere[0]), mode)
        enc.reset()
        noise_bytes = bytes_written(enc.encode(noise), mode)
        if mode == "mono":
            naive_sphere = naive_noise = float("nan")
            ratio = ""
        else:
            naive_sphere = bytes_written(naive_strips(sphere[0], mode, bits), mode) / 1e3
            naive_noise = bytes_written(naive_strips(noise, mode, bits), mode) / 1e3
            ratio = f"{sphere_bytes / 1e3 / naive_sphere:.2f}"
        print(
            f"{label:<14}{full:>10.2f}ms{anim:>10.2f}ms{noise_ms:>7.2f}ms{new_noise:>8.2f}ms"
            f"{sphere_bytes / 1e3:>11.1f}{naive_sphere:>10.1f}{ratio:>7}"
            f"{noise_bytes / 1e3:>10.1f}{naive_noise:>10.1f}"
        )
    print(
        "\nsphere full: every row re-encoded (reset first); sphere anim: consecutive frames, only"
        "\nchanged rows rebuilt; noise: one noise frame, styles cached; new noise: a new frame each"
        "\ntime (style cache misses). KB: bytes Textual writes for a full repaint (escapes + text)."
    )
    for merge in (True, False):
        for dither in (True, False):
            enc = HalfBlockEncoder("truecolor", 5, dither=dither, merge=merge)
            kb = bytes_written(enc.encode(sphere[0]), "truecolor") / 1e3
            print(f"truecolor 5-bit merge={merge!s:<5} dither={dither!s:<5}: sphere {kb:6.1f} KB")
    real_frames("--profile" in sys.argv)


if __name__ == "__main__":
    main()
