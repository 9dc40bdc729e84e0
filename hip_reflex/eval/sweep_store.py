"""
The per-episode result store of a sweep: one JSON line per finished episode.

A sweep writes into a directory ``DIR``:

- ``DIR/sweep.json``: the sweep's parameters (what defines its episodes). A
  rerun into the same directory must pass the same parameters, otherwise
  :class:`SweepStoreError` is raised (the stored episodes would belong to
  another sweep).
- ``DIR/episodes.jsonl``: one JSON object per finished episode, appended and
  flushed as each one finishes, so an interrupted sweep keeps what it did.
  A last line cut short by the interruption is ignored on reading (and
  completed with a newline before the next append): that episode is
  simply computed again.
- ``DIR/episodes.csv``: the same records as a table, one row per episode
  sorted by ``episode`` (:func:`write_csv`).

Each record holds the episode's id (``episode``), its specification, its
results, ``error`` (empty, or the exception of an episode that crashed) and
the wall-clock columns :data:`WALL_COLUMNS`, the only ones that may differ
between two runs of the same sweep.
"""

from contextlib import contextmanager
import csv
import json
import math
from pathlib import Path
from typing import Dict, Iterable, List

from hip_reflex.errors import InvalidInput

__all__ = ['EPISODES_CSV', 'EPISODES_JSONL', 'EpisodeStore', 'SWEEP_JSON', 'SweepStoreError',
           'WALL_COLUMNS', 'flatten', 'write_csv']

SWEEP_JSON = 'sweep.json'
EPISODES_JSONL = 'episodes.jsonl'
EPISODES_CSV = 'episodes.csv'
#: Columns measured on the wall clock (they differ between runs).
WALL_COLUMNS = ('wall_s',)


class SweepStoreError(InvalidInput):
    """A sweep directory holds another sweep, or a record is malformed."""


def flatten(values: dict, prefix: str = '') -> dict:
    """
    Return ``values`` with nested dicts and sequences spread into flat columns.

    ``{'gyro_bias': [1, 2]}`` becomes ``{'gyro_bias_0': 1, 'gyro_bias_1': 2}``,
    ``{'a': {'b': 1}}`` becomes ``{'a_b': 1}`` (with ``prefix`` before each name).
    """
    if not isinstance(values, dict):
        raise SweepStoreError(f'flatten needs a dict, got {values!r}')
    out = {}
    for key, value in values.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            out.update(flatten(value, name + '_'))
        elif isinstance(value, (list, tuple)):
            out.update(flatten({str(i): v for i, v in enumerate(value)}, name + '_'))
        else:
            out[name] = value
    return out


def _jsonable(parameters):
    """Return ``parameters`` as they read back from JSON (tuples become lists)."""
    return json.loads(json.dumps(parameters))


class EpisodeStore:
    """
    The results of one sweep in ``directory``, appended one episode at a time.

    Parameters
    ----------
    directory : str or Path
        Created if missing.
    parameters : dict
        JSON-serialisable parameters that define the sweep's episodes.

    Raises
    ------
    SweepStoreError
        If ``directory`` already holds a sweep with other parameters.

    """

    def __init__(self, directory, parameters: dict):
        if not isinstance(parameters, dict):
            raise SweepStoreError(f'parameters must be a dict, got {parameters!r}')
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.parameters = _jsonable(parameters)
        meta = self.directory / SWEEP_JSON
        if meta.exists():
            old = json.loads(meta.read_text())
            if old != self.parameters:
                keys = sorted(k for k in set(old) | set(self.parameters)
                              if old.get(k) != self.parameters.get(k))
                raise SweepStoreError(
                    f'{self.directory} holds another sweep (parameters differ in {keys}); '
                    f'use another --out directory')
        else:
            meta.write_text(json.dumps(self.parameters, indent=1, sort_keys=True) + '\n')
        self.path = self.directory / EPISODES_JSONL

    def done(self) -> Dict[int, dict]:
        """Return ``{episode id: record}`` of the finished episodes (the last record wins)."""
        records = {}
        if not self.path.exists():
            return records
        with open(self.path) as handle:
            for line in handle:
                try:
                    record = json.loads(line)
                except json.JSONDecodeError:
                    continue  # a line cut short by an interruption: computed again
                if isinstance(record, dict) and isinstance(record.get('episode'), int):
                    records[record['episode']] = record
        return records

    def append(self, record: dict) -> None:
        """Append one finished episode's record and flush it to the file."""
        with self.appender() as append:
            append(record)

    @contextmanager
    def appender(self):
        """
        Yield a function that appends one record and flushes it (the file stays open).

        A last line cut short by an interruption is ended with a newline first.
        """
        with open(self.path, 'a+') as handle:
            handle.seek(0, 2)
            if handle.tell() > 0:
                handle.seek(handle.tell() - 1)
                if handle.read(1) != '\n':
                    handle.write('\n')

            def append(record):
                if not (isinstance(record, dict) and isinstance(record.get('episode'), int)):
                    raise SweepStoreError(f'a record needs an int "episode", got {record!r}')
                handle.write(json.dumps(record, sort_keys=True) + '\n')
                handle.flush()

            yield append


def _cell(value):
    if value is None:
        return ''
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return repr(value) if isinstance(value, float) else value


def write_csv(records: Iterable[dict], path, first=('episode',)) -> List[str]:
    """
    Write ``records`` as a CSV table sorted by ``episode``; return its columns.

    Columns: ``first``, then every other key in order of appearance, the
    wall-clock columns last.  Floats are written exactly (``repr``); None
    as an empty cell.
    """
    rows = sorted(records, key=lambda r: r['episode'])
    keys = list(dict.fromkeys(k for r in rows for k in r))
    columns = [k for k in first if k in keys]
    columns += [k for k in keys if k not in columns and k not in WALL_COLUMNS]
    columns += [k for k in WALL_COLUMNS if k in keys]
    with open(path, 'w', newline='') as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(row.get(k)) for k in columns})
    return columns
