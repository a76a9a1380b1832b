#!/usr/bin/env python3
"""Write the parts of docs/*.md that the code already states: parameters, messages, the command.

    ./bootstrap.sh run python docs/generate.py           # rewrite the generated parts in place
    ./bootstrap.sh run python docs/generate.py --check   # exit 1 if a doc is out of date

A generated part sits between ``<!-- generated: KIND ARG -->`` and ``<!-- end generated -->``;
everything outside the markers is written by hand. Kinds:

    params NODE     the parameters NODE declares (name, type, default, range, run-time change, meaning)
    definition FILE a message or service definition of this repository (e.g. tigerbug_msgs/msg/GaitState.msg)
    command NAME    the options of `tigerbug NAME`
    commands        the sub-commands of `tigerbug`
    record-topics   the topics `tigerbug record` records by default

A new node: add it to NODES. src/test/test_core_docs.py runs ``--check`` in the test suite.
"""
from __future__ import annotations

import argparse
import importlib
import re
import sys
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / 'docs'

#: node -> (module, the Param objects it declares, from that module)
NODES: dict[str, tuple[str, Callable]] = {
    'gait_controller': ('tigerbug_control.gait_controller',
                        lambda m: [m.PRESET_PARAM, *m.PARAMS, *m.rule_params(m.FreeRules())]),
    'posture_controller': ('tigerbug_control.posture_controller', lambda m: m.PARAMS),
    'robot_side': ('tigerbug_control.robot_side', lambda m: []),       # its nodes' parameters only
    'ssc32_driver': ('tigerbug_driver.ssc32_driver', lambda m: m.PARAMS),
    'virtual_tigerbug': ('tigerbug_driver.virtual_tigerbug', lambda m: m.PARAMS),
    'state_publisher': ('tigerbug_driver.state_publisher', lambda m: m.PARAMS),
    'teleop_keyboard': ('tigerbug_teleop.teleop_keyboard', lambda m: m.PARAMS),
    'teleop_joy': ('tigerbug_teleop.teleop_joy', lambda m: m.PARAMS),
}

BLOCK = re.compile(r'(<!-- generated: (?P<spec>[^>]*?) -->\n)(?P<body>.*?)(<!-- end generated -->)', re.S)


def _cell(text) -> str:
    return str(text).replace('|', '\\|').replace('\n', ' ')


def _value(v) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, str):
        return f'`{v}`' if v else '`""`'
    if isinstance(v, float):
        return f'{v:g}'
    return f'{v}'


_TYPES = {bool: 'bool', int: 'integer', float: 'double', str: 'string', list: 'array', tuple: 'array'}


def params_table(node: str) -> str:
    module, get = NODES[node]
    params = get(importlib.import_module(module))
    rows = ['| parameter | type | default | range | at run time | meaning |',
            '|---|---|---|---|---|---|']
    for p in params:
        if p.choices is not None:
            rng = ' \\| '.join(f'`{c}`' for c in p.choices)
        elif p.min is not None or p.max is not None:
            lo = '' if p.min is None else _value(p.min)
            hi = '' if p.max is None else _value(p.max)
            rng = f'{lo} .. {hi}'
        else:
            rng = ''
        rows.append(f'| `{p.name}` | {_TYPES.get(type(p.default), type(p.default).__name__)} | '
                    f'{_cell(_value(p.default))} | {rng} | {"no (start-up)" if p.read_only else "yes"} | '
                    f'{_cell(p.description)} |')
    return '\n'.join(rows) + '\n'


def definition(path: str) -> str:
    text = (ROOT / path).read_text(encoding='utf-8').rstrip('\n')
    return f'```\n{text}\n```\n'


def _subcommands() -> argparse._SubParsersAction:
    from tigerbug.cli.main import _parser
    return next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction))


def commands_table() -> str:
    rows = ['| command | what it does |', '|---|---|']
    for a in _subcommands()._choices_actions:
        rows.append(f'| `tigerbug {a.dest}` | {_cell(a.help)} |')
    return '\n'.join(rows) + '\n'


def command_table(name: str) -> str:
    sub = _subcommands().choices[name]
    fmt = argparse.HelpFormatter(sub.prog, width=100)        # not the terminal's width
    fmt.add_usage(sub.usage, sub._actions, sub._mutually_exclusive_groups, prefix='')
    rows = ['```', fmt.format_help().strip('\n'), '```', '']
    if sub.description:
        rows += [sub.description, '']
    rows += ['| argument | meaning |', '|---|---|']
    for a in sub._actions:
        if isinstance(a, argparse._HelpAction):
            continue
        if a.option_strings:
            arg = ', '.join(a.option_strings)
            if a.nargs != 0:
                arg += ' ' + (a.metavar or (('{' + ','.join(a.choices) + '}') if a.choices else a.dest.upper()))
        else:
            arg = a.metavar or a.dest
        meaning = a.help or ''
        if a.choices and not a.option_strings:
            meaning += f' one of: {", ".join(map(str, a.choices))}'
        if a.default not in (None, False, [], argparse.SUPPRESS) and 'default' not in meaning:
            meaning += f' (default {a.default})'
        rows.append(f'| `{_cell(arg)}` | {_cell(meaning.strip())} |')
    return '\n'.join(rows) + '\n'


def record_topics() -> str:
    from tigerbug.cli.record import DEFAULT_TOPICS
    rows = ['| topic | type |', '|---|---|']
    rows += [f'| `{t}` | `{ty}` |' for t, ty in DEFAULT_TOPICS.items()]
    return '\n'.join(rows) + '\n'


def render(spec: str) -> str:
    kind, _, arg = spec.strip().partition(' ')
    if kind == 'params':
        return params_table(arg)
    if kind == 'definition':
        return definition(arg)
    if kind == 'commands':
        return commands_table()
    if kind == 'command':
        return command_table(arg)
    if kind == 'record-topics':
        return record_topics()
    raise ValueError(f'unknown generated block {spec!r}')


def regenerate(text: str) -> str:
    return BLOCK.sub(lambda m: m.group(1) + render(m.group('spec')) + m.group(4), text)


def stale() -> list[Path]:
    """The docs whose generated parts differ from what the code says now."""
    return [doc for doc in sorted(DOCS.glob('*.md'))
            if regenerate(doc.read_text(encoding='utf-8')) != doc.read_text(encoding='utf-8')]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--check', action='store_true', help='only report docs that are out of date')
    args = ap.parse_args(argv)
    out_of_date = stale()
    if args.check:
        for doc in out_of_date:
            print(f'{doc.relative_to(ROOT)} is out of date: run python docs/generate.py', file=sys.stderr)
        return 1 if out_of_date else 0
    for doc in out_of_date:
        doc.write_text(regenerate(doc.read_text(encoding='utf-8')), encoding='utf-8')
        print(f'rewrote {doc.relative_to(ROOT)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
