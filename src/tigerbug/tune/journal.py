"""A study's saved state: ``study.json`` (its configuration) and ``evaluations.jsonl`` (one line
per finished walk, appended and fsync'ed as each walk finishes, so a Ctrl-C, a crash or a power
cut loses at most the walks that were running).

A line that was being written when the process died (no newline at the end of the file) is
dropped when the journal is opened again; every complete line is kept.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterator


def write_json_atomic(path: Path, data: Any) -> None:
    """Write ``data`` as JSON to ``path`` through a temporary file and a rename (never half a file)."""
    tmp = path.with_name(path.name + '.tmp')
    with open(tmp, 'w') as f:
        json.dump(data, f, indent=2, sort_keys=False)
        f.write('\n')
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class Journal:
    """Append-only JSON-lines file of finished walks."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.records: list[dict] = []
        self.dropped = 0
        if self.path.exists():
            self._load()
        self._file = open(self.path, 'a', buffering=1)

    def _load(self) -> None:
        raw = self.path.read_bytes()
        end = raw.rfind(b'\n') + 1
        if end < len(raw):                       # a torn last line: drop it
            self.dropped += 1
            with open(self.path, 'r+b') as f:
                f.truncate(end)
        for n, line in enumerate(raw[:end].splitlines(), 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as exc:
                raise ValueError(f'{self.path}:{n}: not a journal line ({exc})') from None
            if not isinstance(rec, dict):
                raise ValueError(f'{self.path}:{n}: not a journal line (not an object)')
            self.records.append(rec)

    def append(self, record: dict) -> None:
        self._file.write(json.dumps(record, separators=(',', ':')) + '\n')
        self._file.flush()
        os.fsync(self._file.fileno())
        self.records.append(record)

    def __iter__(self) -> Iterator[dict]:
        return iter(self.records)

    def __len__(self) -> int:
        return len(self.records)

    def close(self) -> None:
        self._file.close()


__all__ = ['Journal', 'write_json_atomic']
