"""The process supervisor behind `tigerbug up`, with small stand-in children (plain Python scripts).

These are a test harness for the supervisor (output prefixes, restart with back-off, giving up,
staged Ctrl-C forwarding, escalation to SIGTERM); the real node graph is driven in
tigerbug_driver/test/test_driver_cli_up.py.
"""
import io
import os
import signal
import sys
import textwrap
import threading
import time

import pytest

from tigerbug.cli.supervisor import NodeSpec, StartError, Supervisor

NODE = textwrap.dedent('''
    import os, signal, sys, time
    name, log = sys.argv[1], sys.argv[2]
    mode = sys.argv[3] if len(sys.argv) > 3 else 'good'
    def note(what):
        with open(log, 'a') as f:
            f.write(f'{time.monotonic():.4f} {name} {what}\\n')
    def on_int(*_):
        note('SIGINT')
        time.sleep(0.2)          # a node's shutdown takes a moment
        note('exit')
        sys.exit(0)
    if mode == 'deaf':
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, lambda *_: (note('SIGTERM'), sys.exit(3)))
    else:
        signal.signal(signal.SIGINT, on_int)
    note('start')
    print(f'hello from {name} pid {os.getpid()}', flush=True)
    print(f'error line from {name}', file=sys.stderr, flush=True)
    if mode == 'crash-once' and not os.path.exists(log + '.crashed'):
        open(log + '.crashed', 'w').close()
        time.sleep(0.3)
        sys.exit(7)
    if mode == 'broken':
        sys.exit(1)
    while True:
        time.sleep(0.05)
''')


@pytest.fixture
def node_script(tmp_path):
    path = tmp_path / 'node.py'
    path.write_text(NODE)
    return path


def spec(node_script, log, name, mode='good', **kw):
    return NodeSpec(name, [sys.executable, str(node_script), name, str(log), mode], **kw)


def events(log):
    if not log.exists():
        return []
    return [line.split(maxsplit=2) for line in log.read_text().splitlines()]


def wait_until(predicate, timeout=20.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def run_until(sup, predicate, timeout=20.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = sup.poll()
        if predicate():
            return status
        time.sleep(0.05)
    raise AssertionError(f'condition not reached; output:\n{sup.out.getvalue()}')


def test_output_is_prefixed_with_the_node_name_and_sigint_stops_every_node_cleanly(node_script, tmp_path):
    log = tmp_path / 'log'
    out = io.StringIO()
    sup = Supervisor([spec(node_script, log, 'alpha'), spec(node_script, log, 'beta_node')], out=out)
    sup.start()
    assert wait_until(lambda: 'hello from beta_node' in out.getvalue() and 'error line from alpha' in out.getvalue())
    lines = out.getvalue().splitlines()
    assert any(line.startswith('[alpha]') and 'hello from alpha' in line for line in lines)
    assert any(line.startswith('[beta_node]') and 'error line from beta_node' in line for line in lines)
    assert sup.shutdown() == 0
    ev = events(log)
    for name in ('alpha', 'beta_node'):
        assert [e[2] for e in ev if e[1] == name] == ['start', 'SIGINT', 'exit']
    assert 'stopped cleanly' in out.getvalue()


def test_shutdown_goes_stage_by_stage(node_script, tmp_path):
    """Controllers stop before the driver, the driver before the virtual robot it writes to."""
    log = tmp_path / 'log'
    out = io.StringIO()
    sup = Supervisor([spec(node_script, log, 'robot', stage=3), spec(node_script, log, 'driver', stage=2),
                      spec(node_script, log, 'gait', stage=1), spec(node_script, log, 'teleop', stage=0)],
                     out=out)
    sup.start()
    assert wait_until(lambda: len([e for e in events(log) if e[2] == 'start']) == 4)
    assert sup.shutdown() == 0
    order = [(e[1], e[2]) for e in events(log) if e[2] in ('SIGINT', 'exit')]
    assert order == [('teleop', 'SIGINT'), ('teleop', 'exit'), ('gait', 'SIGINT'), ('gait', 'exit'),
                     ('driver', 'SIGINT'), ('driver', 'exit'), ('robot', 'SIGINT'), ('robot', 'exit')]


def test_a_crashed_node_is_restarted_with_backoff_and_the_supervisor_says_so(node_script, tmp_path):
    log = tmp_path / 'log'
    out = io.StringIO()
    sup = Supervisor([spec(node_script, log, 'flaky', 'crash-once'), spec(node_script, log, 'steady')],
                     out=out, backoff=(0.2, 0.4))
    sup.start()
    status = run_until(sup, lambda: 'restarted flaky' in out.getvalue())
    assert status is None
    text = out.getvalue()
    assert 'flaky exited (exit status 7)' in text and 'restarting in 0.2 s' in text
    assert wait_until(lambda: [e[2] for e in events(log) if e[1] == 'flaky'] == ['start', 'start'])
    assert [e[2] for e in events(log) if e[1] == 'steady'] == ['start']     # the others run on
    assert sup.shutdown() == 0


def test_a_node_killed_with_sigkill_is_restarted(node_script, tmp_path):
    log = tmp_path / 'log'
    out = io.StringIO()
    sup = Supervisor([spec(node_script, log, 'victim')], out=out, backoff=(0.1,))
    sup.start()
    first = sup.pids()['victim']
    assert wait_until(lambda: 'hello from victim' in out.getvalue())
    os.kill(first, signal.SIGKILL)
    run_until(sup, lambda: 'restarted victim' in out.getvalue())
    assert 'victim exited (killed by SIGKILL)' in out.getvalue()
    assert sup.pids()['victim'] not in (None, first)
    assert wait_until(lambda: out.getvalue().count('hello from victim') == 2)
    assert sup.shutdown() == 0


def test_a_node_that_keeps_failing_could_not_start_and_the_graph_stops_with_status_1(node_script, tmp_path):
    log = tmp_path / 'log'
    out = io.StringIO()
    sup = Supervisor([spec(node_script, log, 'ok'), spec(node_script, log, 'broken', 'broken')],
                     out=out, backoff=(0.05, 0.1), max_restarts=2)
    sup.start()
    status = run_until(sup, lambda: 'giving up' in out.getvalue())
    assert status == 1
    assert out.getvalue().count('restarted broken') == 2
    assert 'could not start' in out.getvalue()
    assert sup.shutdown() == 1                        # 'broken' did not end with status 0
    assert [e[2] for e in events(log) if e[1] == 'ok'] == ['start', 'SIGINT', 'exit']


def test_a_node_that_ignores_sigint_gets_sigterm_after_the_grace_period(node_script, tmp_path):
    log = tmp_path / 'log'
    out = io.StringIO()
    sup = Supervisor([spec(node_script, log, 'deaf', 'deaf')], out=out, grace=0.5)
    sup.start()
    assert wait_until(lambda: 'hello from deaf' in out.getvalue())
    assert sup.shutdown() == 1
    assert 'deaf still running 0.5 s after SIGINT; sending SIGTERM' in out.getvalue()
    assert [e[2] for e in events(log)] == ['start', 'SIGTERM']
    assert 'did not stop cleanly (exit status 3 after SIGTERM)' in out.getvalue()


def test_a_missing_executable_is_a_start_error(tmp_path):
    out = io.StringIO()
    sup = Supervisor([NodeSpec('ghost', [str(tmp_path / 'no-such-node')])], out=out)
    with pytest.raises(StartError):
        sup.start()
    assert 'cannot start ghost' in out.getvalue()


def test_run_forwards_sigterm_and_returns_0_when_all_nodes_stop_cleanly(node_script, tmp_path):
    """``run()`` in the main thread of a child process, stopped by a signal like from a terminal."""
    log = tmp_path / 'log'
    driver = tmp_path / 'drive.py'
    driver.write_text(textwrap.dedent(f'''
        import sys
        sys.path.insert(0, {str(os.path.dirname(os.path.dirname(__import__("tigerbug").__file__)))!r})
        from tigerbug.cli.supervisor import NodeSpec, Supervisor
        n = {str(node_script)!r}; log = {str(log)!r}
        specs = [NodeSpec(x, [sys.executable, n, x, log]) for x in ('one', 'two')]
        sys.exit(Supervisor(specs).run())
    '''))
    import subprocess
    proc = subprocess.Popen([sys.executable, str(driver)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    assert wait_until(lambda: len([e for e in events(log) if e[2] == 'start']) == 2)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(20) == 0
    reader.join(5)
    text = ''.join(lines)
    assert 'SIGTERM: stopping 2 nodes' in text and 'all 2 running nodes stopped cleanly' in text
    assert sorted(e[1] for e in events(log) if e[2] == 'exit') == ['one', 'two']


def test_foreground_node_owns_the_terminal_and_its_exit_stops_the_graph(node_script, tmp_path):
    """While the (teleop) foreground node runs, background output goes only to the log file;
    when it finishes, the graph is stopped and the status is the foreground node's."""
    log = tmp_path / 'log'
    ticker = NodeSpec('ticker', [sys.executable, '-u', '-c',
                                 'import time\nfor i in range(10**6):\n print("tick", i); time.sleep(0.05)'])
    fg = NodeSpec('fg', [sys.executable, '-c', 'import time; time.sleep(1.5)'], foreground=True, stage=0)
    out = io.StringIO()
    with open(tmp_path / 'nodes.log', 'w') as logfile:
        sup = Supervisor([spec(node_script, log, 'bg'), ticker, fg], out=out, log=logfile)
        sup.start()
        status = run_until(sup, lambda: 'fg finished' in out.getvalue(), timeout=30)
        assert status == 0
        time.sleep(0.5)                     # the ticker prints on the terminal again
        assert sup.shutdown() == 1          # the ticker dies of SIGINT (KeyboardInterrupt): not clean
    import re
    text = out.getvalue()
    before, after = text.split('fg finished')
    assert len(re.findall(r'tick \d+', before)) <= 3, before     # racing with the start/exit of fg only
    shown = [int(n) for n in re.findall(r'tick (\d+)', after)]
    assert shown and shown[0] >= 15, shown      # ~1.5 s of ticks at 20 per second went only to the log
    logged = (tmp_path / 'nodes.log').read_text()
    assert '[ticker]' in logged and 'tick 10' in logged and '[bg]' in logged and 'started fg' in logged
    assert "fg takes this terminal; the other nodes' output goes to" in text
