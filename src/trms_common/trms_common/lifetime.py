"""How a TRMS process stops (no ROS): on a signal, and when the process that started it dies.

- :class:`StopRequest` turns SIGINT and SIGTERM into a flag that a loop reads, so that a stop
  always takes the same orderly path and ends with exit code 0; a process still there
  ``STOP_GRACE_S`` later writes its threads' stacks and exits 1.
- :func:`die_with_parent` asks the kernel to send SIGTERM when the launcher dies, whatever
  killed it (``kill -9`` included), so that no node outlives its run.
- :class:`ExitBound` ends the process with a given exit code if it is still there some time
  later, from a thread that needs neither the GIL nor the main thread: the bound on a stop
  (the grace above) and on a middleware teardown that does not return, once the process's
  work is done (``trms_common.ros_entry``).
"""
from __future__ import annotations

import ctypes
import faulthandler
import os
import signal
import sys

PARENT_PID_VAR = 'TRMS_PARENT_PID'    # set by the launcher for the processes it starts
PR_SET_PDEATHSIG = 1                   # from <linux/prctl.h>
# An orderly stop takes a node 0.3-1.5 s (the recorder drains for 1 s at most). The launcher
# kills a node sooner (trms_bringup.processes); this bounds a stop by hand (a shell's kill,
# Ctrl-C on ros2 run).
STOP_GRACE_S = 10.0
SIGEV_THREAD = 2                       # from <signal.h>
CLOCK_MONOTONIC = 1                    # from <time.h>


class StopRequest:
    """SIGINT/SIGTERM as a flag that the spin loop reads, instead of rclpy's signal handler.

    rclpy's handler shuts the context down from its own thread, which races the node's
    ``finally: try_shutdown()`` ("rcl_shutdown already called") and turned a plain stop into
    exit code 1. Here a signal only sets the flag; the main thread stops spinning, drains if the
    node asks for it, destroys the node and shuts rclpy down, in that order, every time.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.signum = None
        self._saved = {}
        self._grace = None

    def __bool__(self) -> bool:
        return self.signum is not None

    def _handle(self, signum, frame) -> None:
        if self.signum is None:
            # A process that has not ended STOP_GRACE_S after the request (a node caught in
            # an event storm inside the executor was seen spinning on after SIGTERM) writes
            # every thread's stack to its log and exits 1, from a thread that needs neither
            # the GIL nor the main thread: nothing outlives a stop.
            self._grace = ExitBound(STOP_GRACE_S, 1)
        self.signum = signum

    def install(self) -> 'StopRequest':
        """Install the handlers of SIGINT and SIGTERM (the old ones kept for :meth:`restore`);
        itself."""
        for sig in self.SIGNALS:
            self._saved[sig] = signal.signal(sig, self._handle)
        return self

    def restore(self) -> None:
        """The previous handlers back; an orderly stop has ended, so the grace no longer runs
        (a test process that ran a node in it goes on)."""
        if self._grace is not None:
            self._grace.cancel()
            self._grace = None
        for sig, handler in self._saved.items():
            signal.signal(sig, handler)
        self._saved.clear()


def die_with_parent(parent: int | None = None) -> bool:
    """Ask the kernel for SIGTERM when the process that started this one dies.

    The launcher names itself in ``$TRMS_PARENT_PID`` (or the caller gives ``parent``, as a
    worker pool's initializer does); without either (``ros2 run``, a shell) this does
    nothing. Returns False when that parent is already gone (it died before the request could
    be made): the caller should stop at once.
    """
    want = str(parent) if parent is not None else os.environ.get(PARENT_PID_VAR)
    if not want or not sys.platform.startswith('linux'):
        return True
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    except (OSError, AttributeError):
        pass
    return str(os.getppid()) == want


class _Sigval(ctypes.Union):
    _fields_ = [('sival_int', ctypes.c_int), ('sival_ptr', ctypes.c_void_p)]


class _Sigevent(ctypes.Structure):
    """glibc's ``struct sigevent`` (64 bytes) with its SIGEV_THREAD members."""
    _fields_ = [('sigev_value', _Sigval), ('sigev_signo', ctypes.c_int),
                ('sigev_notify', ctypes.c_int), ('sigev_notify_function', ctypes.c_void_p),
                ('sigev_notify_attributes', ctypes.c_void_p), ('_pad', ctypes.c_int * 8)]


class _Timespec(ctypes.Structure):
    _fields_ = [('tv_sec', ctypes.c_long), ('tv_nsec', ctypes.c_long)]


class _Itimerspec(ctypes.Structure):
    _fields_ = [('it_interval', _Timespec), ('it_value', _Timespec)]


class ExitBound:
    """``_exit(code)`` in ``seconds`` unless cancelled, with every thread's Python stack
    written to stderr just before. The stacks come from faulthandler's one timer: a bound
    armed while another runs takes it over, and the other then exits without them.

    A POSIX timer whose expiry starts a thread that calls the C library's ``_exit`` with the
    code as its argument (SIGEV_THREAD): no Python runs at expiry, so a main thread blocked in
    C++ while holding the GIL (a Fast DDS entity's destruction that never returns) cannot hold
    it up, which a Python thread could not promise. Without POSIX timers (not Linux), the
    bound is faulthandler's, which exits with code 1.
    """

    def __init__(self, seconds: float, code: int):
        self._timer = None
        self._libc = None
        try:
            faulthandler.dump_traceback_later(seconds, exit=False)
        except (AttributeError, OSError, ValueError):
            pass        # a stderr without a file descriptor (captured): the exit still comes
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.timer_create.argtypes = [ctypes.c_int, ctypes.POINTER(_Sigevent),
                                          ctypes.POINTER(ctypes.c_void_p)]
            libc.timer_settime.argtypes = [ctypes.c_void_p, ctypes.c_int,
                                           ctypes.POINTER(_Itimerspec), ctypes.c_void_p]
            libc.timer_delete.argtypes = [ctypes.c_void_p]
            ev = _Sigevent(sigev_notify=SIGEV_THREAD,
                           sigev_notify_function=ctypes.cast(libc._exit, ctypes.c_void_p))
            ev.sigev_value.sival_int = int(code) & 0xff
            timer = ctypes.c_void_p()
            if libc.timer_create(CLOCK_MONOTONIC, ctypes.byref(ev), ctypes.byref(timer)):
                raise OSError(ctypes.get_errno(), 'timer_create')
            # A moment after the stacks, so that faulthandler has written them.
            at = seconds + 0.05
            spec = _Itimerspec(it_value=_Timespec(int(at), int((at % 1.0) * 1e9)))
            if libc.timer_settime(timer, 0, ctypes.byref(spec), None):
                libc.timer_delete(timer)
                raise OSError(ctypes.get_errno(), 'timer_settime')
            self._timer, self._libc = timer, libc
        except (OSError, AttributeError):
            try:
                faulthandler.dump_traceback_later(seconds, exit=True)
            except (AttributeError, OSError, ValueError):
                pass

    def cancel(self) -> None:
        """The process ended in time: cancel the bound."""
        faulthandler.cancel_dump_traceback_later()
        if self._timer is not None:
            self._libc.timer_delete(self._timer)
            self._timer = None
