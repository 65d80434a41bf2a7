"""How a process stops: the flag a signal sets, and the grace after which a stuck one ends."""
import signal
import subprocess
import sys
import textwrap
import time

# A stand-in for a node's main loop: it reads the stop flag (``--stuck``: it does not, as a
# node caught spinning inside its executor did), with a short grace.
SCRIPT = textwrap.dedent('''
    import sys, time
    from trms_common import lifetime
    lifetime.STOP_GRACE_S = 1.0
    stop = lifetime.StopRequest().install()
    print('ready', flush=True)
    while not stop or '--stuck' in sys.argv:
        time.sleep(0.001)
    sys.exit(0)
''')


def stopped(*args):
    p = subprocess.Popen([sys.executable, '-c', SCRIPT, *args], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == 'ready'
        t0 = time.monotonic()
        p.send_signal(signal.SIGTERM)
        code = p.wait(timeout=15)
        return code, time.monotonic() - t0, p.stderr.read()
    finally:
        if p.poll() is None:
            p.kill()


def test_a_stop_request_ends_the_loop_with_exit_code_zero():
    code, took, err = stopped()
    assert code == 0 and took < 1.0 and 'Traceback' not in err


def test_a_process_still_running_after_the_grace_writes_its_stacks_and_ends():
    code, took, err = stopped('--stuck')
    assert code == 1
    assert 1.0 <= took < 5.0
    assert 'most recent call first' in err and '<string>' in err     # where it was stuck


# A teardown that never returns, as Fast DDS's destruction of an entity was seen not to: the
# main thread blocked in C while it holds the GIL (ctypes.PyDLL keeps it), so no Python thread
# could end the process; the bound ends it with the run's code. ``cancel`` first: it goes on.
BOUND = textwrap.dedent('''
    import ctypes, sys, time
    from trms_common.lifetime import ExitBound
    bound = ExitBound(0.5, int(sys.argv[1]))
    if '--cancel' in sys.argv:
        bound.cancel()
        time.sleep(1.0)
        sys.exit(9)
    ctypes.PyDLL(None).sleep(20)
''')


def bounded(*args, script=BOUND):
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, '-c', script, *args], capture_output=True, text=True,
                       timeout=30)
    return p.returncode, time.monotonic() - t0, p.stderr


def test_a_teardown_blocked_with_the_gil_held_ends_with_the_runs_exit_code_at_the_bound():
    for code in (0, 3):
        got, took, err = bounded(str(code))
        assert got == code and 0.5 <= took < 5.0
        assert 'most recent call first' in err          # its stacks, for the log


def test_a_cancelled_bound_leaves_the_process_alone():
    got, took, _ = bounded('0', '--cancel')
    assert got == 9 and took >= 1.0


def test_a_bound_under_a_captured_stderr_still_ends_the_process():
    script = BOUND.replace('from trms_common.lifetime import ExitBound',
                           'import io\nsys.stderr = io.StringIO()\n'
                           'from trms_common.lifetime import ExitBound')
    got, took, _ = bounded('4', script=script)
    assert got == 4 and took < 5.0
