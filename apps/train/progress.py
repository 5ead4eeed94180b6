"""A one-line progress display for train.py, redrawn in place with '\\r' on stderr.

Drawn only when the stream is a terminal (--progress auto): in a log file every redraw would be
noise. The same line format as vikd_run's (src/runner/progress.cc): percent, rate, ETA.
"""

import math
import sys
import time


def format_duration(seconds):
    """m:ss, or h:mm:ss from one hour; --:-- when unknown."""
    if seconds is None or not math.isfinite(seconds) or seconds < 0:
        return "--:--"
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
    return f"{s // 60}:{s % 60:02d}"


def eta(elapsed_s, fraction):
    """Seconds left when `fraction` of the work took `elapsed_s` (None before 0.1 %)."""
    if fraction < 1e-3:
        return None
    return elapsed_s * (1.0 - min(fraction, 1.0)) / fraction


def render_epoch_line(epoch, epochs, phase, epoch_fraction, loss, windows_per_s, eta_s):
    """The in-epoch line: epoch, percent of the epoch, running loss, rate and the ETA of the
    whole training."""
    pct = int(math.floor(100 * min(max(epoch_fraction, 0.0), 1.0)))
    loss_text = f"{loss:.5f}" if loss is not None else "-"
    return (f"epoch {epoch}/{epochs} [{phase}] {pct:3d} %  loss {loss_text}  "
            f"{windows_per_s:.0f} windows/s  ETA {format_duration(eta_s)}")


def resolve(mode, stream=None):
    """--progress auto|on|off: auto is on when `stream` (stderr) is a terminal."""
    if mode == "on":
        return True
    if mode == "off":
        return False
    stream = stream if stream is not None else sys.stderr
    return bool(getattr(stream, "isatty", lambda: False)())


class ProgressLine:
    """Redraws one line at most every `min_interval_s` (always when `force`); clear() erases it
    so that a log line can be printed in its place."""

    def __init__(self, enabled, stream=None, min_interval_s=0.2, clock=time.monotonic):
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.min_interval_s = min_interval_s
        self.clock = clock
        self.last_draw = None
        self.width = 0

    def draw(self, text, force=False):
        if not self.enabled:
            return
        now = self.clock()
        if not force and self.last_draw is not None and \
                now - self.last_draw < self.min_interval_s:
            return
        self.last_draw = now
        pad = max(0, self.width - len(text))
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()
        self.width = len(text) + pad

    def clear(self):
        if not self.enabled or self.width == 0:
            return
        self.stream.write("\r" + " " * self.width + "\r")
        self.stream.flush()
        self.width = 0
        self.last_draw = None
