"""The repository's own docs define its public names, and nothing points outside the repository.

- the generated parts of docs/*.md (parameters, messages, the `tigerbug` command) match the code
  (docs/generate.py --check);
- every executable has its section in docs/interface.md, which names every topic, service and
  client the node's module creates with a literal name;
- no file refers to a path outside the repository (the team's shared folder);
- every relative link of the Markdown files leads to a file, and to a heading when it names one.
"""
from __future__ import annotations

import ast
import importlib.util
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
INTERFACE = ROOT / 'docs' / 'interface.md'
PACKAGES = ('tigerbug_control', 'tigerbug_driver', 'tigerbug_teleop')
#: Markdown files the project's tools write (``tigerbug report``), named in the docs but not kept
WRITTEN = {'report.md'}
#: the top-level directories of a Linux system (FHS); a path under any other one that exists on this
#: machine is a place outside the repository that a user of it does not have
SYSTEM_DIRS = {'bin', 'boot', 'dev', 'etc', 'home', 'lib', 'lib64', 'media', 'mnt', 'opt', 'proc', 'root',
               'run', 'sbin', 'srv', 'sys', 'tmp', 'usr', 'var'}


def load_generator():
    spec = importlib.util.spec_from_file_location('docs_generate', ROOT / 'docs' / 'generate.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def executables() -> dict[str, tuple[str, Path]]:
    """executable -> (package, source file of its module), from the packages' console_scripts."""
    found = {}
    for pkg in PACKAGES:
        text = (ROOT / pkg / 'setup.py').read_text()
        for exe, module in re.findall(r"'(\w+) *= *([\w.]+):\w+'", text):
            found[exe] = (pkg, ROOT / pkg / Path(*module.split('.')).with_suffix('.py'))
    return found


def section(text: str, heading: str) -> str:
    """The text of a '## heading' section, up to the next '## '."""
    start = text.index(f'\n## {heading}\n')
    end = text.find('\n## ', start + 1)
    return text[start:end if end > 0 else len(text)]


def literal_names(path: Path) -> set[str]:
    """Topic/service names given as string literals to create_publisher/subscription/service/client."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in (
                'create_publisher', 'create_subscription', 'create_service', 'create_client'):
            args = node.args[1:2] or [k.value for k in node.keywords if k.arg in ('topic', 'srv_name')]
            for a in args:
                if isinstance(a, ast.Constant) and isinstance(a.value, str):
                    names.add(a.value)
    return names


def test_generated_parts_of_the_docs_match_the_code():
    stale = load_generator().stale()
    assert not stale, (f'{", ".join(str(p.relative_to(ROOT)) for p in stale)} out of date: '
                       'run ./bootstrap.sh run python docs/generate.py')


def test_every_executable_and_its_topics_are_documented():
    text = INTERFACE.read_text()
    generator = load_generator()
    exes = executables()
    assert len(exes) >= 5, exes
    for exe, (pkg, source) in exes.items():
        assert f'\n## {exe} ({pkg})\n' in text, f'docs/interface.md has no section "## {exe} ({pkg})"'
        assert exe in generator.NODES, f'docs/generate.py NODES has no entry for {exe}'
        assert f'generated: params {exe} -->' in section(text, f'{exe} ({pkg})'), exe
        body = section(text, f'{exe} ({pkg})')
        for name in literal_names(source):
            shown = exe + '/' + name[2:] if name.startswith('~/') else name
            assert f'`{shown}`' in body, f'{exe} uses `{shown}` ({source.name}); its section does not name it'


def test_every_subcommand_of_tigerbug_is_documented():
    text = INTERFACE.read_text()
    for name in load_generator()._subcommands().choices:
        assert f'\n### tigerbug {name}\n' in text and f'<!-- generated: command {name} -->' in text, \
            f'docs/interface.md: add a section "### tigerbug {name}" with <!-- generated: command {name} -->'


def tracked_files() -> list[Path]:
    try:
        out = subprocess.run(['git', 'ls-files', '-z'], cwd=ROOT, capture_output=True, check=True)
        return [ROOT / p for p in out.stdout.decode().split('\0') if p]
    except (OSError, subprocess.CalledProcessError):
        skip = {'build', 'install', 'log', '.venv', '.git'}
        return [p for p in ROOT.rglob('*') if p.is_file() and not skip & set(p.relative_to(ROOT).parts)]


def outside_tops() -> set[str]:
    """The top-level directories of this machine that are neither a system one nor the one the
    repository is in (where a team keeps what a user of the repository does not have)."""
    return {p.name for p in Path('/').iterdir()
            if p.is_dir() and p.name not in SYSTEM_DIRS and not ROOT.is_relative_to(p)}


def outside_references(path: Path, text: str, markdown: set[str], tops: set[str]) -> list[str]:
    """What ``text`` (the file ``path``) names outside the repository: a ``../`` path that leads out
    of it, a Markdown file the repository does not hold (``markdown``: the names it holds), an
    absolute path under one of ``tops`` (``outside_tops``) or, under the repository's own top-level
    directory, to a place here outside the repository."""
    found = []
    for rel in re.findall(r'(?<![\w.])((?:\.\./)+[\w./-]*)', text):
        if not (path.parent / rel).resolve().is_relative_to(ROOT):
            found.append(rel)
    found += [md for md in re.findall(r'[\w.-]+\.md\b', text) if md not in markdown | WRITTEN]
    for absolute in re.findall(r'(?<![\w.~-])(/[\w.-]+/[\w./-]*)', text):
        parts = absolute.strip('/').split('/')
        if parts[0] in SYSTEM_DIRS:
            continue
        if parts[0] in tops:
            found.append(f'/{parts[0]}/')
            continue
        for k in range(len(parts), 1, -1):     # the longest part of it that exists here
            q = Path('/', *parts[:k])
            if q.exists():
                if not q.resolve().is_relative_to(ROOT):
                    found.append(str(q))
                break
    return found


def test_nothing_refers_to_a_path_outside_the_repository():
    files = [p for p in tracked_files() if p.is_file() and p.suffix not in ('.png', '.mcap', '.db3', '.stl')]
    markdown = {p.name for p in files if p.suffix == '.md'}
    tops = outside_tops()
    hits = []
    for path in files:
        if path == Path(__file__).resolve():
            continue                        # its examples (below) name such places on purpose
        try:
            text = path.read_text(encoding='utf-8')
        except UnicodeDecodeError:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            for ref in outside_references(path, line, markdown, tops):
                hits.append(f'{path.relative_to(ROOT)}:{n}: {ref} in {line.strip()}')
    assert not hits, '\n'.join(hits)


def test_the_outside_check_finds_what_a_user_lacks():
    """The check above on lines written for it: a sibling folder, another project's spec and a
    machine directory outside the repository are found; the repository's own files, system paths
    and ROS names are not."""
    here = ROOT / 'docs' / 'interface.md'
    md, tops = {'interface.md', 'README.md'}, {'data'}
    assert outside_references(here, 'see ../../notes/SPEC.md', md, tops) == ['../../notes/SPEC.md', 'SPEC.md']
    assert outside_references(here, 'the spec in /data/specs/x.txt', md, tops) == ['/data/']
    assert outside_references(here, 'see [it](../README.md) and interface.md', md, tops) == []
    assert outside_references(here, 'ros2 topic echo /bug1/joint_states; ls /dev/pts/ /tmp/x/', md, tops) == []
    sibling = next((p for p in ROOT.parent.iterdir() if p.is_dir() and p != ROOT), None)
    if sibling is not None and ROOT.parts[1] not in SYSTEM_DIRS:   # a folder beside the repository
        assert outside_references(here, f'read {sibling}/notes.txt', md, tops) == [str(sibling)]
    assert outside_references(here, f'the code in {ROOT}/src/x.py', md, tops) == []


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r'[^\w\- ]', '', heading.strip().lower())
    return text.replace(' ', '-')


def anchors(md: Path) -> set[str]:
    return {slug(m) for m in re.findall(r'^#+ (.+)$', md.read_text(), re.M)}


def test_relative_links_of_the_docs_resolve():
    mds = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md')), *sorted(ROOT.glob('tigerbug_*/README.md'))]
    bad = []
    for md in mds:
        for target in re.findall(r'\]\(([^)\s]+)\)', md.read_text()):
            if re.match(r'[a-z]+:', target):
                continue                                  # http:, https:, mailto:
            path, _, anchor = target.partition('#')
            dest = (md.parent / path).resolve() if path else md
            if not dest.exists():
                bad.append(f'{md.relative_to(ROOT)}: {target} (no such file)')
            elif anchor and dest.suffix == '.md' and anchor not in anchors(dest):
                bad.append(f'{md.relative_to(ROOT)}: {target} (no such heading)')
    assert not bad, '\n'.join(bad)


@pytest.mark.parametrize('doc', ['interface.md', 'ssc32.md', 'model.md'])
def test_the_docs_exist_and_the_readme_points_at_them(doc):
    assert (ROOT / 'docs' / doc).is_file()
    assert f'(docs/{doc})' in (ROOT / 'README.md').read_text()
