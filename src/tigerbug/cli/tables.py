"""What the report writers share (`tigerbug experiment`, `tigerbug course`, `tigerbug report`,
`tigerbug tune`): markdown tables, number cells, saved figures, the load average they state and
the output directory they refuse when it is a file.

    md += md_table(['terrain', 'falls'], [['flat', 0], ['rubble', 2]])
    plt = pyplot()                       # matplotlib without a display
    files.append(save_figure(fig, out / 'table3.png', plt))
"""
from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Iterable, Sequence


def load_average() -> str:
    """The machine's load average (1, 5, 15 min), as a report states it."""
    try:
        return '{:.2f} {:.2f} {:.2f}'.format(*os.getloadavg())
    except OSError:
        return 'unknown'


def cell(x: Any, fmt: str = '.1f') -> str:
    """A number as a table cell: '-' for none, 'inf', 'n/a' for NaN, else ``format(x, fmt)``."""
    if x is None:
        return '-'
    if isinstance(x, float) and math.isinf(x):
        return 'inf'
    if isinstance(x, float) and math.isnan(x):
        return 'n/a'
    return format(x, fmt) if isinstance(x, (int, float)) and not isinstance(x, bool) else str(x)


def md_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> list[str]:
    """A markdown table's lines: the header, its rule and one line per row (cells as ``str``)."""
    def line(cells: Sequence[Any]) -> str:
        return '| ' + ' | '.join(str(c) for c in cells) + ' |'
    return [line(header), '|' + '---|' * len(header), *(line(r) for r in rows)]


def pyplot():
    """matplotlib.pyplot on the Agg backend (reports are written on machines without a display)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path: Path, plt, dpi: int = 100) -> Path:
    """Lay out, save and close a figure; returns ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def output_directory(output: str | None, program: str) -> Path | None:
    """The report directory: ``output``, or ``<program>-<date>-<time>`` here; None (said on stderr,
    as ``tigerbug <program>: ...``) when it exists and is not a directory."""
    out = Path(output) if output else Path(f'tigerbug-{program}-{time.strftime("%Y%m%d-%H%M%S")}')
    if out.exists() and not out.is_dir():
        print(f'tigerbug {program}: {out} exists and is not a directory', file=sys.stderr)
        return None
    return out
