"""The terrain course (issue 12): every gait over every terrain on the MuJoCo TigerBug, measured.

    from tigerbug.experiment.course import run_course
    res = run_course(workers=2)               # dict: the walks, the table, the free gait's patterns
    res['table'][0]                           # {'terrain': 'flat', 'gait': 'tripod', 'success': 1.0, ...}

Terrains (``TERRAINS``, the ``tigerbug.sim.terrain`` presets): flat; a 10 deg slope walked uphill;
a step of 20 and of 40 mm up and then down; rubble of 10 and 20 mm RMS (random: ``seeds`` seeds
each, 10 by default); a 60 mm gap. Gaits (``GAITS``): the fixed tripod and the fixed wave (blind:
the thesis' control group), the free gait without contact and the free gait with foot contact.

Each walk is one ``run_walk`` (MuJoCo) with the body levelled as posture_controller levels it in
the node graph (``level=True``; every gait): up from the resting pose, then straight ahead (+x) at the
gait's speed -- ``step_length`` a cycle, capped at what the gait's swings keep up with
(``Gait.max_travel_per_cycle``, as the gait controller caps it) -- until the body has crossed
``distance`` (2 m), or it falls (the walk ends there), or ``stall_factor`` times the cycles the
crossing needs at that speed have gone by (a stall). With ``walk_on`` a walk goes on past its falls
and ends once it has both fallen and tipped over, and both fall rules are counted on the same walks
(``tigerbug.sim.mujoco_body``): a fall (margin < 0 over the feet in contact and a tilt of more than
``fall_angle``, 3 deg, off the last supported attitude) and a tip-over (the body comes down on its
plate, tilts past 60 deg, or after a fall does not stand on its feet again within ``tipover_s``,
1 s). The columns of the fall rule are those of the walk up to its first fall
(everything measured over it as if the walk had ended there: the same figures either way);
per terrain x gait:

  success       share of the walks that crossed ``distance`` without a fall
  falls         walks that fell (each ends at its first fall)
  stalls        walks that neither crossed nor fell
  reached       how far ahead (+x) the walks ended, mean (m)
  tip-overs     (``walk_on``) walks that tipped over; success and reached under the tip-over
                rule: the walks that crossed without a tip-over, where the walks were at their
                first tip-over (or ended)
  per cycle     mean distance per algorithm cycle (m), over the cycles walked
  min margin    least static stability margin (4.2.2) of the commanded stance feet (m), and
                the measured one: the 5th percentile over the walk's cycles of the margin of the
                body's centre of mass over the feet really in contact (its minimum is meaningless:
                for a cycle as a tripod lands, a foot may carry less than the contact threshold)
  slip          the stance feet's slide on the ground, all six feet (m), per metre walked
  pattern       the pattern the legs settled into by the 5.4.1 rule (``tigerbug.convergence``:
                repeated 4 times in a row at the end of the walk), 'none' if none

The free gait's patterns per terrain are compared with Fielding's result (tripod on flat ground,
wave on rough, thesis 5.4.2) in ``convergence``: for each terrain the patterns of its walks and
whether the support sequence is the one walked on flat ground (the blind free gait is open loop:
its restrictedness is that of the commanded angles, so without contact the terrain cannot change
its modes until the body falls).
"""
from __future__ import annotations

import math
import os
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..controller import ControllerConfig
from ..convergence import settled_pattern
from ..gait import make_gait
from ..gait.base import STANCE, BodyStep, GaitParams
from ..model import LEG_COUNT, TIGERBUG
from ..workspace import STANDING_HEIGHT, home_feet
from .runner import DEFAULT_RATE_HZ, WalkResult, run_walks, support_sequence_of

#: m: the course's length (issue 12: "2 m crossed without a fall")
DISTANCE = 2.0
#: random terrains: this many seeds each
SEEDS = 10
#: a walk that has not crossed in this many times the cycles its speed needs has stalled
STALL_FACTOR = 2.0
#: s the body holds its standing pose before it walks
HOLD_TIME = 0.5


def default_params(rate_hz: float = DEFAULT_RATE_HZ) -> GaitParams:
    """The gait controller's default gait parameters at ``rate_hz`` (its swing-time bounds in
    cycles of that rate: ``ControllerConfig.effective_gait_params``)."""
    return ControllerConfig(rate_hz=rate_hz).effective_gait_params()


@dataclass(frozen=True)
class CourseTerrain:
    """One terrain of the course: a ``tigerbug.sim.terrain`` preset and its sizes."""
    name: str                           # short id (``tigerbug course --terrains``)
    kind: str
    params: dict[str, Any] = field(default_factory=dict)
    random: bool = False                # seeded (rubble): walked with ``seeds`` seeds
    label: str = ''

    def body_options(self, distance: float = 2.0) -> dict[str, Any]:
        """The terrain's sizes, its extent cut to the course (a smaller height field is faster):
        x from -0.5 m to 0.6 m past the finish, 1.2 m wide."""
        extent = {} if self.kind in ('flat', 'slope') else \
            dict(x_min=-0.5, x_max=distance + 0.6, breadth=1.2)
        return {**extent, **self.params}


@dataclass(frozen=True)
class CourseGait:
    """One gait of the course: a registered gait, blind or with foot contact."""
    name: str
    gait: str
    contacts: bool = False
    label: str = ''
    follow_ground: bool = True          # the body follows the plane of the supporting feet
    level: bool = True                  # posture_controller's levelling on the measured attitude


TERRAINS: tuple[CourseTerrain, ...] = (
    CourseTerrain('flat', 'flat', label='flat'),
    # the terrain frame's +x tilted up: R = Ry(pitch), so a negative pitch climbs along +x
    CourseTerrain('slope10', 'slope', {'pitch': -math.radians(10.0)}, label='10 deg slope, uphill'),
    CourseTerrain('step20', 'steps', {'height': 0.02}, label='step 20 mm up, 0.3 m on, down'),
    CourseTerrain('step40', 'steps', {'height': 0.04}, label='step 40 mm up, 0.3 m on, down'),
    CourseTerrain('rubble10', 'rubble', {'rms': 0.01}, random=True, label='rubble 10 mm RMS'),
    CourseTerrain('rubble20', 'rubble', {'rms': 0.02}, random=True, label='rubble 20 mm RMS'),
    CourseTerrain('gap60', 'gap', {'width': 0.06}, label='gap 60 mm wide, 0.3 m deep'),
)

GAITS: tuple[CourseGait, ...] = (
    CourseGait('tripod', 'tripod', label='fixed tripod (blind)'),
    CourseGait('wave', 'wave', label='fixed wave (blind)'),
    CourseGait('free', 'free', label='free gait, no contact'),
    CourseGait('free+contact', 'free', contacts=True, label='free gait with foot contact'),
    CourseGait('free+contact-nofollow', 'free', contacts=True, follow_ground=False,
               label='free gait with foot contact, body not following the ground'),
)
#: Gaits the walk runner can walk (all of them: the free gait with contact is
#: ``run_walk(contacts=True)``, the body's foot contacts fed to the gait as gait_controller does).
AVAILABLE = ('tripod', 'wave', 'free', 'free+contact', 'free+contact-nofollow')
NOT_AVAILABLE_REASON = 'not run'


def terrain_by_name(name: str) -> CourseTerrain:
    for t in TERRAINS:
        if t.name == name:
            return t
    raise ValueError(f'no terrain {name!r} in the course (one of {", ".join(t.name for t in TERRAINS)})')


def gait_by_name(name: str) -> CourseGait:
    for g in GAITS:
        if g.name == name:
            return g
    raise ValueError(f'no gait {name!r} in the course (one of {", ".join(g.name for g in GAITS)})')


def gait_speed(gait: str, params: GaitParams) -> float:
    """m per cycle the course walks ``gait`` at: ``step_length``, capped at what its swings keep
    up with (the gait controller's cap, ``Controller._cap``)."""
    g = make_gait(gait, home_feet(TIGERBUG, -STANDING_HEIGHT), np.full(LEG_COUNT, STANCE, dtype=np.uint8),
                  params, TIGERBUG, ground_z=-STANDING_HEIGHT)
    return min(params.step_length, g.max_travel_per_cycle())


def course_walks(terrains: Sequence[CourseTerrain] = TERRAINS, gaits: Sequence[CourseGait] = GAITS,
                 seeds: int = SEEDS, distance: float = DISTANCE, params: GaitParams | None = None,
                 stall_factor: float = STALL_FACTOR, rate_hz: float = DEFAULT_RATE_HZ,
                 walk_on: bool = False) -> list[dict]:
    """The ``run_walk`` keywords of every walk of the course (with its 'terrain', 'course_gait'
    and 'seed' under '_course'), the slowest first (so the worker processes end together)."""
    if seeds < 1:
        raise ValueError(f'seeds must be >= 1, got {seeds!r}')
    if not (math.isfinite(distance) and distance > 0):
        raise ValueError(f'distance must be > 0 m, got {distance!r}')
    params = params if params is not None else default_params(rate_hz)
    walks: list[dict[str, Any]] = []
    for g in gaits:
        if g.name not in AVAILABLE:
            continue
        speed = gait_speed(g.gait, params)
        cycles = int(math.ceil(stall_factor * distance / speed))
        for t in terrains:
            for seed in range(seeds if t.random else 1):
                walks.append(dict(
                    gait=g.gait, params=params, command=BodyStep(speed, 0.0, 0.0), cycles=cycles,
                    physics='mujoco', terrain=t.kind, seed=seed, body_options=t.body_options(distance),
                    rate_hz=rate_hz, hold_time=HOLD_TIME, stop_distance=distance, stop_on_fall=True,
                    stop_on_tipover=walk_on, traces=True,
                    contacts=g.contacts, follow_ground=g.follow_ground, level=g.level,
                    _course=dict(terrain=t.name, gait=g.name, seed=seed, speed=speed)))
    walks.sort(key=lambda w: -int(w['cycles']))
    return walks


def walk_record(w: WalkResult, meta: dict, distance: float) -> dict:
    """What the course keeps of one walk: under the fall rule the walk up to its first fall (as if
    it had ended there), and under the tip-over rule the walk as walked."""
    tr = w.traces
    fell = np.flatnonzero(tr['falls'] > 0) if w.cycles else np.array([], dtype=int)
    n = int(fell[0]) + 1 if len(fell) else w.cycles           # the cycles up to the first fall
    body_margin = tr['body_margin'][:n]
    finite = body_margin[np.isfinite(body_margin)]
    pose = tr['pose'][:n]
    x = float(pose[-1, 0]) if n else 0.0
    dist = math.hypot(float(pose[-1, 0]), float(pose[-1, 1])) if n else 0.0
    slip = float(tr['slip'][n - 1]) if n else 0.0
    pat = settled_pattern(tr['modes'][:n], repeats=4) if n else None
    falls = int(len(fell) > 0)
    crossed = x >= distance
    tipped = np.flatnonzero(tr['tipovers'] > 0) if w.cycles else np.array([], dtype=int)
    x_end = float(tr['pose'][int(tipped[0]) if len(tipped) else -1, 0]) if w.cycles else 0.0
    crossed_end = x_end >= distance
    return dict(
        terrain=meta['terrain'], gait=meta['gait'], seed=meta['seed'], speed=meta['speed'],
        cycles=n, x=x, distance=dist, crossed=bool(crossed), falls=falls,
        success=bool(crossed and falls == 0), stalled=bool(not crossed and falls == 0),
        per_cycle=dist / n if n else 0.0,
        body_margin_p5=float(np.percentile(finite, 5)) if len(finite) else math.nan,
        min_margin=float(np.min(tr['margin'][:n])) if n else math.nan, slip=slip,
        slip_per_m=slip / dist if dist > 0.01 else math.nan,
        pattern=pat.name if pat else 'none', period_cycles=int(pat.cycles) if pat else 0,
        onset=pat.onset if pat else None, support_sequence=list(support_sequence_of(tr['modes'][:n])),
        modes=tr['modes'][:n].astype(int).tolist(),
        # the tip-over rule: the walk as walked (on past its falls)
        cycles_walked=int(tipped[0]) + 1 if len(tipped) else w.cycles, x_end=x_end,
        fall_events=int(tr['falls'][int(tipped[0]) if len(tipped) else -1]) if w.cycles else 0,
        tipovers=int(len(tipped) > 0), success_tipover=bool(crossed_end and not len(tipped)),
        stalled_tipover=bool(not crossed_end and not len(tipped)),
        wall_time=w.wall_time)


def summarise(records: list[dict], terrains: Sequence[CourseTerrain], gaits: Sequence[CourseGait]) -> list[dict]:
    """One row per terrain x gait (the gaits not run have ``run=False``)."""
    rows = []
    for t in terrains:
        for g in gaits:
            rs = [r for r in records if r['terrain'] == t.name and r['gait'] == g.name]
            if not rs:
                rows.append(dict(terrain=t.name, gait=g.name, run=False, walks=0,
                                 note=NOT_AVAILABLE_REASON if g.name not in AVAILABLE else 'not run'))
                continue
            cyc = sum(r['cycles'] for r in rs)
            margins = [r['body_margin_p5'] for r in rs if math.isfinite(r['body_margin_p5'])]
            slips = [r['slip_per_m'] for r in rs if math.isfinite(r['slip_per_m'])]
            pats = Counter(r['pattern'] for r in rs)
            rows.append(dict(
                terrain=t.name, gait=g.name, run=True, walks=len(rs),
                success=sum(r['success'] for r in rs) / len(rs),
                falls=sum(1 for r in rs if r['falls']), stalls=sum(r['stalled'] for r in rs),
                tipovers=sum(r['tipovers'] for r in rs),
                success_tipover=sum(r['success_tipover'] for r in rs) / len(rs),
                stalls_tipover=sum(r['stalled_tipover'] for r in rs),
                mean_x_end=sum(r['x_end'] for r in rs) / len(rs),
                fall_events=sum(r['fall_events'] for r in rs),
                per_cycle=sum(r['distance'] for r in rs) / cyc if cyc else 0.0,
                mean_distance=sum(r['distance'] for r in rs) / len(rs),
                mean_x=sum(r['x'] for r in rs) / len(rs),
                body_margin_p5=min(margins) if margins else math.nan,
                min_margin=min(r['min_margin'] for r in rs),
                slip_per_m=sum(slips) / len(slips) if slips else math.nan,
                patterns=dict(pats.most_common()), pattern=pats.most_common(1)[0][0]))
    return rows


def convergence(records: list[dict], terrains: Sequence[CourseTerrain], gait: str = 'free') -> list[dict]:
    """Per terrain, what the free gait settled into, and whether its modes are those it walked on
    flat ground over the cycles both walks lasted (the blind free gait is open loop)."""
    flat = next((r for r in records if r['gait'] == gait and r['terrain'] == 'flat'), None)
    out = []
    for t in terrains:
        rs = [r for r in records if r['gait'] == gait and r['terrain'] == t.name]
        if not rs:
            continue
        same = None
        if flat is not None:
            same = 0
            for r in rs:
                n = min(len(r['modes']), len(flat['modes']))
                same += int(r['modes'][:n] == flat['modes'][:n])
        out.append(dict(terrain=t.name, walks=len(rs), patterns=dict(Counter(r['pattern'] for r in rs)),
                        same_modes_as_flat=same, mean_cycles=sum(r['cycles'] for r in rs) / len(rs)))
    return out


def run_course(terrains: Sequence[CourseTerrain] = TERRAINS, gaits: Sequence[CourseGait] = GAITS,
               seeds: int = SEEDS, distance: float = DISTANCE, workers: int | None = None,
               params: GaitParams | None = None, stall_factor: float = STALL_FACTOR,
               walk_on: bool = False) -> dict[str, Any]:
    """Walk the course (``workers`` processes; None: every core) and measure it; ``walk_on``: the
    walks go on past their falls to their first tip-over (the tip-over rule's columns; a walk ends
    once it has had both: each rule's figures are those of the walk up to its first event)."""
    workers = workers if workers is not None else (os.cpu_count() or 1)
    walks = course_walks(terrains, gaits, seeds, distance, params, stall_factor, walk_on=walk_on)
    metas = [w.pop('_course') for w in walks]
    t0 = time.perf_counter()
    cpu0 = _cpu()
    results = run_walks(walks, workers)
    wall = time.perf_counter() - t0
    cpu = _cpu() - cpu0
    records = [walk_record(r, m, distance) for r, m in zip(results, metas)]
    records.sort(key=lambda r: ([t.name for t in terrains].index(r['terrain']),
                                [g.name for g in gaits].index(r['gait']), r['seed']))
    return dict(
        distance=distance, seeds=seeds, stall_factor=stall_factor, workers=workers, walk_on=walk_on,
        params={k: v for k, v in (params or default_params()).__dict__.items() if k != 'free_rules'},
        terrains=[dict(name=t.name, label=t.label, kind=t.kind, params=t.params, random=t.random)
                  for t in terrains],
        gaits=[dict(name=g.name, gait=g.gait, contacts=g.contacts, follow_ground=g.follow_ground, level=g.level,
                    label=g.label,
                    run=g.name in AVAILABLE) for g in gaits],
        walks=records, table=summarise(records, terrains, gaits),
        convergence={g.name: convergence(records, terrains, g.name) for g in gaits
                     if g.gait == 'free' and g.name in AVAILABLE},
        wall_time=wall, cpu_time=cpu, walks_wall_time=sum(r['wall_time'] for r in records))


def _cpu() -> float:
    """s of CPU used by this process and its finished children (the worker processes)."""
    import resource
    return sum(resource.getrusage(who).ru_utime + resource.getrusage(who).ru_stime
               for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))


__all__ = ['AVAILABLE', 'CourseGait', 'CourseTerrain', 'DISTANCE', 'GAITS', 'SEEDS', 'STALL_FACTOR', 'TERRAINS',
           'convergence', 'course_walks', 'gait_by_name', 'gait_speed', 'run_course', 'summarise',
           'terrain_by_name', 'walk_record']
