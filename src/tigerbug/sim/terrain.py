"""Terrain descriptions for the virtual TigerBug: a named preset with its size parameters, or a
YAML file naming one.

    terrain = load_terrain('rubble', rms=0.01, feature=0.05, seed=3)
    terrain = load_terrain('course.yaml')             # kind: steps / height: 0.02 / ...
    terrain.elevation(x, y)                           # ground height (m) in the terrain frame

Frames: the terrain frame is the world frame (``odom``: gravity-aligned, z up, origin on the ground
under the robot's start position) tilted by ``roll`` about x and then ``pitch`` about y
(R = Ry(pitch) Rx(roll), as ``Ground``), so any terrain can also lie on a slope. The features lie
across the path ahead, along +x (base_link's forward at the start, REP-103), at ``start`` metres
from the start position, and span the terrain's whole breadth in y.

Kinds (``KINDS``) and the parameters each uses (all SI units; defaults in ``Terrain``):

  flat     the plane z = 0
  slope    the plane tilted by ``roll`` / ``pitch`` (rad); any kind takes them, ``slope`` is
           ``flat`` tilted
  steps    ``count`` steps up of ``height`` each, then ``count`` down, each tread ``run`` long,
           the first riser at ``start``
  rubble   a seeded Gaussian random surface: RMS height ``rms``, correlation length (feature
           size) ``feature``; ``seed`` (None: the body's seed); flat within ``clear`` of the start,
           blending in over ``feature``
  gap      a hole ``width`` wide and ``depth`` deep across the path at ``start``
  ramp     up at ``angle`` from ``start`` to a plateau ``height`` high and ``run`` long, then
           down at the same angle

Extent: x in [``x_min``, ``x_max``], y in [-``breadth``/2, ``breadth``/2]; outside it the ground is
the plane z = 0 for flat and slope, and there is no ground but a catch floor ``FLOOR_DEPTH`` below
for the others (a robot that walks off the edge falls).

YAML file (every key optional except ``kind``; unknown keys are refused):

    kind: rubble
    rms: 0.01
    feature: 0.05
    seed: 3

Which body supports which kind: the MuJoCo body all of them; the kinematic body (``VirtualBody``)
only ``flat`` and ``slope`` (a plane), and ``make_body`` refuses the others with ``TerrainError``.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..body import rotation_rpy

#: Terrain kinds, in the order the docs list them.
KINDS = ('flat', 'slope', 'steps', 'rubble', 'gap', 'ramp')
#: Kinds that are a single plane (what the kinematic body can stand on).
PLANAR_KINDS = ('flat', 'slope')
#: m: where the catch floor lies below z = 0 outside the extent of a non-planar terrain.
FLOOR_DEPTH = 0.5


class TerrainError(ValueError):
    """A terrain description that cannot be built: names the parameter (or key) and the problem."""


@dataclass(frozen=True)
class Terrain:
    """One terrain: ``kind`` and its size parameters (see the module docstring)."""
    kind: str = 'flat'
    roll: float = 0.0               # rad, tilt about the world x axis (any kind)
    pitch: float = 0.0              # rad, tilt about the world y axis (any kind)
    start: float = 0.5              # m along +x where the feature begins (steps, gap, ramp)
    height: float = 0.02            # m: steps: rise of each step; ramp: plateau height
    run: float = 0.3                # m: steps: tread length; ramp: plateau length
    count: int = 1                  # steps: number of steps up (then as many down)
    width: float = 0.06             # m: gap width along x
    depth: float = 0.3              # m: gap depth
    angle: float = math.radians(10.0)   # rad: ramp inclination
    rms: float = 0.01               # m: rubble RMS height
    feature: float = 0.05           # m: rubble feature size (Gaussian correlation length)
    seed: int | None = None         # rubble: random seed (None: the body's seed)
    clear: float = 0.25             # m: rubble: flat radius around the start position
    x_min: float = -1.0             # m: extent along x
    x_max: float = 4.0
    breadth: float = 2.0            # m: extent along y (centred)
    resolution: float = 0.02        # m: grid spacing of the height field (rubble, ramp); finer costs speed

    def __post_init__(self):
        _validate(self)

    # ---- what it is ----
    @property
    def planar(self) -> bool:
        """The terrain is one plane (flat or tilted): the kinematic body can stand on it."""
        return self.kind in PLANAR_KINDS

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) terrain frame -> world (odom): R = Ry(pitch) Rx(roll)."""
        return rotation_rpy(self.roll, self.pitch, 0.0)

    def to_terrain(self, points) -> np.ndarray:
        """World points (..., 3) in the terrain frame (x along the path, y across, z up off it)."""
        return np.asarray(points, dtype=float) @ self.rotation

    def with_seed(self, seed: int) -> Terrain:
        """This terrain with ``seed`` filled in where it has none (rubble)."""
        return self if self.seed is not None else replace(self, seed=int(seed))

    def describe(self) -> str:
        """One line for logs: the kind and the parameters that kind uses."""
        used = ('roll', 'pitch') + _USES[self.kind]
        return self.kind + ' ' + ' '.join(f'{k}={getattr(self, k)!r}' for k in used)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    # ---- the surface ----
    def elevation(self, x, y) -> np.ndarray:
        """Ground height (m) at terrain-frame coordinates x, y (arrays broadcast); -FLOOR_DEPTH
        outside the extent of a non-planar terrain."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        z = np.zeros(np.broadcast(x, y).shape)
        k = self.kind
        if k in PLANAR_KINDS:
            return z
        if k == 'steps':
            i = np.floor((x - self.start) / self.run)
            n = self.count
            level = np.where(i < n, i + 1, 2 * n - 1 - i)
            z = np.where((i >= 0) & (i < 2 * n), level * self.height, 0.0) + z
        elif k == 'gap':
            z = np.where((x >= self.start) & (x < self.start + self.width), -self.depth, 0.0) + z
        elif k == 'ramp':
            t = math.tan(self.angle)
            up = (x - self.start) * t
            top_end = self.start + self.height / t + self.run
            down = self.height - (x - top_end) * t
            z = np.clip(np.minimum(up, down), 0.0, self.height) + z
        elif k == 'rubble':
            z = self._rubble_at(x, y) + z
        inside = (x >= self.x_min) & (x <= self.x_max) & (np.abs(y) <= self.breadth / 2)
        return np.where(inside, z, -FLOOR_DEPTH)

    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        """The height-field grid's x (ncol,) and y (nrow,) coordinates."""
        nx = int(round((self.x_max - self.x_min) / self.resolution)) + 1
        ny = int(round(self.breadth / self.resolution)) + 1
        return (np.linspace(self.x_min, self.x_max, nx),
                np.linspace(-self.breadth / 2, self.breadth / 2, ny))

    def heightmap(self) -> np.ndarray:
        """Heights (nrow = len(y), ncol = len(x)) on ``grid()``, row 0 at the lowest y."""
        if self.kind == 'rubble':
            return self._rubble_map().copy()
        xs, ys = self.grid()
        return self.elevation(xs[None, :], ys[:, None])

    def _rubble_at(self, x, y) -> np.ndarray:
        xs, ys = self.grid()
        hm = self._rubble_map()
        # bilinear interpolation of the seeded map (the same numbers the height field gets)
        fx = np.clip((x - xs[0]) / self.resolution, 0, len(xs) - 1.000001)
        fy = np.clip((y - ys[0]) / self.resolution, 0, len(ys) - 1.000001)
        ix, iy = np.floor(fx).astype(int), np.floor(fy).astype(int)
        ax, ay = fx - ix, fy - iy
        return ((1 - ay) * ((1 - ax) * hm[iy, ix] + ax * hm[iy, ix + 1])
                + ay * ((1 - ax) * hm[iy + 1, ix] + ax * hm[iy + 1, ix + 1]))

    def _rubble_map(self) -> np.ndarray:
        cached = _RUBBLE_CACHE.get(self)
        if cached is not None:
            return cached
        if self.seed is None:
            raise TerrainError('rubble: seed is not set (give terrain seed, or a body seed)')
        xs, ys = self.grid()
        rng = np.random.default_rng(self.seed)
        noise = rng.standard_normal((len(ys), len(xs)))
        # Gaussian filter of white noise (correlation length = feature), via the FFT (periodic
        # boundaries; the map is larger than the walk)
        sigma = self.feature / self.resolution
        ky = np.fft.fftfreq(len(ys))[:, None]
        kx = np.fft.rfftfreq(len(xs))[None, :]
        kernel = np.exp(-2.0 * (math.pi * sigma) ** 2 * (kx * kx + ky * ky))
        field = np.fft.irfft2(np.fft.rfft2(noise) * kernel, s=noise.shape)
        std = field.std()
        field = field * (self.rms / std) if std > 0 else field
        # flat start area, blending in over one feature size
        r = np.hypot(xs[None, :], ys[:, None])
        blend = np.clip((r - self.clear) / max(self.feature, 1e-9), 0.0, 1.0)
        field = field * blend
        field.setflags(write=False)
        if len(_RUBBLE_CACHE) > 32:
            _RUBBLE_CACHE.clear()
        _RUBBLE_CACHE[self] = field
        return field


_RUBBLE_CACHE: dict[Terrain, np.ndarray] = {}

_USES: dict[str, tuple[str, ...]] = {
    'flat': (), 'slope': (),
    'steps': ('start', 'height', 'run', 'count'),
    'rubble': ('rms', 'feature', 'seed', 'clear'),
    'gap': ('start', 'width', 'depth'),
    'ramp': ('start', 'angle', 'height', 'run'),
}

#: Per-kind defaults that differ from ``Terrain``'s (a named preset = kind + these).
PRESET_DEFAULTS: dict[str, dict[str, Any]] = {
    'flat': {}, 'slope': {'pitch': math.radians(10.0)}, 'steps': {}, 'rubble': {},
    'gap': {}, 'ramp': {},
}

_FIELDS = {f.name: f for f in fields(Terrain)}
_LIMITS: dict[str, tuple[float, float]] = {
    'roll': (-0.6, 0.6), 'pitch': (-0.6, 0.6), 'start': (-10.0, 100.0), 'height': (0.0, 0.3),
    'run': (0.01, 100.0), 'count': (1, 100), 'width': (0.0, 10.0), 'depth': (0.0, FLOOR_DEPTH),
    'angle': (0.001, 0.8), 'rms': (0.0, 0.1), 'feature': (0.005, 1.0), 'clear': (0.0, 10.0),
    'x_min': (-100.0, 0.0), 'x_max': (0.1, 100.0), 'breadth': (0.2, 100.0),
    'resolution': (0.002, 0.2), 'seed': (0, 2 ** 63 - 1),
}


def _validate(t: Terrain) -> None:
    if t.kind not in KINDS:
        raise TerrainError(f'kind: {t.kind!r} is not a terrain kind (one of {", ".join(KINDS)})')
    for name, (lo, hi) in _LIMITS.items():
        v = getattr(t, name)
        if v is None and name == 'seed':
            continue
        if name in ('count', 'seed'):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise TerrainError(f'{name}: must be an integer, got {v!r}')
        elif isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise TerrainError(f'{name}: must be a number, got {v!r}')
        if not math.isfinite(v) or not lo <= v <= hi:
            raise TerrainError(f'{name}: {v!r} is outside [{lo}, {hi}]')
    cells = ((t.x_max - t.x_min) / t.resolution + 1) * (t.breadth / t.resolution + 1)
    if t.kind in ('rubble', 'ramp') and cells > 4e6:
        raise TerrainError(f'resolution: {t.resolution} m gives a {cells:.0f}-cell height field '
                           f'(at most 4e6): coarsen it or shrink x_min/x_max/breadth')


def terrain_preset(kind: str, **params) -> Terrain:
    """The named preset ``kind`` with ``params`` overriding its defaults."""
    if kind not in KINDS:
        raise TerrainError(f'terrain: {kind!r} is neither a preset ({", ".join(KINDS)}) nor a '
                           f'YAML file')
    values = dict(PRESET_DEFAULTS[kind])
    for name, v in params.items():
        if name not in _FIELDS or name == 'kind':
            raise TerrainError(f'{name}: not a terrain parameter (known: '
                               f'{", ".join(n for n in _FIELDS if n != "kind")})')
        if isinstance(v, int) and not isinstance(v, bool) and _FIELDS[name].type in ('float',):
            v = float(v)
        values[name] = v
    return Terrain(kind=kind, **values)


def load_terrain(spec: str | Path | Terrain | dict, **params) -> Terrain:
    """A terrain from a preset name, a YAML file path, a dict (as the YAML holds) or a Terrain;
    ``params`` override what the spec gives. Raises TerrainError naming the problem."""
    if isinstance(spec, Terrain):
        return replace(spec, **params) if params else spec
    if isinstance(spec, dict):
        data = dict(spec)
        source = '<dict>'
    else:
        text = str(spec).strip()
        if text in KINDS:
            return terrain_preset(text, **params)
        path = Path(text).expanduser()
        if not (text.endswith(('.yaml', '.yml')) or path.is_file()):
            raise TerrainError(f'terrain: {text!r} is neither a preset ({", ".join(KINDS)}) nor a '
                               f'YAML file')
        try:
            raw = path.read_text(encoding='utf-8')
        except OSError as exc:
            raise TerrainError(f'terrain: cannot read {text}: {exc.strerror or exc}') from None
        import yaml
        try:
            data = yaml.safe_load(raw)
        except yaml.YAMLError as exc:
            raise TerrainError(f'terrain: {text}: not valid YAML: {exc}') from None
        if not isinstance(data, dict):
            raise TerrainError(f'terrain: {text}: expected a mapping with at least `kind`')
        source = text
    kind = data.pop('kind', None)
    if kind is None:
        raise TerrainError(f'terrain: {source}: `kind` is missing (one of {", ".join(KINDS)})')
    if kind not in KINDS:
        raise TerrainError(f'terrain {source}: kind: {kind!r} is not a terrain kind (one of '
                           f'{", ".join(KINDS)})')
    try:
        return terrain_preset(str(kind), **{**{str(k): v for k, v in data.items()}, **params})
    except TerrainError as exc:
        raise TerrainError(f'terrain {source}: {exc}') from None
    except TypeError as exc:
        raise TerrainError(f'terrain {source}: {exc}') from None
