"""CPU per node of a graph run, from /proc: user + system time over the stepping, in cores.

``NodeCpu`` records the pid of every process the launcher starts (it wraps ``Graph.add`` and
``Graph.add_process``), samples them from a thread while the graph runs, and reports each
node's cores between a first sample (after start-up) and the last one.
"""
import os
import threading
import time

from trms_bringup import graph_launch


def cpu_seconds(pid: int) -> float:
    try:
        fields = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class NodeCpu:
    def __init__(self, settle_s: float = 3.0, every_s: float = 0.5):
        self.samples = {'launcher': [os.getpid(), None, None]}
        self.settle_s, self.every_s = settle_s, every_s
        self._stop = threading.Event()
        graph_launch.Graph.add = self._remember(graph_launch.Graph.add)
        graph_launch.Graph.add_process = self._remember(graph_launch.Graph.add_process)
        threading.Thread(target=self._sample, daemon=True).start()

    def _remember(self, orig):
        def add(graph, name, *a, **kw):
            proc = orig(graph, name, *a, **kw)
            self.samples[name] = [proc.pid, None, None]
            return proc
        return add

    def _sample(self):
        if self._stop.wait(self.settle_s):
            return
        for v in list(self.samples.values()):
            v[1] = (time.monotonic(), cpu_seconds(v[0]))
        while not self._stop.wait(self.every_s):
            for v in list(self.samples.values()):
                c = cpu_seconds(v[0])
                if c:
                    v[2] = (time.monotonic(), c)

    def stop(self) -> dict:
        """Cores per node, and their total under 'total'."""
        self._stop.set()
        cpu = {name: round((v[2][1] - v[1][1]) / (v[2][0] - v[1][0]), 3)
               for name, v in self.samples.items() if v[1] and v[2] and v[2][0] > v[1][0]}
        cpu['total'] = round(sum(cpu.values()), 3)
        return cpu
