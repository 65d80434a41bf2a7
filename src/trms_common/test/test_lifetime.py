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
