"""
The sweep runner: episodes as tasks of a Dask ``distributed`` cluster.

Why Dask: it runs plain Python functions as tasks on processes of this
machine (:class:`distributed.LocalCluster`) or of any number of machines
(``--address`` of a running ``dask scheduler``, workers started with
``dask worker ADDRESS``), is pure Python from PyPI like the rest of the
project, and :func:`distributed.as_completed` hands each result back as
it finishes, which is what the per-episode store needs.  Ray would do the
same with a larger runtime (its own object store and raylet processes),
nothing this sweep needs (docs/robustness.md, "Sweeps at scale").

An episode is a function of its specification alone (a dict with an int
``episode`` id and everything that defines it, seeds included), so its
result does not depend on the worker or on the number of workers.  The
runner:

- skips the episodes already stored in the directory (:class:`EpisodeStore`),
- submits the others (a bounded number in flight, so a sweep of 10^6
  episodes does not hold 10^6 futures), one thread per worker process,
- stores each result as it finishes (:func:`distributed.as_completed`),
- records an episode that raises (or whose worker dies) with its error
  instead of stopping the sweep,
- shows a progress bar with the rate and the time left (:mod:`tqdm`).
"""

from contextlib import contextmanager
from dataclasses import dataclass
import logging
import os
import sys
import time
from typing import Callable, Iterable, List, Optional

from hip_reflex.errors import InvalidInput
from hip_reflex.eval.sweep_store import EpisodeStore

__all__ = ['SweepError', 'SweepResult', 'probe_episode', 'run_sweep', 'sweep_client']


class SweepError(InvalidInput):
    """A sweep's specifications or engine settings are wrong (the message names them)."""


@dataclass(frozen=True)
class SweepResult:
    """
    What a sweep did.

    Attributes
    ----------
    records : list of dict
        One record per requested episode, sorted by ``episode``.
    computed : int
        Episodes computed in this run.
    skipped : int
        Episodes found done in the directory.
    errors : int
        Records with an error (this run's and stored ones).
    wall_s : float
        Wall-clock time of this run [s].

    """

    records: List[dict]
    computed: int
    skipped: int
    errors: int
    wall_s: float


@contextmanager
def sweep_client(workers: Optional[int] = None, address: Optional[str] = None):
    """
    Yield a :class:`distributed.Client`: of a new local cluster, or of ``address``.

    Parameters
    ----------
    workers : int, optional
        Worker processes of the local cluster (one thread each); default
        ``os.cpu_count()``.  Ignored with ``address``.
    address : str, optional
        A running scheduler, e.g. ``tcp://10.0.0.1:8786``.

    """
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:  # rosdep has no key for Dask: a pip install (README)
        raise SweepError('the sweeps run on Dask: pip install dask distributed '
                         f'(requirements.txt pins them); {exc}') from exc
    if address is not None:
        if not isinstance(address, str) or not address:
            raise SweepError(f'address must be a scheduler address, got {address!r}')
        with Client(address) as client:
            yield client
        return
    workers = os.cpu_count() if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SweepError(f'workers must be an int >= 1, got {workers!r}')
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=':0', silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield client


def _run_one(episode: Callable[[dict], dict], spec: dict) -> dict:
    """Run one episode on a worker: its record, with the error if it raised."""
    start = time.perf_counter()
    try:
        out, error = episode(spec), ''
        if not isinstance(out, dict):
            raise SweepError(f'an episode must return a dict, got {out!r}')
    except Exception as exc:  # a crashing episode is recorded, not fatal to the sweep
        out, error = {}, f'{type(exc).__name__}: {exc}'
    return {**spec, **out, 'error': error, 'wall_s': time.perf_counter() - start}


def probe_episode(spec: dict) -> dict:
    """
    Return ``{'value': episode ** 2}``: a trivial episode, for the engine's overhead.

    Raises :class:`SweepError` if ``spec['fail']`` is true (a crashing episode).
    """
    if spec.get('fail'):
        raise SweepError(f'episode {spec["episode"]} fails on purpose (fail=True)')
    return {'value': spec['episode'] ** 2}


def _check_specs(specs):
    specs = list(specs)
    ids = [s.get('episode') if isinstance(s, dict) else None for s in specs]
    bad = [s for s, i in zip(specs, ids) if isinstance(i, bool) or not isinstance(i, int)]
    if bad:
        raise SweepError(f'every spec must be a dict with an int "episode", got {bad[0]!r}')
    if len(set(ids)) != len(ids):
        raise SweepError('episode ids must be unique')
    return sorted(specs, key=lambda s: s['episode'])


def run_sweep(client, episode: Callable[[dict], dict], specs: Iterable[dict], directory,
              parameters: dict, *, progress=True, description='sweep',
              in_flight: Optional[int] = None) -> SweepResult:
    """
    Run the episodes of ``specs`` not yet stored in ``directory``, store each as it ends.

    Parameters
    ----------
    client : distributed.Client
        From :func:`sweep_client`.
    episode : callable dict -> dict
        A picklable function (module level, or a :func:`functools.partial` of
        one) of an episode's spec; it returns the result columns.
    specs : iterable of dict
        One per episode, each with a unique int ``episode``.
    directory : str or Path
        The sweep's store (:class:`EpisodeStore`).
    parameters : dict
        What defines the sweep (checked against a previous run's).
    progress : bool
        Show a progress bar on stderr.
    description : str
        The bar's label.
    in_flight : int, optional
        Tasks submitted at a time (default 16 per worker thread, at least 64).

    Returns
    -------
    SweepResult

    """
    from distributed import as_completed
    from tqdm import tqdm
    start = time.perf_counter()
    specs = _check_specs(specs)
    store = EpisodeStore(directory, parameters)
    done = store.done()
    wanted = {s['episode'] for s in specs}
    todo = [s for s in specs if s['episode'] not in done]
    if in_flight is None:
        threads = sum(client.nthreads().values()) or 1
        in_flight = max(64, 16 * threads)
    pending = iter(todo)
    queue = as_completed()
    submitted = {}

    def submit(count):
        batch = [spec for _, spec in zip(range(count), pending)]
        if batch:  # one message to the scheduler for the whole batch
            futures = client.map(_run_one, [episode] * len(batch), batch, pure=False,
                                 key=[f'{description}-{s["episode"]}-{os.getpid()}-{start}'
                                      for s in batch])
            for future, spec in zip(futures, batch):
                submitted[future.key] = spec
            queue.update(futures)

    submit(in_flight)
    computed = 0
    with tqdm(total=len(specs), initial=len(specs) - len(todo), desc=description,
              unit='episode', disable=not progress, file=sys.stderr, smoothing=0.05) as bar, \
            store.appender() as append:
        for future in queue:
            spec = submitted.pop(future.key)
            try:
                record = future.result()
            except Exception as exc:  # the worker died (e.g. a segfault): record it
                record = {**spec, 'error': f'{type(exc).__name__}: {exc}', 'wall_s': None}
            append(record)
            done[record['episode']] = record
            computed += 1
            bar.update(1)
            future.release()
            if len(submitted) <= in_flight // 2:
                submit(in_flight - len(submitted))
    records = [done[i] for i in sorted(wanted)]
    return SweepResult(records=records, computed=computed, skipped=len(specs) - len(todo),
                       errors=sum(bool(r.get('error')) for r in records),
                       wall_s=time.perf_counter() - start)
