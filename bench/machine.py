"""What machine a benchmark ran on, for the line under each results table, and writing
the table."""

from __future__ import annotations

import pathlib
import platform


def cpu_name() -> str:
    """The CPU model from /proc/cpuinfo, else what the platform module knows."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def write_table(text: str, out) -> None:
    """Print a results table and write it to ``out`` (atomically; its folder created)."""
    from mkmquad.formats.atomic import atomic_write

    print(text)
    pathlib.Path(out).parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(out, encoding="utf-8") as fh:
        fh.write(text)
