"""The campaign table in ``DIR``: one Parquet row per run, written as the runs finish.

Layout:

* ``DIR/parts/<hash>.parquet``: one file per finished run, written to a temporary name and
  renamed into place (atomic on POSIX), so an interrupted campaign (Ctrl-C, a killed
  process) leaves no half row, and a run written twice (a task Dask reran after losing its
  worker) replaces its own file: never a duplicate. The parts are the table.
* ``DIR/runs.parquet``: the parts consolidated, sorted by run id (rewritten atomically at the
  end of a campaign, also after Ctrl-C, and by :func:`consolidate`).
* ``DIR/campaign.json``: the spec the table belongs to (a rerun with another spec is
  refused), with the column layout the report reads.

Columns: ``run_id``, ``hash`` (``spec.config_hash``), ``status``, ``message``, ``worker``,
then one column per dispersed configuration key (named by the key, typed by the schema),
then the metric columns (``metrics.columns``). Resuming: :func:`done_hashes` are the hashes
with a row whose status is not ``error`` (``ok``, ``solver_failure`` and ``timeout`` are
results; ``error`` rows, e.g. a run whose worker kept dying, are run again).
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from spacecraft_sim.campaign.metrics import INT_COLUMNS, columns
from spacecraft_sim.campaign.spec import Spec
from spacecraft_sim.config.schema import param_of
from spacecraft_sim.errors import ConfigError

PARTS = 'parts'
TABLE = 'runs.parquet'
META = 'campaign.json'
BASE_COLUMNS = ('run_id', 'hash', 'status', 'message', 'worker')


def meta_of(spec: Spec) -> dict:
    return {'name': spec.name, 'base': spec.base, 'set': spec.fixed,
            'duration': spec.duration, 'seed': spec.seed, 'samples': spec.samples,
            'timeout': spec.timeout, 'metrics': list(spec.metrics),
            'dispersions': [{'name': d.name, 'dist': d.dist, 'keys': list(d.keys),
                             'args': d.args} for d in spec.dispersions],
            'parameters': spec.dispersed_keys, 'metric_columns': columns(spec.metrics)}


def schema(meta: dict):
    import pyarrow as pa
    kinds = {float: pa.float64(), int: pa.int64(), str: pa.string(), bool: pa.bool_()}
    fields = [pa.field('run_id', pa.int64()), pa.field('hash', pa.string()),
              pa.field('status', pa.string()), pa.field('message', pa.string()),
              pa.field('worker', pa.string())]
    fields += [pa.field(k, kinds[param_of(k).type]) for k in meta['parameters']]
    fields += [pa.field(c, pa.int64() if c in INT_COLUMNS else pa.float64())
               for c in meta['metric_columns']]
    return pa.schema(fields)


def _atomic(path: Path, write) -> None:
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    write(tmp)
    os.replace(tmp, path)


class Table:
    """The table of one campaign directory (see the module docstring)."""

    def __init__(self, out: str | Path, spec: Spec):
        self.out = Path(out)
        self.meta = json.loads(json.dumps(meta_of(spec)))     # as stored: JSON types
        self.parts = self.out / PARTS
        self.parts.mkdir(parents=True, exist_ok=True)
        for stale in self.parts.glob('.*.tmp'):     # a write cut short by a killed client
            stale.unlink(missing_ok=True)
        path = self.out / META
        if path.exists():
            old = json.loads(path.read_text())
            if old != self.meta:
                diff = sorted(k for k in set(old) | set(self.meta) if old.get(k) != self.meta.get(k))
                raise ConfigError(f'{str(self.out)!r} holds the table of another campaign '
                                  f"({old.get('name')!r}; differs in {', '.join(diff)}): "
                                  'use another --out, or the same spec and --duration')
        else:
            _atomic(path, lambda p: p.write_text(json.dumps(self.meta, indent=1)))
        self.schema = schema(self.meta)

    def write(self, row: dict, values: dict) -> None:
        """Write one finished run (its metrics row and its dispersed values) atomically."""
        import pyarrow as pa
        import pyarrow.parquet as pq
        full = {**{k: row.get(k) for k in BASE_COLUMNS}, **values,
                **{c: row.get(c) for c in self.meta['metric_columns']}}
        t = pa.Table.from_pylist([full], schema=self.schema)
        _atomic(self.parts / f"{row['hash']}.parquet", lambda p: pq.write_table(t, p))

    def rows(self) -> list[dict]:
        return read_rows(self.out)

    def done_hashes(self) -> set[str]:
        return {r['hash'] for r in self.rows() if r['status'] != 'error'}

    def consolidate(self) -> Path:
        return consolidate(self.out)


def read_table(out: str | Path):
    """The table (pyarrow.Table) of the parts, sorted by run id (readable at any time)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    out = Path(out)
    meta = read_meta(out)
    files = sorted((out / PARTS).glob('*.parquet'))
    sch = schema(meta)
    if not files:
        return sch.empty_table()
    t = pa.concat_tables([pq.read_table(f, schema=sch) for f in files])
    return t.sort_by('run_id')


def read_rows(out: str | Path) -> list[dict]:
    return read_table(out).to_pylist()


def read_meta(out: str | Path) -> dict:
    path = Path(out) / META
    if not path.exists():
        raise ConfigError(f'{str(out)!r} holds no campaign table ({META} missing)')
    return json.loads(path.read_text())


def consolidate(out: str | Path) -> Path:
    """Write ``runs.parquet`` from the parts (atomically); returns its path."""
    import pyarrow.parquet as pq
    out = Path(out)
    t = read_table(out)
    path = out / TABLE
    _atomic(path, lambda p: pq.write_table(t, p))
    return path
