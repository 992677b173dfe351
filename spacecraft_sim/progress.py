"""A small progress bar on stderr for long batch work (one line, redrawn in place on a TTY,
a line every 10 % otherwise so logs stay short)."""
from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, label: str, total: float, stream=None, width: int = 30):
        self.label, self.total, self.width = label, total, width
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, 'isatty') and self.stream.isatty()
        self.t0 = time.perf_counter()
        self.last_decile = -1

    def __call__(self, done: float, total: float | None = None) -> None:
        total = total or self.total
        frac = min(max(done / total, 0.0), 1.0) if total else 1.0
        wall = time.perf_counter() - self.t0
        eta = wall * (1 - frac) / frac if frac > 0 else float('nan')
        text = f'{self.label} {frac * 100:5.1f}% {done:8.2f}/{total:g}  {wall:6.1f}s  eta {eta:6.1f}s'
        if self.tty:
            bar = '#' * int(frac * self.width)
            self.stream.write(f'\r[{bar:<{self.width}}] {text}')
            if frac >= 1.0:
                self.stream.write('\n')
            self.stream.flush()
        elif int(frac * 10) > self.last_decile:
            self.last_decile = int(frac * 10)
            self.stream.write(text + '\n')
            self.stream.flush()
