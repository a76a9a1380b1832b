"""`tigerbug report BAG`: the analysis the thesis did in MATLAB, from a recorded walk.

Reads the bag with rosbags (the message definitions embedded in it; no ROS needed) and writes,
with matplotlib (Agg):

- ``gait_diagram.png``   legs x algorithm cycles, stance black / swing white (as Figure 11), the
                         convergence onset marked
- ``restrictedness.png`` total restrictedness R of each leg per cycle (Eq. 13) against the
                         maximum restrictedness
- ``path.png``           the body's path in odom (x, y), with its heading: the virtual robot's ground
                         truth (``ground_truth/odom``) where recorded, and the leg odometry (``odom``)
- ``speed.png``          body speed from odom and the commanded speed from gait_state over time
- ``odometry.png``       where both were recorded: the leg odometry's position error against the
                         ground truth over the distance walked (its drift per metre)
- ``stability.png``      static stability margin per cycle (negative: statically unstable)
- ``filmstrip.png``, ``walk.gif``  the robot model replaying the walk (MuJoCo offscreen, EGL;
                         ``tigerbug.cli.filmstrip``); without OpenGL the report says so and goes on
- ``report.md``          a one-page summary with the figures, and ``summary.json`` (the numbers)

Convergence follows the thesis (5.4.1): the legs' support sequence must repeat a periodic gait
at least four times in a row (``tigerbug.convergence``). Cycles are counted from the first cycle in
which the robot walked.
"""
from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import LEG_COUNT
from .tables import pyplot, save_figure

STANCE, SWING = 0, 1


@dataclass
class Walk:
    """The series of a recorded walk (times in s from the first message of the bag)."""
    gait_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cycle: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    modes: np.ndarray = field(default_factory=lambda: np.zeros((0, LEG_COUNT), dtype=np.uint8))
    restrictedness: np.ndarray = field(default_factory=lambda: np.zeros((0, LEG_COUNT)))
    margin: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gait: list = field(default_factory=list)
    pattern: list = field(default_factory=list)
    state: list = field(default_factory=list)
    converged_cycle: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    cmd: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))           # vx, vy, wz applied
    odom_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    odom_stamp: np.ndarray = field(default_factory=lambda: np.zeros(0))         # header stamps, s
    odom_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    odom_yaw: np.ndarray = field(default_factory=lambda: np.zeros(0))
    odom_z: np.ndarray = field(default_factory=lambda: np.zeros(0))
    odom_twist: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))    # vx, vy (base_link), wz
    odom_source: str = ''               # 'ground truth' or 'leg odometry': what odom_* above are
    leg_t: np.ndarray = field(default_factory=lambda: np.zeros(0))              # leg odometry beside
    leg_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))        # the ground truth
    leg_yaw: np.ndarray = field(default_factory=lambda: np.zeros(0))
    leg_sigma: np.ndarray = field(default_factory=lambda: np.zeros(0))          # its position 1 sigma, m
    falls: int | None = None            # from the virtual robot's diagnostics, if it reports them
    topics: dict = field(default_factory=dict)                                 # topic -> message count
    duration: float = 0.0
    max_restrictedness: float | None = None


def _yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _get(msg, name, default=None):
    return getattr(msg, name, default)


def load(bag: str | Path, namespace_suffix: bool = True) -> Walk:
    """Read gait_state, odom, ground_truth/odom and diagnostics of ``bag`` (any namespace: matched
    by the end of the name)."""
    from rosbags.highlevel import AnyReader
    w = Walk()
    gait_rows, odom_rows, truth_rows = [], [], []
    falls = []
    with AnyReader([Path(bag)]) as reader:
        w.topics = {}
        for c in reader.connections:
            w.topics[c.topic] = w.topics.get(c.topic, 0) + c.msgcount
        start = reader.start_time
        w.duration = max(0.0, (reader.end_time - reader.start_time) * 1e-9) if reader.message_count else 0.0
        wanted = [c for c in reader.connections
                  if c.topic.rsplit('/', 1)[-1] in ('gait_state', 'odom', 'diagnostics')]
        for conn, stamp, raw in reader.messages(connections=wanted):
            t = (stamp - start) * 1e-9
            name = conn.topic.rsplit('/', 1)[-1]
            msg = reader.deserialize(raw, conn.msgtype)
            if name == 'gait_state':
                gait_rows.append((t, msg))
            elif conn.topic.endswith('ground_truth/odom'):
                truth_rows.append((t, msg))
            elif name == 'odom':
                odom_rows.append((t, msg))
            elif name == 'diagnostics':
                for status in msg.status:
                    for kv in status.values:
                        if kv.key == 'falls':
                            try:
                                falls.append(int(float(kv.value)))
                            except ValueError:
                                pass
                        elif kv.key == 'max_restrictedness' and w.max_restrictedness is None:
                            try:
                                w.max_restrictedness = float(kv.value)
                            except ValueError:
                                pass
    if gait_rows:
        gait_rows.sort(key=lambda r: (r[1].cycle, r[0]))
        w.gait_t = np.array([t for t, _ in gait_rows])
        w.cycle = np.array([m.cycle for _, m in gait_rows], dtype=np.int64)
        w.modes = np.array([list(m.leg_mode) for _, m in gait_rows], dtype=np.uint8).reshape(-1, LEG_COUNT)
        w.restrictedness = np.array([list(m.restrictedness) for _, m in gait_rows], dtype=float).reshape(-1, LEG_COUNT)
        w.margin = np.array([m.stability_margin for _, m in gait_rows], dtype=float)
        w.gait = [m.gait for _, m in gait_rows]
        w.pattern = [m.pattern for _, m in gait_rows]
        w.state = [_get(m, 'state', '') for _, m in gait_rows]
        w.converged_cycle = np.array([_get(m, 'converged_cycle', 0) for _, m in gait_rows], dtype=np.int64)
        w.cmd = np.array([[_get(m, 'vx', 0.0), _get(m, 'vy', 0.0), _get(m, 'wz', 0.0)] for _, m in gait_rows])
    if truth_rows:
        if odom_rows:
            w.leg_t = np.array([t for t, _ in odom_rows])
            w.leg_xy = np.array([[m.pose.pose.position.x, m.pose.pose.position.y] for _, m in odom_rows])
            w.leg_yaw = np.array([_yaw(m.pose.pose.orientation) for _, m in odom_rows])
            w.leg_sigma = np.array([math.sqrt(max(0.0, m.pose.covariance[0] + m.pose.covariance[7]))
                                    for _, m in odom_rows])
        odom_rows, w.odom_source = truth_rows, 'ground truth'
    elif odom_rows:
        w.odom_source = 'leg odometry'
    if odom_rows:
        w.odom_t = np.array([t for t, _ in odom_rows])
        w.odom_stamp = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in odom_rows])
        w.odom_xy = np.array([[m.pose.pose.position.x, m.pose.pose.position.y] for _, m in odom_rows])
        w.odom_z = np.array([m.pose.pose.position.z for _, m in odom_rows])
        w.odom_yaw = np.array([_yaw(m.pose.pose.orientation) for _, m in odom_rows])
        w.odom_twist = np.array([[m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z]
                                 for _, m in odom_rows])
    if falls:
        # the robot's fall counter: every rise counts (a restarted robot starts again from 0)
        w.falls = falls[0] + sum(max(0, b - a) for a, b in zip(falls, falls[1:]))
    return w


# ---- analysis (pure numpy) ------------------------------------------------------------------------
def walking_mask(w: Walk) -> np.ndarray:
    """Cycles in which the robot walked: the controller said so, or a leg was in swing."""
    if not len(w.cycle):
        return np.zeros(0, dtype=bool)
    by_state = np.array([s == 'walking' for s in w.state], dtype=bool)
    return by_state | (w.modes == SWING).any(axis=1)


def path_length(xy: np.ndarray) -> float:
    if len(xy) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())


def turned(yaw: np.ndarray) -> float:
    """Total signed rotation (rad), unwrapped."""
    if len(yaw) < 2:
        return 0.0
    return float(np.unwrap(yaw)[-1] - np.unwrap(yaw)[0])


def _odom_intervals(w: Walk) -> tuple[np.ndarray, np.ndarray]:
    """Intervals between consecutive odom messages (s) from their header stamps, or their receive
    times where the stamps are missing or not increasing; and the mask of usable (non-zero) ones."""
    stamps = w.odom_stamp if len(w.odom_stamp) == len(w.odom_t) else w.odom_t
    if not (np.all(stamps > 0) and np.all(np.diff(stamps) >= 0)):
        stamps = w.odom_t
    dt = np.diff(stamps)
    return dt, dt > 1e-6


def speed_series(w: Walk) -> tuple[np.ndarray, np.ndarray]:
    """Body speed over time (m/s) from the odom positions, over the time between the messages'
    header stamps (when the robot measured them; receive times bunch up under load), plotted at
    their receive time."""
    if len(w.odom_t) < 2:
        return np.zeros(0), np.zeros(0)
    dt, ok = _odom_intervals(w)
    v = np.linalg.norm(np.diff(w.odom_xy, axis=0), axis=1)[ok] / dt[ok]
    return w.odom_t[1:][ok], v


def yaw_rate_series(w: Walk) -> tuple[np.ndarray, np.ndarray]:
    """Turn rate over time (rad/s) from the odom headings (header-stamp intervals, as speed)."""
    if len(w.odom_t) < 2:
        return np.zeros(0), np.zeros(0)
    dt, ok = _odom_intervals(w)
    return w.odom_t[1:][ok], np.diff(np.unwrap(w.odom_yaw))[ok] / dt[ok]


def convergence(w: Walk) -> dict:
    """When the free gait's legs settled into a periodic gait (thesis 5.4.1)."""
    from ..convergence import ConvergenceDetector
    out = {'pattern': '', 'onset_cycle': None, 'detected_cycle': None, 'cycles_to_converge': None,
           'controller_pattern': '', 'controller_converged_cycle': None, 'period_cycles': None}
    walking = walking_mask(w)
    if not walking.any():
        return out
    first = int(np.argmax(walking))
    start_cycle = int(w.cycle[first])
    det = ConvergenceDetector(start_cycle=start_cycle)
    for i in range(first, len(w.cycle)):
        det.cycle = int(w.cycle[i])
        pattern = det.update(w.modes[i])
        if pattern is not None:
            out.update(pattern=pattern.name, onset_cycle=pattern.onset, detected_cycle=pattern.detected_at,
                       cycles_to_converge=pattern.detected_at - start_cycle, period_cycles=pattern.cycles,
                       description=pattern.describe())
            break
    reported = [(int(c), p) for c, p in zip(w.converged_cycle, w.pattern) if c > 0 and p]
    if reported:
        out['controller_converged_cycle'], out['controller_pattern'] = reported[0]
    gaits = set(w.gait)
    out['fixed_gait'] = bool(gaits) and gaits <= set(FIXED_GAITS)
    if out['fixed_gait']:
        # A fixed gait is its pattern from its first step: say which (the controller's name for
        # it, else the gait's own), from the first walking cycle, recognised or not yet.
        named = [p for p in w.pattern if p] or sorted(gaits)
        if not out['pattern']:
            out.update(pattern=named[0], onset_cycle=start_cycle)
        out['start_cycle'] = start_cycle
    return out


def odometry_drift(w: Walk) -> dict | None:
    """The leg odometry against the ground truth (both recorded): its start aligned on the truth's,
    position error over the distance the truth walked. None unless both are in the bag."""
    if len(w.leg_t) < 2 or len(w.odom_t) < 2:
        return None
    t0, t1 = max(w.leg_t[0], w.odom_t[0]), min(w.leg_t[-1], w.odom_t[-1])
    if t1 <= t0:
        return None
    keep = (w.odom_t >= t0) & (w.odom_t <= t1)
    tt, txy, tyaw = w.odom_t[keep], w.odom_xy[keep], np.unwrap(w.odom_yaw[keep])
    lx = np.interp(tt, w.leg_t, w.leg_xy[:, 0])
    ly = np.interp(tt, w.leg_t, w.leg_xy[:, 1])
    lyaw = np.interp(tt, w.leg_t, np.unwrap(w.leg_yaw))
    sigma = np.interp(tt, w.leg_t, w.leg_sigma) if len(w.leg_sigma) == len(w.leg_t) else np.zeros(len(tt))
    # the leg odometry's start pose put on the truth's (SE(2)): compare what each did since then
    d = tyaw[0] - lyaw[0]
    c, s_ = math.cos(d), math.sin(d)
    px, py = lx - lx[0], ly - ly[0]
    ax = txy[0, 0] + c * px - s_ * py
    ay = txy[0, 1] + s_ * px + c * py
    err = np.hypot(ax - txy[:, 0], ay - txy[:, 1])
    walked = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(txy, axis=0), axis=1))])
    dist = float(walked[-1])
    return {
        'distance_m': dist,
        'end_error_m': float(err[-1]),
        'max_error_m': float(err.max()),
        'heading_error_rad': float((lyaw[-1] + d) - tyaw[-1]),
        'drift_per_m': float(err[-1] / dist) if dist > 0.05 else None,
        'end_sigma_m': float(sigma[-1]),
        'walked_m': walked.tolist()[::max(1, len(walked) // 400)],
        'error_m': err.tolist()[::max(1, len(err) // 400)],
        'sigma_m': sigma.tolist()[::max(1, len(sigma) // 400)],
    }


def duty_factors(w: Walk) -> list[float]:
    """Fraction of the walking cycles each leg spent in stance (beta)."""
    walking = walking_mask(w)
    if not walking.any():
        return [float('nan')] * LEG_COUNT
    return [float(v) for v in (w.modes[walking] == STANCE).mean(axis=0)]


def summarize(w: Walk) -> dict:
    walking = walking_mask(w)
    t_speed, v = speed_series(w)
    margins = w.margin[walking] if walking.any() else w.margin
    s = {
        'duration_s': round(w.duration, 3),
        'topics': w.topics,
        'gaits': sorted(set(w.gait)),
        'cycles': int(w.cycle[-1] - w.cycle[0] + 1) if len(w.cycle) else 0,
        'walking_cycles': int(walking.sum()),
        'distance_m': path_length(w.odom_xy),
        'displacement_m': float(np.linalg.norm(w.odom_xy[-1] - w.odom_xy[0])) if len(w.odom_xy) else 0.0,
        'turned_rad': turned(w.odom_yaw),
        'mean_speed_m_s': None, 'max_speed_m_s': None,
        'duty_factor': duty_factors(w),
        'stability_margin_min_m': float(np.min(margins)) if len(margins) else None,
        'stability_margin_mean_m': float(np.mean(margins)) if len(margins) else None,
        'unstable_cycles': int((margins < 0).sum()) if len(margins) else 0,
        'falls': w.falls,
        'convergence': convergence(w),
        'odom_source': w.odom_source,
        'odometry_drift': odometry_drift(w),
    }
    if len(v):
        moving_t = w.gait_t[walking] if walking.any() else w.gait_t
        span = (moving_t[-1] - moving_t[0]) if len(moving_t) > 1 else w.duration
        s['mean_speed_m_s'] = s['distance_m'] / span if span > 0 else None
        s['max_speed_m_s'] = float(np.percentile(v, 95))       # 95th percentile: robust to jitter
    return s


# ---- figures --------------------------------------------------------------------------------------
def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """(start index, length) of the runs of True in ``flags``."""
    f = np.concatenate([[False], flags.astype(bool), [False]])
    d = np.flatnonzero(np.diff(f.astype(np.int8)))
    return [(int(a), int(b - a)) for a, b in zip(d[::2], d[1::2])]


def plot(w: Walk, summary: dict, outdir: Path) -> list[str]:
    plt = pyplot()
    outdir.mkdir(parents=True, exist_ok=True)
    written = []
    conv = summary['convergence']

    def save(fig, name):
        save_figure(fig, outdir / name, plt, dpi=110)
        written.append(name)

    if len(w.cycle):
        cycles = w.cycle
        fig, ax = plt.subplots(figsize=(10, 3.2))
        for leg in range(LEG_COUNT):
            stance = w.modes[:, leg] == STANCE
            bars = [(int(cycles[a]), int(cycles[min(a + n, len(cycles) - 1)] - cycles[a]) or 1)
                    for a, n in _runs(stance)]
            ax.broken_barh(bars, (leg + 0.6, 0.8), facecolors='black')
        ax.set_yticks(range(1, LEG_COUNT + 1), [f'leg {k}' for k in range(1, LEG_COUNT + 1)])
        ax.set_ylim(0.4, LEG_COUNT + 0.6)
        ax.invert_yaxis()
        ax.set_xlabel('algorithm cycle')
        title = 'Gait diagram (black: stance, white: swing)'
        if conv.get('onset_cycle') is not None:
            ax.axvline(conv['onset_cycle'], color='tab:red', lw=1.5)
            if conv.get('detected_cycle') is not None:
                ax.axvline(conv['detected_cycle'], color='tab:red', lw=1.0, ls='--')
            title += (f" -- {conv['pattern']} (fixed gait; red: first step" if conv.get('fixed_gait')
                      else f" -- converged to {conv['pattern']} (red: onset") + ', dashed: 4 repetitions)'
        ax.set_title(title)
        save(fig, 'gait_diagram.png')

        fig, axes = plt.subplots(LEG_COUNT, 1, figsize=(10, 7), sharex=True, sharey=True)
        finite = w.restrictedness[np.isfinite(w.restrictedness)]
        top = max(1.0, float(finite.max()) * 1.1 if finite.size else 1.0, (w.max_restrictedness or 0.0) * 1.1)
        axes[0].set_ylim(0.0, top)
        for leg, ax in enumerate(axes):
            ax.plot(cycles, w.restrictedness[:, leg], lw=0.9, color=f'C{leg}')
            swing = w.modes[:, leg] == SWING
            for a, n in _runs(swing):
                ax.axvspan(cycles[a], cycles[min(a + n, len(cycles) - 1)], color='0.88', lw=0)
            if w.max_restrictedness is not None:
                ax.axhline(w.max_restrictedness, color='tab:red', lw=0.8, ls='--')
            ax.set_ylabel(f'R{leg + 1}', rotation=0, labelpad=14)
        reported = bool(finite.size and np.any(finite != 0.0))
        axes[0].set_title('Restrictedness of each leg (Eq. 13; grey: swing)' +
                          ('' if reported else ' -- none reported by this gait'))
        axes[-1].set_xlabel('algorithm cycle')
        save(fig, 'restrictedness.png')

        fig, ax = plt.subplots(figsize=(10, 3))
        ax.plot(cycles, w.margin * 1000.0, lw=0.9)
        ax.axhline(0.0, color='tab:red', lw=0.8)
        ax.set_xlabel('algorithm cycle')
        ax.set_ylabel('margin (mm)')
        ax.set_title('Static stability margin (centre of mass to the support polygon edge)')
        save(fig, 'stability.png')

    drift = summary.get('odometry_drift')
    if len(w.odom_xy):
        fig, ax = plt.subplots(figsize=(6, 6))
        xy = w.odom_xy
        ax.plot(xy[:, 0], xy[:, 1], lw=1.2, label=w.odom_source or 'odom')
        if len(w.leg_xy):
            ax.plot(w.leg_xy[:, 0], w.leg_xy[:, 1], lw=1.0, ls='--', color='tab:orange',
                    label='leg odometry (odom)')
        ax.plot(*xy[0], 'go', label='start')
        ax.plot(*xy[-1], 'rs', label='end')
        step = max(1, len(xy) // 15)
        ax.quiver(xy[::step, 0], xy[::step, 1], np.cos(w.odom_yaw[::step]), np.sin(w.odom_yaw[::step]),
                  angles='xy', scale=25, width=0.004, color='0.4')
        ax.set_aspect('equal', adjustable='datalim')
        ax.set_xlabel('x (m)')
        ax.set_ylabel('y (m)')
        ax.set_title(f"Body path in odom ({w.odom_source or 'odom'}): {summary['distance_m']:.3f} m")
        ax.legend(loc='best')
        ax.grid(True, lw=0.3)
        save(fig, 'path.png')
    if drift:
        fig, ax = plt.subplots(figsize=(8, 3.4))
        walked, err, sig = (np.array(drift[k]) for k in ('walked_m', 'error_m', 'sigma_m'))
        ax.plot(walked, err * 1000.0, label='leg odometry position error')
        if len(sig) == len(walked) and sig.any():
            ax.plot(walked, sig * 1000.0, ls='--', color='0.5', label='its 1 sigma (odom covariance)')
        ax.set_xlabel('distance walked (m, ground truth)')
        ax.set_ylabel('error (mm)')
        per = drift['drift_per_m']
        ax.set_title('Leg odometry against the ground truth' +
                     (f': {per * 1000:.1f} mm per metre walked' if per is not None else ''))
        ax.legend(loc='best')
        ax.grid(True, lw=0.3)
        save(fig, 'odometry.png')

    t_speed, v = speed_series(w)
    t_rate, rate = yaw_rate_series(w)
    if len(v) or len(w.cycle):
        fig, (ax, ax2) = plt.subplots(2, 1, figsize=(10, 4.6), sharex=True)
        k = max(1, min(25, len(v) // 10))
        if len(v):
            ax.plot(t_speed, np.convolve(v, np.ones(k) / k, mode='same') * 1000.0, label='body speed (odom)')
        if len(rate):
            ax2.plot(t_rate, np.degrees(np.convolve(rate, np.ones(k) / k, mode='same')), label='yaw rate (odom)')
        if len(w.cycle):
            ax.plot(w.gait_t, np.hypot(w.cmd[:, 0], w.cmd[:, 1]) * 1000.0, lw=0.9, ls='--',
                    label='commanded |v| (gait_state)')
            ax2.plot(w.gait_t, np.degrees(w.cmd[:, 2]), lw=0.9, ls='--', label='commanded (gait_state)')
        ax.set_ylabel('speed (mm/s)')
        ax.set_title('Speed and turn rate')
        ax.legend(loc='best')
        ax2.set_ylabel('yaw rate (deg/s)')
        ax2.set_xlabel('time (s)')
        ax2.legend(loc='best')
        save(fig, 'speed.png')
    return written


def _fmt(value, unit='', digits=3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return 'n/a'
    return f'{value:.{digits}f}{unit}'


FIXED_GAITS = ('tripod', 'ripple', 'wave')


def convergence_text(conv: dict) -> str:
    if conv.get('fixed_gait') and conv.get('pattern'):
        text = f"{conv['pattern']}: a fixed gait, periodic from its first step (cycle {conv.get('start_cycle')})"
        if conv.get('detected_cycle') is not None:
            return text + f"; the legs' pattern repeated 4 times by cycle {conv['detected_cycle']}"
        return text + '; fewer than 4 repetitions walked'
    if conv.get('cycles_to_converge') is None:
        return 'did not converge to a periodic gait'
    return (f"{conv['pattern']} after {conv['cycles_to_converge']} cycles (pattern from cycle "
            f"{conv['onset_cycle']}, repeated 4 times by cycle {conv['detected_cycle']})")


def markdown(summary: dict, figures: list[str], bag: str) -> str:
    conv = summary['convergence']
    lines = [
        '# TigerBug walk report', '',
        f'Bag: `{bag}` -- {summary["duration_s"]:.1f} s, gait(s): {", ".join(summary["gaits"]) or "n/a"}.', '',
        '| figure | value |', '|---|---|',
        f'| algorithm cycles (walking) | {summary["cycles"]} ({summary["walking_cycles"]}) |',
        f'| distance walked (odom path{", " + summary["odom_source"] if summary.get("odom_source") else ""}) '
        f'| {_fmt(summary["distance_m"], " m")} |',
        f'| net displacement | {_fmt(summary["displacement_m"], " m")} |',
        f'| turned | {_fmt(math.degrees(summary["turned_rad"]), " deg", 1)} |',
        f'| mean / 95% speed | {_fmt(summary["mean_speed_m_s"] and summary["mean_speed_m_s"] * 1000, " mm/s", 1)}'
        f' / {_fmt(summary["max_speed_m_s"] and summary["max_speed_m_s"] * 1000, " mm/s", 1)} |',
        f'| convergence (5.4.1) | {convergence_text(conv)} |',
    ]
    drift = summary.get('odometry_drift')
    if drift:
        per = drift['drift_per_m']
        lines.append(f'| leg odometry vs ground truth | {_fmt(drift["end_error_m"] * 1000, " mm", 1)} after '
                     f'{_fmt(drift["distance_m"], " m")} ({_fmt(per and per * 1000, " mm/m", 1)}; '
                     f'1 sigma {_fmt(drift["end_sigma_m"] * 1000, " mm", 1)}), heading '
                     f'{_fmt(math.degrees(drift["heading_error_rad"]), " deg", 2)} |')
    if conv.get('controller_pattern'):
        lines.append(f'| controller reported | {conv["controller_pattern"]} at cycle {conv["controller_converged_cycle"]} |')
    lines += [
        f'| duty factor legs 1-6 | {" ".join(_fmt(b, "", 2) for b in summary["duty_factor"])} |',
        f'| stability margin min / mean | {_fmt(summary["stability_margin_min_m"] and summary["stability_margin_min_m"] * 1000, " mm", 1)}'
        f' / {_fmt(summary["stability_margin_mean_m"] and summary["stability_margin_mean_m"] * 1000, " mm", 1)} |',
        f'| statically unstable cycles | {summary["unstable_cycles"]} |',
        f'| falls | {"n/a" if summary["falls"] is None else summary["falls"]} |',
        '', '## Figures', '',
    ]
    if summary.get('filmstrip_skipped'):
        lines += [f'No filmstrip of the robot: {summary["filmstrip_skipped"]}.', '']
    for name in figures:
        lines += [f'![{name[:-4]}]({name})', '']
    lines += ['## Topics', '', '| topic | messages |', '|---|---|']
    lines += [f'| `{t}` | {n} |' for t, n in sorted(summary['topics'].items())]
    return '\n'.join(lines) + '\n'


def report(bag: str | Path, output: str | Path | None = None, render_video: bool = True) -> tuple[Path, dict]:
    """Write the figures and the summary of ``bag`` to ``output``; returns (dir, summary).
    ``render_video``: also the filmstrip and GIF of the robot model (tigerbug.cli.filmstrip)."""
    bag = Path(bag)
    outdir = Path(output) if output else bag.with_name(bag.name + '-report')
    w = load(bag)
    summary = summarize(w)
    figures = plot(w, summary, outdir)
    if render_video:
        from .filmstrip import render
        frames, why = render(bag, outdir)
        figures += frames
        summary['filmstrip'] = frames[0] if frames else None
        summary['filmstrip_skipped'] = why
    summary['figures'] = figures
    (outdir / 'report.md').write_text(markdown(summary, figures, str(bag)))
    (outdir / 'summary.json').write_text(json.dumps(summary, indent=2, default=float) + '\n')
    return outdir, summary


def main(bag: str, output: str | None = None) -> int:
    try:
        outdir, summary = report(bag, output)
    except FileNotFoundError as exc:
        print(f'tigerbug report: {exc}', file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - a bag rosbags cannot read
        print(f'tigerbug report: cannot read {bag}: {type(exc).__name__}: {exc}', file=sys.stderr)
        return 1
    print(f'{outdir}/report.md: {len(summary["figures"])} figures; distance {summary["distance_m"]:.3f} m, '
          f'convergence: {convergence_text(summary["convergence"])}, falls: '
          f'{"n/a" if summary["falls"] is None else summary["falls"]}')
    if summary.get('filmstrip_skipped'):
        print(f'tigerbug report: no filmstrip of the robot: {summary["filmstrip_skipped"]}', file=sys.stderr)
    return 0


__all__ = ['Walk', 'load', 'summarize', 'plot', 'markdown', 'report', 'main']
