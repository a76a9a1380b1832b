#!/usr/bin/env python3
"""Free gait benchmark (issue 6): the thesis' Tables 3 and 4 on the virtual TigerBug, Figure 21,
a gait diagram of a converging run, and the core's speed.

    python bench/free_gait.py            (inside the workspace environment, or with src/ on PYTHONPATH)
    python bench/free_gait.py --all      (also: convergence under every Table 3 parameter set)

Walking direction: "forward" is +x of base_link (REP-103; the thesis walked along its y); the
convergence table is repeated along +y as a check. One algorithm cycle moves the stance feet by
the "differential leg motion" (5 or 6 mm, i.e. 0.1 or 0.12 m/s at 20 Hz), so cycle counts compare
with the thesis directly.

Table 3: from standing, 250 cycles forward; the distance is the virtual body's odometry
(tigerbug.experiment.run_walk on the kinematic body: the inverse kinematics of the gait's feet),
which includes the slide of stance feet the gait holds in place (4.5.2). `tigerbug experiment`
runs the thesis' experiments like for like (both virtual robots, both rule sets). Table 4: all 64 starting combinations; a leg
"starting in swing" is in the middle of its swing (above its home position at the apex, half a
swing to go); where two neighbours start in the air the body waits until their swings have
landed (no leg may lift next to a leg in the air), then walks. "Cycles to converge" as the thesis
counted them is the cycle at which the 4th repetition completed (5.4.1: when an observer can say
so; "faster?" compares its median with the thesis); the first cycle of the tripod, found by looking
back, is shown too.

PNG files go to bench/out/ (git-ignored).
"""
from __future__ import annotations

import argparse
import itertools
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src'))

import matplotlib  # noqa: E402

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from tigerbug.convergence import settled_pattern  # noqa: E402
from tigerbug.gait.base import SWING, BodyStep, GaitParams  # noqa: E402
from tigerbug.experiment import run_walk  # noqa: E402
from tigerbug.gait.free import DEFAULT_NEAR_BAND, FreeGait  # noqa: E402
from tigerbug.kinematics import inverse_kinematics  # noqa: E402
from tigerbug.restrictedness import Restrictedness, parameter_restrictedness  # noqa: E402
from tigerbug.workspace import home_feet  # noqa: E402

OUT = Path(__file__).resolve().parent / 'out'
HOME = home_feet()

#: Table 3: (max restrictedness, differential leg motion mm, swing distance mm) -> cm
THESIS_TABLE3 = [((0.6, 5, 60), 25.4), ((0.6, 5, 80), 26.988), ((0.6, 6, 60), 29.528),
                 ((0.75, 5, 60), 21.908), ((0.75, 5, 80), 27.94), ((0.75, 6, 60), 29.845),
                 ((0.9, 5, 60), 28.575), ((0.9, 5, 80), 29.21), ((0.9, 6, 60), 31.433),
                 ((0.95, 5, 60), 22.86), ((0.95, 5, 80), 28.575), ((0.95, 6, 60), 33.02)]
#: Table 4: legs starting in swing -> (seconds, cycles to converge)
THESIS_TABLE4 = {0: (138.5, 367), 1: (78, 213), 2: (46, 115), 3: (64, 177), 4: (40, 101),
                 5: (56, 147), 6: (68, 181)}

DEFAULTS = GaitParams(step_length=0.005)          # max_restrictedness 0.9, swing 60 mm, 30 mm high


def start(bits, params, **kw):
    modes = np.array(bits, dtype=np.uint8)
    feet = HOME.copy()
    feet[modes == SWING, 2] += params.foot_height
    return FreeGait(feet, modes, params, swing_progress=0.5 * modes, **kw)


def forward(params, axis='x'):
    s = params.step_length
    return BodyStep(s, 0.0, 0.0) if axis == 'x' else BodyStep(0.0, s, 0.0)


# ---- Table 3 ----
def table3_run(max_r, step_mm, swing_mm, hold='leg', cycles=250):
    p = GaitParams(step_length=step_mm / 1000, swing_distance=swing_mm / 1000, max_restrictedness=max_r)
    r = run_walk('free', p, forward(p), cycles, physics='kinematic', gait_options=dict(hold=hold),
                 traces=False)
    return dict(distance=r.displacement[0], fed=r.fed, dragged=r.dragged, slip=r.slip, falls=r.falls,
                pattern=r.pattern or '-', onset=r.onset)


def table3():
    print('Table 3: distance walked in 250 algorithm cycles from standing, forward (+x), on the virtual'
          ' TigerBug (odometry of tigerbug.sim.VirtualBody)')
    print('  max R  step  swing |  thesis |    ours  (feet moved  slid  held leg-cycles  pattern@cycle)'
          ' | hold=body')
    rows = []
    for (max_r, step, swing), thesis in THESIS_TABLE3:
        r = table3_run(max_r, step, swing)
        b = table3_run(max_r, step, swing, hold='body')
        pat = f"{r['pattern']}@{r['onset']}" if r['onset'] is not None else r['pattern']
        print(f'  {max_r:5.2f} {step:4d}mm {swing:3d}mm | {thesis:5.1f}cm | {r["distance"] * 100:5.1f}cm '
              f'({r["fed"] * 100:5.1f}cm  {r["slip"] * 100:4.1f}cm  {r["dragged"]:4d}  {pat:>10s}) |'
              f' {b["distance"] * 100:5.1f}cm ({b["pattern"]})')
        assert r['falls'] == 0 and b['falls'] == 0
        rows.append((max_r, step, swing, thesis, r, b))
    best = max(rows, key=lambda x: x[4]['distance'])
    print(f'  furthest: {best[0]} / {best[1]} mm / {best[2]} mm: {best[4]["distance"] * 100:.1f} cm'
          f' (the thesis: 0.95 / 6 / 60, 33.0 cm)')
    print('  (the most a 250-cycle walk can make is 250 x step: 125 cm at 5 mm, 150 cm at 6 mm; the'
          ' thesis robot made about a fifth of that, ours loses what the legs wait and slide)')
    return rows


# ---- Table 4 ----
def table4(axis='x', params=DEFAULTS, cycles=400, verbose=True, **kw):
    per_count: dict[int, list] = {n: [] for n in range(7)}
    names: dict[str, int] = {}
    worst_start = None
    t0 = time.perf_counter()
    for bits in itertools.product((0, 1), repeat=6):
        r = run_walk('free', params, forward(params, axis), cycles, physics='none', start=bits,
                     start_reading='apex', gait_options=kw, traces=False)
        name = r.pattern or 'none'
        names[name] = names.get(name, 0) + 1
        if name == 'tripod':
            per_count[sum(bits)].append((r.onset, r.recognised_cycle, bits))
            if worst_start is None or r.onset > worst_start[0]:
                worst_start = (r.onset, bits)
    wall = time.perf_counter() - t0
    if verbose:
        print(f'Table 4 ({"+x" if axis == "x" else "+y"}): cycles to converge from all 64 starts '
              f'({64 * cycles} cycles simulated in {wall:.1f} s); patterns: {names}')
        print('  swing stance starts |  thesis         | ours: to tripod      recognised (4th rep.)'
              '  faster?')
        print('  legs  legs          |  time   cycles  |   median  worst      median  worst')
        for n in range(7):
            rows = per_count[n]
            starts = len([b for b in itertools.product((0, 1), repeat=6) if sum(b) == n])
            t, c = THESIS_TABLE4[n]
            if rows:
                on = [r[0] for r in rows]
                det = [r[1] for r in rows]
                ok = 'yes' if statistics.median(det) < c else 'NO'     # counted at recognition (5.4.1)
                print(f'  {n:4d} {6 - n:6d} {len(rows):2d}/{starts:<2d}   | {t:5.1f}s {c:6d}   |'
                      f'   {statistics.median(on):6.0f} {max(on):6d}     {statistics.median(det):6.0f}'
                      f' {max(det):6d}   {ok}')
            else:
                print(f'  {n:4d} {6 - n:6d}  0/{starts:<2d}   | {t:5.1f}s {c:6d}   |   (none converged to tripod)')
    return per_count, names, worst_start, wall


# ---- figures ----
def figure21(path):
    q = np.linspace(-1.05, 1.05, 400)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for s in (0.001, 0.1, 0.4):
        ax.plot(q, parameter_restrictedness(q, -1.05, 1.05, s), label=f'smoothing {s}')
    ax.set_xlabel('hip servo angle (rad), Table 1 limits +-1.05')
    ax.set_ylabel('restrictedness R (Eq. 11, 12)')
    ax.set_title('Restrictedness of a hip servo over its range (cf. thesis Fig. 13-15, 21)')
    ax.set_ylim(0, 1.05)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def gait_diagram(bits, path, params=DEFAULTS, cycles=220):
    r = run_walk('free', params, forward(params), cycles, physics='none', start=bits, start_reading='apex')
    modes, rr = r.traces['modes'], r.traces['restrictedness']
    pat = settled_pattern(modes)
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(11, 5.5), sharex=True,
                                  gridspec_kw={'height_ratios': [1.1, 1]})
    ax.imshow(modes.T, aspect='auto', cmap='Greys', interpolation='nearest',
              extent=(-0.5, cycles - 0.5, 6.5, 0.5))
    ax.set_yticks(range(1, 7))
    ax.set_yticklabels([f'leg {k}' for k in range(1, 7)])
    start_txt = ''.join('W' if b else 'S' for b in bits)
    ax.set_title(f'Free gait from start {start_txt} (W = in swing), walking +x: swing black, stance white')
    if pat is not None:
        for x, label in ((pat.onset, f'{pat.name} from cycle {pat.onset}'),
                         (pat.detected_at, f'recognised at {pat.detected_at} (4 repetitions)')):
            ax.axvline(x - 0.5, color='tab:red', lw=1.2)
            ax.text(x + 1, 0.8, label, color='tab:red', fontsize=8, va='top')
    for k in range(6):
        ax2.plot(rr[:, k], lw=0.9, label=f'leg {k + 1}')
    ax2.axhline(params.max_restrictedness, color='k', ls='--', lw=0.8)
    ax2.axhline(params.max_restrictedness - DEFAULT_NEAR_BAND, color='k', ls=':', lw=0.8)
    ax2.set_ylabel('total R (Eq. 13)')
    ax2.set_xlabel('algorithm cycle')
    ax2.legend(ncol=6, fontsize=7, loc='upper right')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return pat


# ---- speed ----
def speed(cycles=5000):
    g = start((0,) * 6, DEFAULTS)
    step = forward(DEFAULTS)
    for _ in range(200):
        g.step(step)
    best = 0.0
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(cycles):
            g.step(step)
        best = max(best, cycles / (time.perf_counter() - t0))
    r = Restrictedness()
    t0 = time.perf_counter()
    for _ in range(cycles):
        r.of_feet(HOME)
    per_r = (time.perf_counter() - t0) / cycles * 1e6
    t0 = time.perf_counter()
    for _ in range(cycles):
        inverse_kinematics(HOME)
    per_ik = (time.perf_counter() - t0) / cycles * 1e6
    return best, per_r, per_ik


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--all', action='store_true', help='convergence under every Table 3 parameter set')
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    p = DEFAULTS
    print(f'Free gait defaults: max_restrictedness {p.max_restrictedness}, swing_distance '
          f'{p.swing_distance * 1000:.0f} mm, foot_height {p.foot_height * 1000:.0f} mm, smoothing '
          f'{p.smoothing}, near band {DEFAULT_NEAR_BAND} (a leg may lift at R >= max - band), '
          f'hold=leg, LRU + yield to the more restricted neighbour + opposite-leg stagger; '
          f'differential leg motion {p.step_length * 1000:.0f} mm/cycle')
    r0 = Restrictedness()
    print('Restrictedness parameters (Eq. 11 ranges): ' + ', '.join(
        f'{q.name} [{q.minimum:.3f}, {q.maximum:.3f}]' for q in r0.parameters) +
        '; of the two foot distances only the one towards which the leg moves counts')
    cps, per_r, per_ik = speed()
    print(f'Speed: {cps:,.0f} free-gait cycles per second (the core, one FreeGait.step each; goal'
          f' >= 2,000); restrictedness of six legs {per_r:.0f} us of which inverse kinematics'
          f' {per_ik:.0f} us')
    print()
    table3()
    print()
    per_x, names_x, worst_x, wall_x = table4('x')
    print()
    per_y, names_y, worst_y, wall_y = table4('y')
    print()
    ok = all(len(per_y[n]) == len([b for b in itertools.product((0, 1), repeat=6) if sum(b) == n])
             and statistics.median(r[1] for r in per_y[n]) < THESIS_TABLE4[n][1] for n in range(7))
    print(f'Goal (+y, as the thesis walked): every start converges to the tripod, recognised (4th whole'
          f' period) in fewer cycles than the thesis (median) in every row: {"met" if ok else "NOT met"};'
          f' full sweep of 64 starts x 400 cycles: {wall_x:.1f} s (tigerbug experiment table4: both'
          f' rule sets, both readings)')
    if args.all:
        print()
        print('Convergence (+x) under each Table 3 parameter set: tripod starts / 64, worst cycles to it')
        for (max_r, step, swing), _ in THESIS_TABLE3:
            pp = GaitParams(step_length=step / 1000, swing_distance=swing / 1000, max_restrictedness=max_r)
            per, names, worst, _ = table4('x', pp, cycles=400, verbose=False)
            n_tri = sum(len(v) for v in per.values())
            print(f'  {max_r:5.2f} {step}mm {swing}mm: {n_tri:2d}/64 tripod, worst {worst[0] if worst else "-"}'
                  f' cycles; {names}')
    figure21(OUT / 'fig21_hip_restrictedness.png')
    pat = gait_diagram(worst_x[1], OUT / 'gait_diagram.png')
    print()
    print(f'Figures: {OUT / "fig21_hip_restrictedness.png"}, {OUT / "gait_diagram.png"} (the slowest'
          f' +x start, {"".join(str(b) for b in worst_x[1])}: {pat.describe() if pat else "no pattern"},'
          f' from cycle {pat.onset if pat else "-"})')


if __name__ == '__main__':
    main()
