"""CPU per node of a graph run, from /proc: user + system time over the stepping, in cores.

``NodeCpu`` records the pid of every process the launcher starts after it (this module wraps
``NodeProcess.start`` once), samples them from a thread while the graph runs, and reports each
process's cores (a node's, or a container's) between a first sample (after start-up) and the
last one; and the CPU time the hypervisor took from this virtual machine over the same span
(``steal`` in /proc/stat, in cores: what no process here could use).
"""
import os
import threading
import time

from trms_bringup import processes

_started = []                       # (name, pid) of every process started, in order
_start = processes.NodeProcess.start


def _remembered_start(proc):
    out = _start(proc)
    _started.append((proc.name, proc.pid))
    return out


processes.NodeProcess.start = _remembered_start


def cpu_seconds(pid: int) -> float:
    try:
        fields = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def children(pid: int) -> list:
    """The pids of ``pid``'s child processes (any thread's)."""
    out = []
    try:
        for tid in os.listdir(f'/proc/{pid}/task'):
            with open(f'/proc/{pid}/task/{tid}/children') as f:
                out += [int(c) for c in f.read().split()]
    except OSError:
        pass
    return out


def comm(pid: int) -> str:
    """What ``pid`` runs: its command line's module (``-m NAME``), else its command name."""
    try:
        args = open(f'/proc/{pid}/cmdline', 'rb').read().split(b'\0')
        if b'-m' in args:
            return args[args.index(b'-m') + 1].decode().rsplit('.', 1)[-1]
        return open(f'/proc/{pid}/comm').read().strip()
    except (OSError, IndexError):
        return str(pid)


def stolen_seconds() -> float:
    """CPU seconds stolen from this machine (all cores) since boot; 0 where not reported."""
    try:
        with open('/proc/stat') as f:
            fields = f.readline().split()
    except OSError:
        return 0.0
    return int(fields[8]) / os.sysconf('SC_CLK_TCK') if len(fields) > 8 else 0.0


class NodeCpu:
    def __init__(self, settle_s: float = 3.0, every_s: float = 0.5):
        self.samples = {'launcher': [os.getpid(), None, None]}
        self.steal = [None, None]
        self.first = len(_started)
        self.settle_s, self.every_s = settle_s, every_s
        self._stop = threading.Event()
        threading.Thread(target=self._sample, daemon=True).start()

    def _sample(self):
        if self._stop.wait(self.settle_s):
            return
        for name, pid in _started[self.first:]:
            self.samples[name] = [pid, None, None]
            for child in children(pid):     # a node's helper process (the live view's server)
                self.samples[f'{name}/{comm(child)}'] = [child, None, None]
        for v in list(self.samples.values()):
            v[1] = (time.monotonic(), cpu_seconds(v[0]))
        self.steal[0] = (time.monotonic(), stolen_seconds())
        while not self._stop.wait(self.every_s):
            for v in list(self.samples.values()):
                c = cpu_seconds(v[0])
                if c:
                    v[2] = (time.monotonic(), c)
            self.steal[1] = (time.monotonic(), stolen_seconds())

    def stop(self) -> dict:
        """Cores per node, and their total under 'total'."""
        self._stop.set()
        cpu = {name: round((v[2][1] - v[1][1]) / (v[2][0] - v[1][0]), 3)
               for name, v in self.samples.items() if v[1] and v[2] and v[2][0] > v[1][0]}
        cpu['total'] = round(sum(cpu.values()), 3)
        return cpu

    def stolen_cores(self) -> float | None:
        """Cores the hypervisor took over the span (after :meth:`stop`)."""
        a, b = self.steal
        return round((b[1] - a[1]) / (b[0] - a[0]), 3) if a and b and b[0] > a[0] else None
