"""Every `tigerbug` sub-command's --help has a description and examples (as a new user reads it)."""
import contextlib
import io

import pytest

from tigerbug.cli.main import _parser


def sub_commands():
    sub = next(a for a in _parser()._actions if a.dest == 'command')
    return sub.choices


@pytest.mark.parametrize('name', sorted(sub_commands()))
def test_help_has_a_description_and_examples(name):
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
        _parser().parse_args([name, '--help'])
    text = out.getvalue()
    parser = sub_commands()[name]
    assert parser.description and parser.description[:30] in text, text
    assert '\nexamples:\n  tigerbug ' in text, text
