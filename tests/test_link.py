"""The bandwidth policy (termphong.terminal.link) with a fake clock: no terminal, no Textual."""

from __future__ import annotations

import io

import pytest

from termphong.terminal.link import (
    BLOCKED,
    PIXEL_SSH_BUDGET,
    STALL,
    LinkMeter,
    MeteredFile,
    StatusGate,
    default_budget,
    default_fps,
    default_quality,
    format_rate,
    parse_bandwidth,
    should_send,
)

SSH_ENV = {"SSH_CONNECTION": "127.0.0.1 50000 127.0.0.1 22", "SSH_TTY": "/dev/pts/3"}


class FakeClock:
    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> float:
        self.t += dt
        return self.t


# -- session policy ------------------------------------------------------------------------


def test_default_fps_local_ssh_and_requested():
    assert default_fps({}, None) == (60.0, "60 fps cap")
    assert default_fps(SSH_ENV, None) == (30.0, "30 fps cap: SSH session")
    assert default_fps(SSH_ENV, 45.0) == (45.0, "45 fps cap: --fps")
    assert default_fps({}, 120) == (120.0, "120 fps cap: --fps")


def test_default_quality_stays_8_unless_requested():
    for env in ({}, SSH_ENV):
        for mode in ("truecolor", "256", "16", "mono"):
            assert default_quality(env, mode, None) == 8
    assert default_quality(SSH_ENV, "truecolor", 5) == 5
    with pytest.raises(ValueError, match="4..8"):
        default_quality({}, "truecolor", 3)


def test_default_budget_only_over_ssh():
    assert default_budget({}, "truecolor") is None
    assert default_budget(SSH_ENV, "truecolor") == 1_000_000
    assert default_budget(SSH_ENV, "256") == 300_000
    assert default_budget(SSH_ENV, "16") == 300_000


def test_idle_helpers():
    assert not should_send([])
    assert should_send([3])
    assert should_send([], forced=True)
    gate = StatusGate()
    assert gate.changed("a") and not gate.changed("a") and gate.changed("b")
    assert format_rate(0) == "0 KB/s" and format_rate(400) == "0 KB/s"
    assert format_rate(243_600) == "244 KB/s"
    assert format_rate(1_250_000) == "1.2 MB/s"


# -- the meter ------------------------------------------------------------------------------


def test_rate_is_a_sliding_window():
    clock = FakeClock()
    meter = LinkMeter(30, clock=clock)
    for _ in range(10):  # 10 writes of 10 kB over 0.5 s
        t = clock.advance(0.05)
        meter.record(10_000, t - 0.001, t)
    assert meter.rate() == pytest.approx(100_000)
    assert meter.total == 100_000
    clock.advance(0.6)  # the first writes leave the 1 s window
    assert meter.rate() < 100_000
    clock.advance(1.0)
    assert meter.rate() == 0
    assert meter.status() == "0 KB/s"


def test_fast_link_is_always_ready():
    clock = FakeClock()
    meter = LinkMeter(60, clock=clock)
    for _ in range(120):
        assert meter.ready()
        meter.queued(8000)
        meter.record(8000, clock(), clock() + 0.0002)  # drains at once
        clock.advance(1 / 60)
    assert meter.skipped == 0
    assert meter.throughput is None


def test_skip_while_previous_frame_has_not_drained():
    clock = FakeClock()
    meter = LinkMeter(30, clock=clock)
    meter.queued(50_000)  # the frame is in Textual's writer queue
    assert meter.pending == 50_000
    assert not meter.ready()
    assert "link behind" in meter.status()
    clock.advance(0.01)
    meter.record(20_000, clock() - 0.01, clock())  # partly written
    assert not meter.ready()
    meter.record(30_000, clock(), clock() + 0.001)
    assert meter.pending == 0
    assert meter.ready()
    assert meter.skipped == 2  # frames are skipped, never queued


def test_write_blocked_longer_than_a_frame_holds_off_as_long():
    clock = FakeClock()
    meter = LinkMeter(30, clock=clock)  # interval 33 ms
    start = clock()
    end = clock.advance(0.2)  # the write blocked 200 ms
    meter.queued(100_000)
    meter.record(100_000, start, end)
    assert meter.throughput == pytest.approx(500_000)
    assert not meter.ready()
    clock.advance(0.1)
    assert not meter.ready()
    clock.advance(0.11)  # 200 ms after the stall ended
    assert meter.ready()


def test_blocked_writes_pace_frames_at_the_measured_throughput():
    clock = FakeClock()
    meter = LinkMeter(60, clock=clock)
    start = clock()
    meter.record(20_000, start, clock.advance(0.01))  # blocked 10 ms: 2 MB/s link
    assert meter.throughput == pytest.approx(2_000_000)
    clock.advance(0.001)
    # 20 kB at 2 MB/s are paid off 10 ms after the write started; one interval early is ok
    assert meter.ready()
    # a big frame written at once (not blocking: buffers had room) is paid off later
    meter.record(200_000, clock(), clock() + 0.0001)
    assert not meter.ready()
    clock.advance(0.1 - 1 / 60 + 0.001)
    assert meter.ready()


def test_measured_throughput_expires_after_quiet_period():
    clock = FakeClock()
    meter = LinkMeter(60, clock=clock)
    start = clock()
    meter.record(20_000, start, clock.advance(0.02))
    assert meter.throughput is not None
    clock.advance(11.0)
    assert meter.ready()
    assert meter.throughput is None


def test_short_writes_do_not_count_as_blocked():
    clock = FakeClock()
    meter = LinkMeter(60, clock=clock)
    meter.record(20_000, clock(), clock() + BLOCKED / 2)
    assert meter.throughput is None


def test_a_small_write_that_waited_measures_latency_not_throughput():
    """A status line blocked 0.9 s behind a slow terminal's full buffer: no throughput is
    learnt from it, so once the terminal keeps up the next frames go at once (before, it read
    as 333 B/s and held the view for ten seconds)."""
    clock = FakeClock()
    meter = LinkMeter(60, clock=clock)
    start = clock()
    meter.record(300, start, clock.advance(0.9))
    assert meter.throughput is None
    clock.advance(0.9)  # the hold-off after a blocked write, as long as it blocked
    shown = 0
    for _ in range(60):  # the terminal keeps up again: a second of 200 KB frames
        if meter.ready():
            shown += 1
            meter.record(200_000, clock(), clock() + 0.0005)
        clock.advance(1 / 60)
    assert shown == 60


def test_a_slow_link_holds_a_frame_at_most_a_stall():
    """Measured at 20 KB/s, a 200 KB frame would hold the view for 10 s: fewer frames, never
    none for more than a second."""
    clock = FakeClock()
    meter = LinkMeter(60, clock=clock)
    start = clock()
    meter.record(20_000, start, clock.advance(1.0 - 0.001))  # 20 KB/s, blocked under a stall
    meter.record(200_000, clock(), clock() + 0.0005)
    clock.advance(STALL + 0.01)
    assert meter.ready()


def test_budget_paces_average_output():
    clock = FakeClock()
    meter = LinkMeter(30, budget=300_000, clock=clock)
    sent = 0
    t0 = clock()
    for _ in range(300):  # 10 s of 30 fps ticks, 30 kB frames: 900 kB/s wanted
        if meter.ready():
            meter.queued(30_000)
            meter.record(30_000, clock(), clock() + 0.0005)
            sent += 30_000
        clock.advance(1 / 30)
    rate = sent / (clock() - t0)
    assert 250_000 < rate <= 310_000
    assert meter.skipped > 150


def test_a_new_budget_paces_from_then_on():
    clock = FakeClock()
    meter = LinkMeter(30, budget=PIXEL_SSH_BUDGET, clock=clock)
    meter.set_budget(300_000)  # g: pixels to half-blocks over SSH
    sent, t0 = 0, clock()
    for _ in range(300):
        if meter.ready():
            meter.queued(30_000)
            meter.record(30_000, clock(), clock() + 0.0005)
            sent += 30_000
        clock.advance(1 / 30)
    assert 250_000 < sent / (clock() - t0) <= 310_000
    with pytest.raises(ValueError, match="budget must be positive"):
        meter.set_budget(0)


def test_budget_does_not_bind_when_output_is_small():
    clock = FakeClock()
    meter = LinkMeter(30, budget=1_000_000, clock=clock)
    for _ in range(90):
        assert meter.ready()
        meter.record(8_000, clock(), clock() + 0.0005)  # 240 kB/s, the seed scene
        clock.advance(1 / 30)
    assert meter.skipped == 0


def test_invalid_arguments():
    with pytest.raises(ValueError):
        LinkMeter(0)
    with pytest.raises(ValueError):
        LinkMeter(30, budget=0)


# -- the file proxy -------------------------------------------------------------------------


class SlowFile(io.StringIO):
    """A text file whose flush takes `delay` seconds of the fake clock."""

    def __init__(self, clock: FakeClock, delay: float) -> None:
        super().__init__()
        self.clock, self.delay = clock, delay

    def flush(self) -> None:
        self.clock.advance(self.delay)

    def fileno(self) -> int:
        return 99


def test_metered_file_records_each_flushed_batch():
    clock = FakeClock()
    meter = LinkMeter(30, clock=clock)
    raw = SlowFile(clock, 0.1)
    out = MeteredFile(raw, meter)
    text = "héllo" + "abc" * 6000
    meter.queued(len(text))  # the queue in characters: no encode on the UI thread
    out.write("héllo")  # 6 bytes in UTF-8
    out.write("abc" * 6000)
    assert meter.total == 0 and meter.pending == len(text)  # not flushed yet
    out.flush()
    assert raw.getvalue() == text
    assert meter.total == len(text) + 1 and meter.pending == 0  # the link in bytes
    assert meter.throughput == pytest.approx(180_060)  # 18,006 bytes in 0.1 s
    assert not meter.ready()  # blocked 100 ms > 33 ms: hold off
    out.flush()  # nothing written: nothing recorded
    assert meter.total == len(text) + 1
    assert out.fileno() == 99 and out.isatty()


def test_a_stalled_link_is_not_a_slow_one():
    """A write that waited 8 s (the reader stopped) teaches no throughput, and once it is
    through the next frame is at most STALL away: after the stall the view moves at once."""
    clock = FakeClock()
    meter = LinkMeter(30, clock=clock)
    start = clock()
    meter.queued(40_000)
    meter.record(40_000, start, clock.advance(8.0))
    assert meter.throughput is None
    assert not meter.ready()
    clock.advance(STALL + 0.001)
    assert meter.ready()


def test_pixels_over_ssh_get_4_mb_and_bandwidth_wins_everywhere():
    assert default_budget(SSH_ENV, "truecolor", "kitty") == PIXEL_SSH_BUDGET == 4e6
    assert default_budget(SSH_ENV, "256", "sixel") == 4e6
    assert default_budget({}, "truecolor", "kitty") is None
    assert default_budget({}, "truecolor", "halfblocks", 500_000) == 500_000
    assert default_budget(SSH_ENV, "256", "kitty", 2e6) == 2e6


@pytest.mark.parametrize("text, value", [
    ("4M", 4e6), ("500K", 5e5), ("500k", 5e5), ("250000", 25e4), ("1.5MB/s", 1.5e6),
    ("2MB", 2e6), ("1G", 1e9),
])
def test_parse_bandwidth(text, value):
    assert parse_bandwidth(text) == value


@pytest.mark.parametrize("text", ["", "fast", "4X", "-1M", "0", "999", "nan", "inf", "1e400"])
def test_parse_bandwidth_refuses(text):
    with pytest.raises(ValueError, match="^--bandwidth: "):
        parse_bandwidth(text)


def test_the_metered_driver_counts_exact_bytes_without_encoding_on_the_ui_thread():
    """driver.write (the UI thread) only takes len of the text; the writer thread's
    MeteredFile counts the UTF-8 bytes that reach the terminal, exactly."""
    import asyncio
    import threading

    from textual.app import App
    from textual.drivers._writer_thread import WriterThread

    from termphong.tui.run import _metered_driver

    ui = threading.current_thread()

    class NotEncoded(str):
        def encode(self, *args, **kwargs):
            if threading.current_thread() is ui:
                raise AssertionError("driver.write encoded the frame")
            return str(self).encode(*args, **kwargs)  # the writer thread may

    async def made():  # a driver is made inside the app's event loop
        return _metered_driver(meter)(App())

    meter = LinkMeter(30)
    driver = asyncio.run(made())
    raw = io.StringIO()
    driver._file = MeteredFile(raw, meter)
    driver._writer_thread = WriterThread(driver._file)
    driver._writer_thread.start()
    frame = "\x1b[38;2;1;2;3m▀▀\x1b[0m" * 100
    driver.write(NotEncoded(frame))
    driver.write("ascii")
    driver._writer_thread.stop()  # drains and flushes
    assert raw.getvalue() == frame + "ascii"
    assert meter.total == len((frame + "ascii").encode()) and meter.pending == 0
    assert meter.ready()


def test_after_the_terminal_lags_and_catches_up_frames_come_every_second():
    """A real viewer on a pty whose reader takes 1 KB every 0.2 s for 3 s (a terminal starved
    of CPU) and then reads as fast as it can: from a second after it caught up, every second
    brings frames (the scene spins). Before, a status line's write that waited behind the
    full buffer read as a 5 KB/s link and held the view for ten seconds."""
    import os
    import select
    import sys
    import threading
    import time

    from ptyterm import DrainSession, child_env

    class Lagging(DrainSession):
        lagging = False

        def _read_loop(self) -> None:
            while not self._stop.is_set():
                try:
                    if not select.select([self.master_fd], [], [], 0.1)[0]:
                        continue
                    data = os.read(self.master_fd, 1024 if self.lagging else 65536)
                except (OSError, ValueError):
                    break
                if not data:
                    break
                self._ingest(data)
                if self.lagging:
                    self._stop.wait(0.2)  # the terminal's pace: the scenario, not a wait
            self._eof.set()

    argv = [sys.executable, "-m", "termphong", "seed", "--exit-after", "120"]
    with Lagging(argv, 120, 30, child_env({"COLORTERM": "truecolor"})) as term:
        term.wait_for(lambda t: t.bytes_received > 200_000, timeout=120, what="frames")
        term.lagging = True
        threading.Event().wait(3.0)
        term.lagging = False
        caught_up = time.monotonic()
        term.wait_for(lambda t: time.monotonic() > caught_up + 4.0, timeout=30)
        per_second = [term.byte_rate(caught_up + s, caught_up + s + 1) for s in (1, 2, 3)]
        assert min(per_second) > 5_000, per_second  # a frame of this view is 20-60 KB
