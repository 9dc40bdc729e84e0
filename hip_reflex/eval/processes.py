"""
The child processes of a trial or a demo: started, stopped by their ids, and their CPU time.

:func:`stop_process` ends one process as a user's Ctrl-C does (SIGINT, then
SIGKILL if it does not end); :class:`Processes` starts several, each in its
own process group with its log in a file, and stops the groups;
:func:`cpu_seconds` reads a process's CPU time from ``/proc``.
"""

import os
from pathlib import Path
import signal
import subprocess
import time
from typing import List, Optional, Tuple

from hip_reflex.eval.installed import SOURCE_ROOT


def cpu_seconds(pid: int) -> float:
    """Return the user + system CPU time [s] of a process (``/proc/<pid>/stat``; 0 if gone)."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return 0.0


def stop_process(proc: subprocess.Popen, timeout: float = 10.0) -> Optional[int]:
    """SIGINT the process (by its id), wait; SIGKILL if it does not end. Return its code."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout)
        return None


class Processes:
    """Subprocesses in their own process groups, stopped by pid at the end."""

    def __init__(self):
        self.procs: List[Tuple[str, subprocess.Popen]] = []

    def start(self, name: str, argv: List[str], log_dir: Path) -> subprocess.Popen:
        """Start ``argv`` in a new session, its output in ``<log_dir>/<name>.log``."""
        log = open(log_dir / f'{name}.log', 'wb')
        env = dict(os.environ)
        # The source tree this module comes from, for the `python -c` fallback.
        source = str(SOURCE_ROOT)
        env['PYTHONPATH'] = os.pathsep.join(p for p in (env.get('PYTHONPATH', ''), source) if p)
        proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True, env=env)
        log.close()
        self.procs.append((name, proc))
        return proc

    def stop(self, timeout: float = 5.0) -> None:
        """SIGINT every process group, wait; SIGKILL the groups that do not end."""
        for _, proc in self.procs:
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + timeout
        for _, proc in self.procs:
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait(2.0)
        self.procs.clear()
