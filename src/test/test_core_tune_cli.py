"""`tigerbug tune` as a user runs it: a real process, stopped with a real SIGINT to its process
group (Ctrl-C in a terminal), then continued with --resume: nothing that finished is lost or run
twice, and the study completes."""
from __future__ import annotations

import json
import os
import re
import signal
import sys
from pathlib import Path

import tigerbug
from tigerbug.cli.main import main
from tigerbug_testing import NodeProcess, wait_until

SRC = str(Path(tigerbug.__file__).resolve().parents[1])


def _env() -> dict:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([SRC, env.get('PYTHONPATH', '')])
    env['PYTHONUNBUFFERED'] = '1'
    return env


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def test_ctrl_c_stops_a_study_and_resume_completes_it_without_losing_a_walk(tmp_path, capsys):
    out = tmp_path / 'study'
    journal = out / 'evaluations.jsonl'
    cmd = [sys.executable, '-m', 'tigerbug.cli', 'tune', '-o', str(out), '--physics', 'none',
           '--swarm', '3', '--iterations', '4', '--cycles', '150', '--holdout-seeds', '1000',
           '--workers', '2', '--seed', '3']
    total = 2 * 3 * 4 + 4                     # pso + random baseline, then 4 held-out sets x 1 seed
    proc = NodeProcess(cmd, env=_env(), name='tigerbug tune')
    try:
        assert wait_until(lambda: len(_lines(journal)) >= 4 or proc.proc.poll() is not None, 120), proc.output
        os.killpg(proc.proc.pid, signal.SIGINT)     # Ctrl-C in a terminal: the whole process group,
        code = proc.proc.wait(60)                   # the pool's worker processes too
    finally:
        proc.stop()
    assert code == 130, proc.output
    assert f'tigerbug tune --resume {out}' in proc.output
    assert 'Traceback' not in proc.output, proc.output
    first = _lines(journal)
    assert 4 <= len(first) < total, proc.output
    assert not (out / 'best_params.yaml').exists()

    # the settings of a resumed study are its own
    assert main(['tune', '--resume', str(out), '--cycles', '99']) == 1
    err = capsys.readouterr().err
    assert 'keeps its settings' in err and 'cycles' in err

    assert main(['tune', '--resume', str(out), '--workers', '1']) == 0
    stdout = capsys.readouterr().out
    assert f'{len(first)} walks saved already' in stdout
    assert 'iteration   4/4' in stdout
    final = _lines(journal)
    assert final[:len(first)] == first                  # what was saved stays as it was
    assert len(final) == total                          # ... and nothing ran twice
    recs = [json.loads(line) for line in final]
    keys = {(r['kind'], r.get('opt'), r.get('index'), r.get('set'), r['terrain'], r['seed']) for r in recs}
    assert len(keys) == total
    report = json.loads((out / 'report.json').read_text())
    assert re.search(rf'\b{total - len(first)} walks run\b', report['this run']), report['this run']
    assert (out / 'best_params.yaml').exists() and 'tuned' in report['comparison']


def test_bad_arguments_get_a_clear_error(tmp_path, capsys):
    assert main(['tune', '--resume', str(tmp_path / 'none')]) == 1
    assert 'no study in' in capsys.readouterr().err
    try:
        main(['tune', '--swarm', '0'])
    except SystemExit as exc:
        assert exc.code == 2
    assert 'must be at least 1' in capsys.readouterr().err
    (tmp_path / 's').mkdir()
    (tmp_path / 's' / 'study.json').write_text('{"format": 1, "config": {"swarm": "many"}}')
    assert main(['tune', '--resume', str(tmp_path / 's')]) == 1
    assert 'not a readable study state' in capsys.readouterr().err
