"""The machine a benchmark runs on: every figure is named with it."""

from pathlib import Path
import platform


def cpu_model():
    """Return the CPU model name from /proc/cpuinfo (or the platform string)."""
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()
