"""`tigerbug tune` on Dask distributed: a real scheduler and two real workers, each its own
process on 127.0.0.1 (free ports), run a small study; it gives exactly what the walks give here."""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

import tigerbug
from tigerbug.tune.backend import SerialBackend, make_backend
from tigerbug.tune.study import JOURNAL, Study, StudyConfig
from tigerbug_testing import NodeProcess, wait_until

pytest.importorskip('distributed', reason='Dask distributed is not installed (pip install -r requirements.txt)')

SRC = str(Path(tigerbug.__file__).resolve().parents[1])
CONFIG = dict(space='free', optimizer='pso', swarm=3, iterations=2, cycles=8, physics='none',
              seeds=[0, 1], holdout_seeds=[1000], baseline=False, seed=11)


def _walks(directory: Path) -> dict:
    out = {}
    for line in (directory / JOURNAL).read_text().splitlines():
        r = json.loads(line)
        key = (r['kind'], r.get('opt'), r.get('index'), r.get('set'), r['terrain'], r['seed'])
        out[key] = (r['point'], {k: v for k, v in r['result'].items() if k not in ('wall', 'cpu', 'worker')},
                    r['result']['worker'])
    return out


def test_a_study_runs_through_a_real_dask_scheduler_and_two_worker_processes(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([SRC, os.environ.get('PYTHONPATH', '')]),
               PYTHONUNBUFFERED='1')
    sched_file = tmp_path / 'scheduler.json'
    procs = [NodeProcess([sys.executable, '-m', 'distributed.cli.dask_scheduler', '--host', '127.0.0.1',
                          '--port', '0', '--no-dashboard', '--scheduler-file', str(sched_file)],
                         env=env, name='dask-scheduler')]
    backend = None
    try:
        assert wait_until(lambda: sched_file.exists() and sched_file.stat().st_size > 0, 60), procs[0].output
        address = json.loads(sched_file.read_text())['address']
        assert address.startswith('tcp://127.0.0.1:')
        for i in range(2):
            procs.append(NodeProcess([sys.executable, '-m', 'distributed.cli.dask_worker', address,
                                      '--nthreads', '1', '--no-nanny', '--no-dashboard',
                                      '--host', '127.0.0.1', '--name', f'tune-test-{i}'],
                                     env=env, name=f'dask-worker-{i}'))
        backend = make_backend(scheduler=address)
        backend._client.wait_for_workers(2, timeout=60)
        study = Study.create(tmp_path / 'dask', StudyConfig(**CONFIG))
        summary = study.run(backend)
        study.close()
    finally:
        if backend is not None:
            backend.close()
        codes = [p.stop() for p in reversed(procs)]
    dask = _walks(tmp_path / 'dask')
    assert len(dask) == 3 * 2 * 2 + 3 * 1               # 3 x 2 candidates x 2 seeds, 3 sets x 1 held-out seed
    workers = {w for _, _, w in dask.values()}
    assert len(workers) == 2, workers                   # both workers walked ...
    assert all(not w.endswith(f':{os.getpid()}') for w in workers)      # ... and none of it ran here
    assert 'tuned' in summary['comparison']
    assert all(c in (0, -15, 143, 1) for c in codes), [p.output for p in procs]

    # the same study walked here, one walk after the other: the same candidates and results
    here = Study.create(tmp_path / 'here', StudyConfig(**CONFIG))
    here.run(SerialBackend())
    here.close()
    local = _walks(tmp_path / 'here')
    assert local.keys() == dask.keys()
    assert all(local[k][:2] == dask[k][:2] for k in local)
