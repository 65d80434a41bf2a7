"""Test infrastructure: two hosts on one machine, two network namespaces joined by a veth pair.

The two-host test and ``bench/loop_latency.py --hosts 2`` run the rig side of a graph in one
namespace and the control side in the other (``trms run --part rig|control --peer ADDR``), so
that every message between them crosses a network link, as between a rig PC and a lab PC. Only
the addresses given to the pair, inside the two namespaces, are used; nothing outside them is
touched. Needs root (``CAP_NET_ADMIN``) and the ``ip`` command.
"""
from __future__ import annotations

import os
import shutil
import subprocess
from contextlib import contextmanager
from dataclasses import dataclass


class HostsUnavailable(RuntimeError):
    """Network namespaces cannot be made here (not root, no ``ip``)."""


@dataclass(frozen=True)
class Host:
    """One of two emulated hosts: its network namespace, its address and its end of the link."""
    netns: str              # the network namespace
    addr: str               # its address on the link
    device: str             # its end of the veth pair

    def command(self, argv: list) -> list:
        """``argv`` run inside this host's namespace."""
        return ['ip', 'netns', 'exec', self.netns] + list(argv)


def _ip(*args: str) -> None:
    p = subprocess.run(['ip', *args], capture_output=True, text=True, timeout=10)
    if p.returncode != 0:
        raise HostsUnavailable(f'ip {" ".join(args)}: {p.stderr.strip() or p.returncode}')


def available() -> str | None:
    """None if two hosts can be made here, else why not."""
    if shutil.which('ip') is None:
        return 'no ip command (iproute2)'
    if os.geteuid() != 0:
        return 'network namespaces need root'
    return None


@contextmanager
def two_hosts(tag: str | None = None):
    """Yield (rig, control) :class:`Host` s, joined by a veth pair on their own /24; both
    namespaces (and so the pair) are deleted on exit."""
    why = available()
    if why:
        raise HostsUnavailable(why)
    tag = tag or str(os.getpid() % 100000)
    octet = 16 + os.getpid() % 200          # a /24 of 10.250.0.0/16 per test process
    rig = Host(f'trms{tag}rig', f'10.250.{octet}.1', f'trms{tag}r')
    control = Host(f'trms{tag}ctl', f'10.250.{octet}.2', f'trms{tag}c')
    made = []
    try:
        for h in (rig, control):
            _ip('netns', 'add', h.netns)
            made.append(h.netns)
        _ip('link', 'add', rig.device, 'type', 'veth', 'peer', 'name', control.device)
        for h in (rig, control):
            _ip('link', 'set', h.device, 'netns', h.netns)
            _ip('-n', h.netns, 'addr', 'add', f'{h.addr}/24', 'dev', h.device)
            _ip('-n', h.netns, 'link', 'set', h.device, 'up')
            _ip('-n', h.netns, 'link', 'set', 'lo', 'up')
            # DDS discovery's multicast goes over the link too
            _ip('-n', h.netns, 'route', 'add', '224.0.0.0/4', 'dev', h.device)
        yield rig, control
    finally:
        for ns in made:
            subprocess.run(['ip', 'netns', 'del', ns], capture_output=True, timeout=10)


def link_bytes(host: Host) -> int:
    """Bytes sent and received by ``host`` on the link so far."""
    total = 0
    for d in ('rx_bytes', 'tx_bytes'):
        p = subprocess.run(host.command(['cat', f'/sys/class/net/{host.device}/statistics/{d}']),
                           capture_output=True, text=True, timeout=10)
        total += int(p.stdout.strip() or 0)
    return total


def communicate(procs: list, timeout: float) -> list:
    """Each process's output once it has ended (in order, ``timeout`` each); whatever is still
    running after that (or after an error) is killed."""
    try:
        return [p.communicate(timeout=timeout)[0] for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
