"""The thesis' chapter 5 experiments, like for like, on the virtual TigerBugs (``run_walk``).

Each function returns plain data (dicts, lists, numbers: JSON-ready); ``tigerbug experiment``
(tigerbug.cli.experiment) writes them as a report beside the thesis' numbers.

* ``table3``: 5.3.2, the gait efficiency test: from standing, 250 algorithm cycles forward with
  each of the 12 parameter sets (max restrictedness, differential leg motion, swing distance);
  distance, efficiency = distance / (250 x step), Spearman's rho of the 12 sets' order against the
  thesis', the within-block trend (5/60 < 5/80 < 6/60 for every max R), and where the nominal
  distance goes (the gait waiting, held feet sliding, the body's dynamics).
* ``table4``: 5.4, the convergence test: walking +y ("forward in the y direction") from each of
  the 64 combinations of legs starting in stance or swing, the cycle at which the tripod is
  recognised -- its 4th repetition (5.4.1), a repetition read as a whole period (both tripods
  swing) or as one tripod step -- min / median / max over the C(6, n) starts of each row; and the
  least any rule could reach from each start (``least_recognition``).
* ``walks``: 5.2, walking under a body posture (Figures 16-18) and turning about radii (19-20).
* ``priority``: 6.3.4, the leg prioritisation families: LRU against fixed and adaptive (most
  restricted first) on Table 4's convergence and Table 3's efficiency.

The free gait is open loop (its restrictedness is that of the commanded joint angles, 4.4.2: no
sensors), so its leg modes -- everything Table 4 counts -- are the same on every body; Table 4 is
run without a body (``physics='none'``) and checked on the bodies for one start per row (same
support sequence, the falls and the least margin).
"""
from __future__ import annotations

import itertools
import math
import statistics
from dataclasses import replace
from typing import Any, Sequence

import numpy as np

from ..body import BodyPose
from ..control.limits import cap_step
from ..gait.base import BodyStep, GaitParams
from ..gait.free_rules import FreeRules
from ..workspace import home_feet
from .runner import START_READINGS, run_walks

#: Table 3: (max restrictedness, differential leg motion mm, total swing distance mm) -> cm
THESIS_TABLE3 = [((0.6, 5, 60), 25.4), ((0.6, 5, 80), 26.988), ((0.6, 6, 60), 29.528),
                 ((0.75, 5, 60), 21.908), ((0.75, 5, 80), 27.94), ((0.75, 6, 60), 29.845),
                 ((0.9, 5, 60), 28.575), ((0.9, 5, 80), 29.21), ((0.9, 6, 60), 31.433),
                 ((0.95, 5, 60), 22.86), ((0.95, 5, 80), 28.575), ((0.95, 6, 60), 33.02)]
#: Table 4: legs starting in swing -> (seconds, cycles to converge)
THESIS_TABLE4 = {0: (138.5, 367), 1: (78.0, 213), 2: (46.0, 115), 3: (64.0, 177), 4: (40.0, 101),
                 5: (56.0, 147), 6: (68.0, 181)}
#: Figures 19, 20: turning "around a radius of pi/15 (pi/12) radians while walking in x with
#: strides of 15 mm": pi/15 rad of yaw per 15 mm stride, i.e. radii of 71.6 and 57.3 mm.
THESIS_TURNS = {'Figure 19': 0.015 / (math.pi / 15), 'Figure 20': 0.015 / (math.pi / 12)}
RULE_SETS = {'default': FreeRules(), 'thesis': FreeRules.thesis()}
#: Table 4 also runs the default rules without the rules that make the start fast (each one's share).
TABLE4_VARIANTS = {'default-start_in_step': replace(FreeRules(), start_in_step=False),
                   'default-start_in_step-follow_landing': replace(FreeRules(), start_in_step=False,
                                                                   follow_landing=False)}
TABLE4_STEP = 0.005             # m: 5 mm differential leg motion, 60 mm swing (the defaults)
CYCLES3 = 250
CYCLES4 = 400


def _params(max_r: float, step_mm: float, swing_mm: float, rules: FreeRules) -> GaitParams:
    return GaitParams(step_length=step_mm / 1000, swing_distance=swing_mm / 1000,
                      max_restrictedness=max_r, free_rules=rules)


def spearman(a: Sequence[float], b: Sequence[float]) -> float:
    """Spearman's rank correlation (scipy.stats), nan when either side is constant."""
    from scipy.stats import spearmanr
    if len(set(a)) < 2 or len(set(b)) < 2:
        return math.nan
    return float(spearmanr(a, b).statistic)


# ---- Table 3 ----
def table3(physics: Sequence[str] = ('kinematic', 'mujoco'), rules: dict[str, FreeRules] | None = None,
           sets=THESIS_TABLE3, cycles: int = CYCLES3, workers: int = 1, rate_hz: float = 20.0) -> dict:
    """Table 3 for each body and rule set (see the module docstring)."""
    rules = RULE_SETS if rules is None else rules
    out: dict[str, Any] = {'cycles': cycles, 'rate_hz': rate_hz, 'runs': {}}
    for ph in physics:
        for rname, r in rules.items():
            walks = [dict(gait='free', params=_params(mr, st, sw, r), command=BodyStep(st / 1000, 0.0, 0.0),
                          cycles=cycles, physics=ph, rate_hz=rate_hz, traces=False)
                     for (mr, st, sw), _ in sets]
            res = run_walks(walks, workers)
            rows = []
            for ((mr, st, sw), thesis), w in zip(sets, res):
                nominal = cycles * st / 1000
                rows.append(dict(max_r=mr, step_mm=st, swing_mm=sw, thesis_cm=thesis,
                                 thesis_efficiency=thesis / 100 / (CYCLES3 * st / 1000),
                                 distance_cm=w.distance * 100,
                                 efficiency=w.distance / nominal, fed_cm=w.fed * 100,
                                 waited_cm=(nominal - w.fed) * 100, lost_body_cm=(w.fed - w.distance) * 100,
                                 slip_cm=w.slip * 100, dragged=w.dragged, falls=w.falls,
                                 min_margin_mm=w.min_margin * 1000, pattern=w.pattern, onset=w.onset))
            ours = [x['distance_cm'] for x in rows]
            theirs = [x['thesis_cm'] for x in rows]
            out['runs'][f'{ph}/{rname}'] = dict(physics=ph, rules=rname, rows=rows,
                                                spearman_rho=spearman(ours, theirs),
                                                trend=within_block_trend(rows),
                                                furthest=max(rows, key=lambda x: x['distance_cm']))
    thesis_rows = [dict(max_r=mr, step_mm=st, swing_mm=sw, distance_cm=c) for (mr, st, sw), c in sets]
    out['thesis_trend'] = within_block_trend(thesis_rows)
    return out


def within_block_trend(rows: list[dict]) -> dict:
    """Per max restrictedness: does the distance grow 5/60 < 5/80 < 6/60 (5.3.2's observation)?"""
    blocks: dict[str, Any] = {}
    for mr in sorted({x['max_r'] for x in rows}):
        d = {(x['step_mm'], x['swing_mm']): x['distance_cm'] for x in rows if x['max_r'] == mr}
        if all(k in d for k in ((5, 60), (5, 80), (6, 60))):
            blocks[f'{mr:g}'] = bool(d[(5, 60)] < d[(5, 80)] < d[(6, 60)])
    return dict(blocks=blocks, every_block=bool(blocks) and all(blocks.values()))


def loss_sensitivity(max_r: float = 0.9, step_mm: float = 5, swing_mm: float = 60,
                     cycles: int = CYCLES3, variants: dict[str, dict] | None = None,
                     workers: int = 1) -> list[dict]:
    """One Table 3 set on the MuJoCo body with one loss of the model changed at a time (gear play
    2.3, ankle-link deflection 6.3.1, foot friction 5.1): how much of the nominal distance each
    costs. Not a fit: the model's defaults stay what they are."""
    variants = variants if variants is not None else {
        'model defaults': {}, 'gear play 0.02 rad': dict(backlash=0.02),
        'gear play 0.05 rad': dict(backlash=0.05), 'softer ankle link (10 N m/rad)': dict(ankle_stiffness=10.0),
        'slippery floor (friction 0.3)': dict(friction=0.3)}
    p = _params(max_r, step_mm, swing_mm, FreeRules())
    walks = [dict(gait='free', params=p, command=BodyStep(step_mm / 1000, 0.0, 0.0), cycles=cycles,
                  physics='mujoco', body_options=opts, traces=False) for opts in variants.values()]
    nominal = cycles * step_mm / 1000
    return [dict(variant=name, options=opts, distance_cm=w.distance * 100, efficiency=w.distance / nominal,
                 slip_cm=w.slip * 100, falls=w.falls)
            for (name, opts), w in zip(variants.items(), run_walks(walks, workers))]


# ---- Table 4 ----
def starts_with(n: int) -> list[tuple[int, ...]]:
    """The C(6, n) starting combinations with n legs in swing (1 = swing)."""
    return [b for b in itertools.product((0, 1), repeat=6) if sum(b) == n]


def table4(rules: dict[str, FreeRules] | None = None, start_readings: Sequence[str] = START_READINGS,
           cycles: int = CYCLES4, starts: Sequence[tuple[int, ...]] | None = None, workers: int = 1,
           repeats: int = 4, step: BodyStep | None = None) -> dict:
    """Table 4 (see the module docstring): per rule set and start reading, per row the cycles to
    recognition under both readings of a repetition, and the onsets. ``step``: the body's motion
    per cycle (default: +y at 5 mm, as the thesis walked)."""
    rules = RULE_SETS if rules is None else rules
    all_starts = list(starts) if starts is not None else list(itertools.product((0, 1), repeat=6))
    step = BodyStep(0.0, TABLE4_STEP, 0.0) if step is None else step
    out: dict[str, Any] = {'cycles': cycles, 'repeats': repeats, 'runs': {}}
    for rname, r in rules.items():
        p = GaitParams(step_length=TABLE4_STEP, free_rules=r)
        for reading in start_readings:
            walks = [dict(gait='free', params=p, command=step, cycles=cycles, physics='none', start=b,
                          start_reading=reading, repeats=repeats, traces=False) for b in all_starts]
            res = run_walks(walks, workers)
            per = []
            for b, w in zip(all_starts, res):
                tri = w.pattern == 'tripod'
                per.append(dict(start=list(b), pattern=w.pattern or 'none', onset=w.onset if tri else None,
                                period=w.recognised_cycle if tri else None,
                                step=w.recognised_step_cycle if tri else None,
                                period_cycles=w.period_cycles,
                                bound_period=least_recognition(b, reading, p, repeats, 'period'),
                                bound_whole=least_recognition(b, reading, p, repeats, 'period',
                                                              first_swing='whole'),
                                bound_step=least_recognition(b, reading, p, repeats, 'step'),
                                bound_fastest=least_recognition(b, reading, p, repeats, 'period', True)))
            out['runs'][f'{rname}/{reading}'] = dict(rules=rname, start_reading=reading, starts=per,
                                                     rows=_rows(per, cycles))
    return out


def _stat(values: list, cycles: int) -> dict:
    """min / median / max with a start that never converged counted as > cycles (inf)."""
    v = [x if x is not None else math.inf for x in values]
    if not v:
        return dict(min=None, median=None, max=None)
    med = statistics.median(v)
    return dict(min=_num(min(v)), median=_num(med), max=_num(max(v)))


def _num(x: float) -> Any:
    return None if math.isinf(x) else (int(x) if float(x).is_integer() else float(x))


def _rows(per: list[dict], cycles: int) -> list[dict]:
    rows = []
    for n in range(7):
        sel = [x for x in per if sum(x['start']) == n]
        if not sel:
            continue
        t, c = THESIS_TABLE4[n]
        period = _stat([x['period'] for x in sel], cycles)
        rows.append(dict(swing=n, stance=6 - n, starts=len(sel), thesis_cycles=c, thesis_seconds=t,
                         tripod=sum(x['pattern'] == 'tripod' for x in sel),
                         onset=_stat([x['onset'] for x in sel], cycles), period=period,
                         step=_stat([x['step'] for x in sel], cycles),
                         bound_period=_stat([x['bound_period'] for x in sel], cycles),
                         bound_whole=_stat([x['bound_whole'] for x in sel], cycles),
                         bound_step=_stat([x['bound_step'] for x in sel], cycles),
                         bound_fastest=_stat([x['bound_fastest'] for x in sel], cycles),
                         faster=period['median'] is not None and period['median'] < c))
    return rows


FIRST_SWINGS = ('half', 'whole')


def least_recognition(start: Sequence[int], reading: str, params: GaitParams, repeats: int = 4,
                      per: str = 'period', fastest: bool = False, first_swing: str = 'half') -> int:
    """The least cycle at which any rule deciding when legs lift could have the tripod recognised
    from ``start`` (``ConvergenceDetector``'s count), in this model of the free gait (4.2.2, 4.5.3):

    * no two neighbours are ever in the air (the start's pairs excepted until they land);
    * a swing moves the foot at the gait's swing pace: ``swing`` cycles for swing_distance (the
      stance pace times ``swing_pace``, within the swing-time bounds; ``fastest``:
      min_swing_cycles, the fastest the bounds allow); the body walks step_length every cycle;
    * a foot stays within half a swing of home along the walk (the steady tripod's stroke is as
      long as its swing: ``stroke`` = swing_distance / step_length cycles), so every swing after a
      leg's first is a whole one, from the back of the stroke to the front;
    * a leg's first swing (from home, mid-stroke) is half a swing (``first_swing='half'``, what
      ``start_in_step`` does) or a whole one (``'whole'``: rules that only choose when legs lift,
      every swing swing_distance as the thesis swings); a leg in the air at the apex
      (``reading='apex'``) is half-way through its swing, above home.

    So the tripod's period is ``P = stroke + swing`` and its first one ``U1 = h + stroke`` when it
    opens with half swings (h = half a swing's cycles), ``P`` otherwise. The first unit opens
    (``t0``) at cycle 0 when no leg starts in the air or those that do are all of one tripod
    (that tripod's legs on the ground join them with half swings; with whole swings only when they
    are the whole tripod); when they span both tripods no state before their landing (cycle h - 1:
    they land together) is part of a tripod, so the unit opens then, with all legs down.
    ``reading='ground'``: a leg in swing mode still on the ground may be set down at once (as no
    leg in the air). Recognised: ``t0 + U1 + (n - 1) P``, n = ``repeats`` whole periods
    (``per='period'``) or repeats / 2 (``'step'``: the repeats-th tripod step).
    """
    if first_swing not in FIRST_SWINGS:
        raise ValueError(f'first_swing must be one of {FIRST_SWINGS}, got {first_swing!r}')
    air = frozenset(k for k, b in enumerate(start) if b)
    if reading == 'ground':
        air = frozenset()
    tripods = (frozenset({0, 2, 4}), frozenset({1, 3, 5}))
    stroke = int(math.ceil(params.swing_distance / params.step_length - 1e-9))
    pace = params.free_rules.swing_pace
    swing = params.min_swing_cycles if fastest else \
        min(max(params.swing_distance / (pace * params.step_length), params.min_swing_cycles),
            params.max_swing_cycles)
    swing_cycles = int(math.ceil(swing - 1e-9))
    half = int(math.ceil(0.5 * swing - 1e-9))
    period = stroke + swing_cycles
    short = half + stroke                              # a first unit opened by half swings
    if not air or any(air <= t for t in tripods):
        t0 = 0
        if first_swing == 'half' or air in tripods:
            first = short
        else:
            first = period
    else:
        t0 = half - 1
        first = short if first_swing == 'half' else period
    n = repeats if per == 'period' else repeats // 2
    return t0 + first + (n - 1) * period


def body_check(rules: FreeRules, physics: Sequence[str], reading: str = 'apex',
               cycles: int = CYCLES4, workers: int = 1, rows: Sequence[int] = range(7)) -> list[dict]:
    """One start per row of Table 4 on each body: the support sequence equals the bodiless run's
    (the gait is open loop), with the body's falls and least margin."""
    p = GaitParams(step_length=TABLE4_STEP, free_rules=rules)
    step = BodyStep(0.0, TABLE4_STEP, 0.0)
    picks = [starts_with(n)[len(starts_with(n)) // 2] for n in rows]
    out = []
    ref = run_walks([dict(gait='free', params=p, command=step, cycles=cycles, physics='none', start=b,
                          start_reading=reading, traces=False) for b in picks], workers)
    for ph in physics:
        res = run_walks([dict(gait='free', params=p, command=step, cycles=cycles, physics=ph, start=b,
                              start_reading=reading, traces=False) for b in picks], workers)
        for b, r0, w in zip(picks, ref, res):
            out.append(dict(physics=ph, start=list(b), same_sequence=w.support_sequence == r0.support_sequence,
                            recognised=w.recognised_cycle, falls=w.falls, min_margin_mm=w.min_margin * 1000,
                            distance_cm=w.distance * 100))
    return out


# ---- 5.2 walks ----
#: Figures 16-18: rotations about x, y, z; translations along x, y, z; and Figure 18's compound
#: posture (a rotation about -z, a translation along y and a rotation about +x).
POSTURES = {
    'neutral': BodyPose(),
    'roll +0.15 rad (Fig. 16 x)': BodyPose(roll=0.15), 'pitch +0.15 rad (Fig. 16 y)': BodyPose(pitch=0.15),
    'yaw +0.2 rad (Fig. 16 z)': BodyPose(yaw=0.2),
    'x +20 mm (Fig. 17 x)': BodyPose(x=0.02), 'y +20 mm (Fig. 17 y)': BodyPose(y=0.02),
    'z +20 mm (Fig. 17 z)': BodyPose(z=0.02),
    'Fig. 18: yaw -0.2, y +20 mm, roll +0.1': BodyPose(y=0.02, roll=0.1, yaw=-0.2),
}
TURN_RADII = (THESIS_TURNS['Figure 20'], THESIS_TURNS['Figure 19'], 0.15, 0.3, 0.6, math.inf)


def turn_step(radius: float, travel: float = 0.005) -> BodyStep:
    """A cycle's BodyStep walking +x on a circle of ``radius`` (m; inf: straight; 0: turning in
    place; left turn for radius > 0), scaled so that no home foot travels more than ``travel``
    (the controller's cap, ``tigerbug.control.limits.cap_step``)."""
    small = 1e-4                                        # m: a step on which travel is linear
    if radius == 0.0:                                 # turning in place
        s = BodyStep(0.0, 0.0, small)
    else:
        k = 0.0 if math.isinf(radius) else 1.0 / radius
        s = BodyStep(small, 0.0, small * k)
    home = home_feet()
    moved = s.ground_motion(home) - home
    f = travel / float(np.max(np.hypot(moved[:, 0], moved[:, 1])))
    return cap_step(BodyStep(s.dx * f, 0.0, s.dyaw * f), travel, home)


def walked_radius(pose: np.ndarray) -> float:
    """Radius of the body's path (m): its length over the heading it turned (unwrapped); inf when
    it turned less than a milliradian."""
    if len(pose) < 2:
        return math.inf
    length = float(np.sum(np.hypot(np.diff(pose[:, 0]), np.diff(pose[:, 1]))))
    turned = float(np.unwrap(pose[:, 5])[-1] - pose[0, 5])
    return math.inf if abs(turned) < 1e-3 else length / abs(turned)


def walks(physics: Sequence[str] = ('kinematic', 'mujoco'), gaits: Sequence[str] = ('tripod', 'free'),
          cycles: int = 200, postures: dict[str, BodyPose] | None = None,
          radii: Sequence[float] = TURN_RADII, workers: int = 1) -> dict:
    """5.2: the walks, on each body and gait; traces kept for the plots (pose per cycle)."""
    postures = POSTURES if postures is None else postures
    out: dict[str, Any] = {'cycles': cycles, 'posture': [], 'turns': []}
    p = GaitParams(step_length=0.005)
    for ph in physics:
        for g in gaits:
            res = run_walks([dict(gait=g, params=p, command=BodyStep(0.005, 0.0, 0.0), cycles=cycles,
                                  physics=ph, posture=pose) for pose in postures.values()], workers)
            for (name, pose), w in zip(postures.items(), res):
                pt = w.traces['pose']
                out['posture'].append(dict(
                    physics=ph, gait=g, posture=name, asked=dict(x=pose.x, y=pose.y, z=pose.z, roll=pose.roll,
                                                                 pitch=pose.pitch, yaw=pose.yaw),
                    roll=float(np.mean(pt[:, 3])), pitch=float(np.mean(pt[:, 4])),
                    height=float(np.mean(pt[:, 2])), distance_cm=w.distance * 100,
                    heading_change=w.displacement[2], falls=w.falls, min_margin_mm=w.min_margin * 1000,
                    pattern=w.pattern, trace=pt[:, [0, 1, 3, 4]].round(5).tolist()))
            steps = [turn_step(r) for r in radii]
            res = run_walks([dict(gait=g, params=p, command=s, cycles=cycles, physics=ph) for s in steps], workers)
            for r, s, w in zip(radii, steps, res):
                trace = w.traces['pose']
                xy = trace[:, :2]
                out['turns'].append(dict(
                    physics=ph, gait=g, radius=None if math.isinf(r) else r, step=[s.dx, s.dy, s.dyaw],
                    measured_radius=_num(walked_radius(trace)), commanded_turn=float(np.sum(w.traces['moved'][:, 2])),
                    heading=float(np.unwrap(trace[:, 5])[-1]), distance_cm=w.distance * 100, falls=w.falls,
                    min_margin_mm=w.min_margin * 1000, pattern=w.pattern, xy=xy.round(5).tolist()))
    return out


# ---- 6.3.4 leg prioritisation ----
def priority(priorities: Sequence[str] = ('lru', 'fixed', 'adaptive'), physics: Sequence[str] = ('kinematic',),
             start_reading: str = 'apex', cycles4: int = CYCLES4, cycles3: int = CYCLES3, sets=THESIS_TABLE3,
             starts: Sequence[tuple[int, ...]] | None = None, workers: int = 1) -> dict:
    """LRU against fixed and adaptive priority. With ``yield_to_restricted`` (a default rule) the
    more restricted of two neighbours that both want the swing goes first whatever the order, so
    the order only breaks exact ties: each priority is run without it (the order decides), and
    the default rules are the reference."""
    rules = {'default (lru + yield)': FreeRules()}
    rules.update({pr: replace(FreeRules(), priority=pr, yield_to_restricted=False) for pr in priorities})
    t4 = table4(rules, (start_reading,), cycles4, starts, workers)
    # turning in place all legs are alike: there the order decides which of two neighbours goes
    turn = turn_step(0.0)
    t4_turn = table4(rules, (start_reading,), cycles4, starts, workers, step=turn)
    t3 = table3(physics, rules, sets, cycles=cycles3, workers=workers)
    return dict(table4=t4, table4_turning=t4_turn, table3=t3)


__all__ = ['CYCLES3', 'CYCLES4', 'POSTURES', 'RULE_SETS', 'TABLE4_VARIANTS', 'THESIS_TABLE3', 'THESIS_TABLE4', 'THESIS_TURNS',
           'TURN_RADII', 'FIRST_SWINGS', 'body_check', 'walked_radius', 'least_recognition', 'loss_sensitivity', 'priority',
           'spearman', 'starts_with', 'table3', 'table4', 'turn_step', 'walks', 'within_block_trend']
