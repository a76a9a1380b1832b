"""A tuning study: the optimiser loop (nevergrad ask/tell), its parallel walks, its saved state,
resume, and the held-out comparison at the end.

Steady state, told in order: each optimiser is first asked for ``swarm`` candidates (a PSO swarm,
a CMA-ES population, ...; the random-search baseline draws as many), and all their walks
(terrains x seeds per candidate) go to the backend at once. From then on, as soon as candidate k's
walks are all done and candidates 0..k-1 have been told, k's loss is told and candidate
k + ``swarm`` is asked and its walks submitted. So the workers never wait at the end of an
iteration for its slowest walk (a barrier that cost a 30 x 30 study on 2 cores about one walk per
iteration), and the sequence of asks and tells is still a function of the configuration alone:
it does not depend on which walk finishes first. (For PSO this is nevergrad's asynchronous swarm:
a particle moves as soon as it is told, towards the best told so far.) Iteration g is candidates
g * swarm .. (g + 1) * swarm - 1, as asked. With the optimiser's random state seeded from ``seed``
the candidates are then a function of the configuration alone, which is how a study resumes:
``Study.open`` replays the journal -- the same candidates are asked again, each walk already in the
journal is taken from it (checked to be the same point; a mismatch means the journal is not this
study's) and only the missing walks run. Nothing finished is ever run twice; an interrupted study
resumed to the end equals one never interrupted.

After the last iteration the best feasible candidate (rounded to the parameter file's precision,
``round_point``), the thesis' best set (5.3.2) and the defaults walk on the held-out seeds, which
no candidate was tuned on (journalled too), and the outputs are written (``tigerbug.tune.report``).
"""
from __future__ import annotations

import math
import os
import signal
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from . import evaluate
from .evaluate import OBJECTIVES, Score, score
from .journal import Journal, write_json_atomic
from .space import DEFAULTS, THESIS_BEST, SearchSpace, refusal, space_named

STATE = 'study.json'
JOURNAL = 'evaluations.jsonl'
#: bodies of the walks (tigerbug.experiment.PHYSICS); 'none': the gait alone, no body (its distance
#: is what the gait fed, it never falls: a quick look, and the tests of the loop)
PHYSICS = ('mujoco', 'kinematic', 'none')
#: ``--optimizer`` shortcuts; any other name is looked up in nevergrad's registry.
SHORTCUTS = ('pso', 'cma', 'de', 'random')
#: 3: the optimisers search the unit box (``SearchSpace.parametrization``). Earlier formats ask
#: other candidates, so such a study resumes only with the version that made it: 1, the loop that
#: asked and told a whole iteration at a time; 2, the steady-state loop over nevergrad's dict of
#: scalars and choices.
FORMAT = 3
_OLD_FORMATS = {1: 'a study of the earlier generation-at-a-time loop',
                2: 'a study of the earlier search over nevergrad scalars and choices'}


class StudyError(RuntimeError):
    """A study that cannot be created, opened or continued (the message says why)."""


class Interrupted(Exception):
    """Ctrl-C (SIGINT) or SIGTERM stopped the study; every finished walk is saved."""

    def __init__(self, saved: int):
        super().__init__(f'stopped; {saved} walks saved')
        self.saved = saved


@dataclass
class StudyConfig:
    space: str = 'free'                 # tigerbug.tune.space.SPACES
    optimizer: str = 'pso'              # SHORTCUTS or a nevergrad registry name
    swarm: int = 30                     # candidates per iteration (PSO swarm size)
    iterations: int = 30
    cycles: int = 250                   # algorithm cycles per walk (Table 3: 250)
    physics: str = 'mujoco'
    terrains: list[str] = field(default_factory=lambda: ['flat'])
    seeds: list[int] = field(default_factory=lambda: [0])
    holdout_seeds: list[int] = field(default_factory=lambda: [1000, 1001, 1002, 1003, 1004])
    objective: str = 'distance'
    min_margin: float = 0.0             # m: smallest static stability margin allowed
    min_distance: float = 0.0           # m: objective 'margin' only
    baseline: bool = True               # a random search of the same budget beside it
    seed: int = 0                       # the optimisers' random seed
    rate_hz: float = 20.0               # algorithm cycles per second (gait_controller rate_hz)
    hold: dict[str, Any] = field(default_factory=dict)  # searched parameters held at a value instead

    def search_space(self) -> SearchSpace:
        """The space searched: the named one, less the ``hold`` parameters."""
        space = space_named(self.space)
        if not isinstance(self.hold, dict):
            raise StudyError(f'hold must be a mapping of parameter names to values, got {self.hold!r}')
        try:
            return space.holding(self.hold) if self.hold else space
        except ValueError as exc:
            raise StudyError(f'hold: {exc}') from None

    def validate(self) -> None:
        self.search_space()
        for name, v in (('swarm', self.swarm), ('iterations', self.iterations), ('cycles', self.cycles)):
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise StudyError(f'{name} must be a positive integer, got {v!r}')
        if self.physics not in PHYSICS:
            raise StudyError(f'physics must be one of {", ".join(PHYSICS)}, got {self.physics!r}')
        if self.objective not in OBJECTIVES:
            raise StudyError(f'objective must be one of {", ".join(OBJECTIVES)}, got {self.objective!r}')
        if not self.terrains or not all(isinstance(t, str) and t for t in self.terrains):
            raise StudyError('terrains must be a non-empty list of terrain names')
        for name, seeds in (('seeds', self.seeds), ('holdout_seeds', self.holdout_seeds)):
            if not seeds or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds):
                raise StudyError(f'{name} must be a non-empty list of integers')
            if len(set(seeds)) != len(seeds):
                raise StudyError(f'{name} has duplicates: {seeds}')
        shared = sorted(set(self.seeds) & set(self.holdout_seeds))
        if shared:
            raise StudyError(f'held-out seeds must not be tuning seeds; both have {shared}')
        for name in ('min_margin', 'min_distance', 'rate_hz'):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise StudyError(f'{name} must be a finite number, got {v!r}')
        if not 1.0 <= self.rate_hz <= 200.0:
            raise StudyError(f'rate_hz must be within gait_controller\'s 1..200 Hz, got {self.rate_hz}')
        optimizer_factory(self.optimizer, self.swarm)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> 'StudyConfig':
        known = set(cls.__dataclass_fields__)
        unknown = set(data) - known
        if unknown:
            raise StudyError(f'unknown study settings: {", ".join(sorted(unknown))}')
        values: dict[str, Any] = {k: (list(v) if isinstance(v, list) else dict(v) if isinstance(v, dict) else v)
                                  for k, v in data.items()}
        cfg = cls(**values)
        cfg.validate()
        return cfg

    @property
    def labels(self) -> list[str]:
        """The optimisers of the study: the chosen one, then the random-search baseline."""
        main = self.optimizer.lower() if self.optimizer.lower() in SHORTCUTS else self.optimizer
        return [main, 'random'] if self.baseline and main != 'random' else [main]

    @property
    def budget(self) -> int:
        return self.swarm * self.iterations


def optimizer_factory(name: str, popsize: int) -> Callable:
    """A nevergrad optimizer class/configuration for ``name`` (called with parametrization,
    budget, num_workers)."""
    import nevergrad as ng
    key = name.lower()
    if key == 'pso':
        return ng.families.ConfPSO(popsize=popsize)
    if key == 'cma':
        return ng.families.ParametrizedCMA(popsize=popsize)
    if key == 'de':
        return ng.families.DifferentialEvolution(popsize=popsize)
    if key == 'random':
        return ng.optimizers.RandomSearch
    if name in ng.optimizers.registry:
        return ng.optimizers.registry[name]
    raise StudyError(f'unknown optimizer {name!r}: use {", ".join(SHORTCUTS)} or a nevergrad '
                     f'optimizer name (e.g. NGOpt, TwoPointsDE, RealSpacePSO)')


@dataclass
class _Job:
    key: tuple
    record: dict                # the journal record without 'result'
    parameters: dict            # gait_controller parameters of the walk
    invalid: str | None = None  # the controller refuses the point: no walk, an error result


@dataclass
class _Stream:
    """One optimiser's ask/tell stream in a study (``Study._tune``)."""
    label: str
    optimiser: Any
    asked: int = 0                                  # candidates asked (the next one's index)
    told: int = 0                                   # candidates told, in the order asked
    waiting: dict[int, tuple[Any, list[_Job]]] = field(default_factory=dict)   # asked, not told
    best: Score | None = None                       # the best told so far
    best_after: list[Score | None] = field(default_factory=list)   # ``best`` after each iteration


class Progress:
    """Progress while a study runs: a live line on a terminal, a line per iteration otherwise."""

    def __init__(self, enabled: bool = True, stream=None):
        self.stream = stream or sys.stdout
        self.enabled = enabled
        self.tty = enabled and hasattr(self.stream, 'isatty') and self.stream.isatty()
        self._last = 0.0
        self._live = False

    def line(self, text: str) -> None:
        if not self.enabled:
            return
        if self._live:
            self.stream.write('\r\033[K')
            self._live = False
        self.stream.write(text + '\n')
        self.stream.flush()

    def live(self, text: str) -> None:
        if not self.tty:
            return
        now = time.monotonic()
        if now - self._last > 0.1:
            self.stream.write('\r\033[K' + text)
            self.stream.flush()
            self._live = True
            self._last = now


class Study:
    """A study directory: its configuration, its journal, and the loop that fills it."""

    def __init__(self, directory: Path, config: StudyConfig, journal: Journal):
        self.directory = directory
        self.config = config
        self.space: SearchSpace = config.search_space()
        self.journal = journal
        self.done: dict[tuple, dict] = {}
        for rec in journal:
            self.done[_key(rec)] = rec
        self.walks_run = 0              # walks run by this process (not taken from the journal)
        self.started = time.monotonic()
        #: s of wall time of the last ``run``: 'iterations', 'holdout'; 'load': the 1-min load
        #: average when the iterations ended
        self.timings: dict[str, float] = {}

    # ---- create / open ----
    @classmethod
    def create(cls, directory, config: StudyConfig) -> 'Study':
        directory = Path(directory)
        config.validate()
        if (directory / STATE).exists():
            raise StudyError(f'{directory} holds a study already: continue it with --resume {directory}')
        directory.mkdir(parents=True, exist_ok=True)
        import nevergrad
        write_json_atomic(directory / STATE, {'format': FORMAT, 'created': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
                                             'nevergrad': nevergrad.__version__, 'config': config.to_dict()})
        return cls(directory, config, Journal(directory / JOURNAL))

    @classmethod
    def open(cls, directory) -> 'Study':
        import json
        directory = Path(directory)
        path = directory / STATE
        if not path.exists():
            raise StudyError(f'no study in {directory} (no {STATE})')
        try:
            state = json.loads(path.read_text())
            if state.get('format') in _OLD_FORMATS:
                raise StudyError(f'{path}: {_OLD_FORMATS[state["format"]]}, whose candidates this '
                                 f'version does not ask: finish it with the tigerbug that started '
                                 f'it, or start a new study')
            if state.get('format') != FORMAT:
                raise StudyError(f'{path}: unknown format {state.get("format")!r}')
            config = StudyConfig.from_dict(state['config'])
        except (StudyError, ValueError, KeyError, TypeError, AttributeError) as exc:
            raise StudyError(f'{path} is not a readable study state: {exc}') from None
        import nevergrad
        if state.get('nevergrad') != nevergrad.__version__:
            raise StudyError(f'{directory} was made with nevergrad {state.get("nevergrad")}; this is '
                             f'{nevergrad.__version__}, whose candidates may differ: resume it there')
        try:
            journal = Journal(directory / JOURNAL)
        except ValueError as exc:
            raise StudyError(str(exc)) from None
        return cls(directory, config, journal)

    def close(self) -> None:
        self.journal.close()

    # ---- the loop ----
    def optimisers(self) -> list[tuple[str, Any]]:
        cfg = self.config
        out = []
        for n, label in enumerate(cfg.labels):
            factory = optimizer_factory(label, cfg.swarm)
            out.append((label, factory(self.space.parametrization(cfg.seed + n), budget=cfg.budget,
                                       num_workers=cfg.swarm)))
        return out

    def run(self, backend, progress: Progress | None = None) -> dict:
        """Run (or continue) the study to its end: iterations, then the held-out comparison.
        Returns the summary (``tigerbug.tune.report.summarise``). Raises Interrupted on Ctrl-C."""
        from .report import round_point
        progress = progress or Progress(False)
        cfg = self.config
        opts = self.optimisers()
        walks_per = len(cfg.terrains) * len(cfg.seeds)
        total = cfg.iterations * cfg.swarm * len(opts) * walks_per
        progress.line(f'study {self.directory}: {cfg.space} gait, {cfg.optimizer} x{cfg.swarm} for '
                      f'{cfg.iterations} iterations{" + random-search baseline" if len(opts) > 1 else ""}, '
                      f'{cfg.cycles}-cycle walks on {cfg.physics} ({", ".join(cfg.terrains)}; seeds '
                      f'{_seeds(cfg.seeds)}), objective {cfg.objective}; {total} walks on '
                      f'{backend.description}' + (f'; {len(self.done)} walks saved already' if self.done else ''))
        t_run = time.monotonic()
        self._tune(backend, [_Stream(label, opt) for label, opt in opts], progress)
        self.timings['iterations'] = time.monotonic() - t_run
        self.timings['load'] = os.getloadavg()[0]
        summary_tune = self.tune_summary()
        tuned = summary_tune['optimisers'][cfg.labels[0]]['best']
        rate = {'rate_hz': float(cfg.rate_hz)}
        sets = [('thesis', {**THESIS_BEST, **rate}), ('defaults', {**DEFAULTS[cfg.space], **rate})]
        if tuned is not None:
            sets.append(('tuned', self.walk_parameters(round_point(self.space, tuned['point']))))
        if len(cfg.labels) > 1:
            rb = summary_tune['optimisers'][cfg.labels[1]]['best']
            if rb is not None:
                sets.append(('random', self.walk_parameters(round_point(self.space, rb['point']))))
        jobs = []
        for name, params in sets:
            jobs += self._jobs('holdout', {'set': name}, params, params, cfg.holdout_seeds)
        t_held = time.monotonic()
        self._evaluate(jobs, backend, progress, 'held-out seeds')
        self.timings['holdout'] = time.monotonic() - t_held
        return self.summary()

    def walk_parameters(self, point: Mapping[str, Any]) -> dict:
        """The gait_controller parameters a candidate walks with: the space's, and the rate."""
        return {**self.space.parameters(point), 'rate_hz': float(self.config.rate_hz)}

    def _jobs(self, kind: str, base: dict, point: dict, parameters: dict, seeds: Sequence[int]) -> list[_Job]:
        invalid = refusal(parameters)
        jobs = []
        for t in self.config.terrains:
            for s in seeds:
                rec = {'kind': kind, **base, 'point': point, 'terrain': t, 'seed': s}
                jobs.append(_Job(_key(rec), rec, parameters, invalid))
        return jobs

    def _score(self, runs: Sequence[Mapping]) -> Score:
        cfg = self.config
        return score([r['result'] for r in runs], cfg.objective, cfg.min_margin, cfg.min_distance)

    def _tune(self, backend, streams: list['_Stream'], progress: Progress) -> None:
        """The optimisers' ask/tell streams to the end of the budget (the module docstring)."""
        cfg = self.config
        handles: dict[Any, _Job] = {}
        results: dict[tuple, dict] = {}
        reported = 0                        # iterations whose progress line is printed
        try:
            for stream in streams:
                for _ in range(min(cfg.swarm, cfg.budget)):
                    self._ask(stream, backend, handles, results)
            while True:
                for stream in streams:
                    self._tell_ready(stream, backend, handles, results)
                done = min(stream.told for stream in streams) // cfg.swarm
                for g in range(reported, done):
                    text = '; '.join(f'{s.label} best {_fitness_text(s.best_after[g], cfg.objective)}'
                                     for s in streams)
                    progress.line(f'iteration {g + 1:3d}/{cfg.iterations}: {text}{self._rate_text()}')
                reported = done
                if all(stream.told == cfg.budget for stream in streams):
                    return
                if not handles:         # cannot happen: an untold candidate has a walk running
                    raise RuntimeError('study loop: candidates wait for walks nobody runs')
                handle, result = backend.first_completed(list(handles))
                job = handles.pop(handle)
                results[job.key] = self._save(job, result)
                progress.live(f'iteration {done + 1}/{cfg.iterations}: {self.walks_run} walks run'
                              f'{self._rate_text()}')
        except KeyboardInterrupt:
            self._drain(backend, handles, progress)
            raise Interrupted(len(self.journal)) from None

    def _ask(self, stream: '_Stream', backend, handles: dict, results: dict) -> None:
        """Ask ``stream``'s optimiser for its next candidate and start its walks."""
        cfg = self.config
        index = stream.asked
        stream.asked += 1
        cand = stream.optimiser.ask()
        point = self.space.point_at(cand.value)
        jobs = self._jobs('tune', {'opt': stream.label, 'index': index, 'gen': index // cfg.swarm},
                          point, self.walk_parameters(point), cfg.seeds)
        for job in jobs:
            self._start(job, backend, handles, results)
        stream.waiting[index] = (cand, jobs)

    def _tell_ready(self, stream: '_Stream', backend, handles: dict, results: dict) -> None:
        """Tell ``stream``'s candidates whose walks are done, in the order asked, each followed
        by the ask of the candidate one iteration later (while the budget lasts)."""
        cfg = self.config
        while stream.told in stream.waiting:
            cand, jobs = stream.waiting[stream.told]
            if any(job.key not in results for job in jobs):
                return
            del stream.waiting[stream.told]
            sc = self._score([results.pop(job.key) for job in jobs])
            stream.optimiser.tell(cand, sc.loss)
            if stream.best is None or sc.loss < stream.best.loss:
                stream.best = sc
            stream.told += 1
            if stream.told % cfg.swarm == 0:
                stream.best_after.append(stream.best)
            if stream.asked < cfg.budget:
                self._ask(stream, backend, handles, results)

    def _start(self, job: _Job, backend, handles: dict, results: dict) -> None:
        """``job``'s journal record into ``results`` if it has one (or an error record if the
        controller refuses it), else its walk submitted to ``backend`` (into ``handles``)."""
        rec = self.done.get(job.key)
        if rec is not None:
            if not _same_point(rec.get('point'), job.record['point']):
                raise StudyError(
                    f'{self.directory / JOURNAL}: walk {job.key} was saved with the point '
                    f'{rec.get("point")}, this study asks {job.record["point"]}: the journal '
                    f'belongs to another configuration or nevergrad version')
            results[job.key] = rec
        elif job.invalid is not None:
            results[job.key] = self._save(job, {'error': f'refused by gait_controller: {job.invalid}',
                                                'wall': 0.0, 'worker': ''})
        else:
            cfg = self.config
            task = {'parameters': job.parameters, 'physics': cfg.physics, 'terrain': job.record['terrain'],
                    'seed': job.record['seed'], 'cycles': cfg.cycles, 'checked': True}   # job.invalid is None
            handles[backend.submit(evaluate.run, task)] = job

    def _evaluate(self, jobs: list[_Job], backend, progress: Progress, what: str) -> dict[tuple, dict]:
        """Every job's journal record (with ``result``): from the journal, else run and saved."""
        out: dict[tuple, dict] = {}
        handles: dict[Any, _Job] = {}
        for job in jobs:
            self._start(job, backend, handles, out)
        n, todo = 0, len(handles)
        try:
            for handle, result in backend.as_completed(list(handles)):
                job = handles.pop(handle)
                out[job.key] = self._save(job, result)
                n += 1
                progress.live(f'{what}: {n}/{todo} walks{self._rate_text()}')
        except KeyboardInterrupt:
            self._drain(backend, handles, progress)
            raise Interrupted(len(self.journal)) from None
        return out

    def _drain(self, backend, handles: dict, progress: Progress) -> None:
        """After a Ctrl-C: drop the walks not started, save those that finish (a second Ctrl-C
        abandons them)."""
        backend.cancel()
        running = [h for h in backend.running() if h in handles]
        if not running:
            return
        progress.line(f'stopping: waiting for {len(running)} running walk(s) to finish '
                      f'(Ctrl-C again to drop them)')
        try:
            for handle, result in backend.as_completed(running):
                self._save(handles.pop(handle), result)
        except KeyboardInterrupt:
            pass

    def _save(self, job: _Job, result: dict) -> dict:
        rec = {**job.record, 'result': result}
        self.journal.append(rec)
        self.done[job.key] = rec
        if result.get('worker'):
            self.walks_run += 1
        return rec

    def _rate_text(self) -> str:
        wall = time.monotonic() - self.started
        if self.walks_run == 0 or wall <= 0:
            return ''
        return f' ({self.walks_run / wall:.1f} walks/s)'

    # ---- results ----
    def tune_summary(self) -> dict:
        from .report import summarise_tuning
        return summarise_tuning(self.config, self.space, self.journal.records)

    def summary(self) -> dict:
        from .report import summarise
        return summarise(self.config, self.space, self.journal.records)


def _key(rec: Mapping) -> tuple:
    if rec.get('kind') == 'holdout':
        return ('holdout', rec.get('set'), rec.get('terrain'), rec.get('seed'))
    return ('tune', rec.get('opt'), rec.get('index'), rec.get('terrain'), rec.get('seed'))


def _same_point(a: Any, b: Mapping) -> bool:
    if not isinstance(a, dict) or set(a) != set(b):
        return False
    for k, v in b.items():
        w = a[k]
        if isinstance(v, float) and isinstance(w, (int, float)) and not isinstance(w, bool):
            if not math.isclose(v, w, rel_tol=1e-12, abs_tol=1e-15):
                return False
        elif v != w:
            return False
    return True


def _seeds(seeds: Sequence[int]) -> str:
    return ','.join(str(s) for s in seeds)


def _fitness_text(sc: Score | None, objective: str) -> str:
    if sc is None:
        return '-'
    if not sc.feasible:
        return f'none feasible (violation {sc.violation:.2f})'
    if objective == 'distance':
        return f'{sc.fitness * 100:.1f} cm'
    if objective == 'speed':
        return f'{sc.fitness * 100:.2f} cm/s'
    return f'margin {sc.fitness * 1000:.1f} mm'


def install_sigterm():
    """SIGTERM stops a study like Ctrl-C (a batch system's kill): finished walks stay saved.
    Returns the previous handler."""
    def handler(signum, frame):
        raise KeyboardInterrupt
    return signal.signal(signal.SIGTERM, handler)


__all__ = ['Study', 'StudyConfig', 'StudyError', 'Interrupted', 'Progress', 'optimizer_factory',
           'install_sigterm', 'PHYSICS', 'SHORTCUTS']
