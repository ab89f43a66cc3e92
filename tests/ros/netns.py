"""Two test "hosts" on this machine: network namespaces joined by a veth pair (root only).

Each namespace has its loopback up, one end of the veth pair with a private address and a
multicast route on it, so DDS discovery (UDP multicast, ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``)
works between them and nowhere else. Names carry the creating process's pid; :func:`clean_stale`
removes what a crashed earlier run of a test with the same prefix left behind (namespaces whose
pid is gone, with every process still inside them). :class:`TwoHosts` deletes its namespaces
and the processes it started on exit, whatever happened.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

PREFIX = "gtfdi2h"
SUBNET = "10.213.77"  # /24 inside the namespaces only; never routed on the host

#: what both sides need to talk over the veth pair: discovery beyond localhost, and UDP only,
#: so no data goes through shared memory as it would between two processes of one host
DDS_ENV = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check)


def namespaces() -> list[str]:
    """Names of the network namespaces on this machine."""
    out = _ip("-j", "netns", "list", check=False).stdout.strip()
    return [n["name"] for n in json.loads(out)] if out else []


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def delete_namespace(name: str) -> None:
    """Kill every process left in namespace ``name``, then delete it (and its veth end)."""
    pids = _ip("netns", "pids", name, check=False).stdout.split()
    for pid in pids:
        try:
            os.kill(int(pid), signal.SIGKILL)
        except (ProcessLookupError, ValueError):
            pass
    deadline = time.monotonic() + 5
    while pids and time.monotonic() < deadline:
        pids = _ip("netns", "pids", name, check=False).stdout.split()
        time.sleep(0.05)
    _ip("netns", "del", name, check=False)


def clean_stale(prefix: str = PREFIX) -> list[str]:
    """Delete the namespaces ``<prefix>-<pid>-*`` whose pid no longer runs; their names."""
    gone = []
    for name in namespaces():
        parts = name.split("-")
        if len(parts) == 3 and parts[0] == prefix and parts[1].isdigit() \
                and not _pid_alive(int(parts[1])):
            delete_namespace(name)
            gone.append(name)
    out = _ip("-j", "link", "show", "type", "veth", check=False).stdout.strip()
    for link in json.loads(out) if out else []:  # a veth end never moved into its namespace
        tag = link["ifname"][len("g2h"):-1]
        if link["ifname"].startswith("g2h") and tag.isdigit() and not _pid_alive(int(tag)):
            _ip("link", "del", link["ifname"], check=False)
            gone.append(link["ifname"])
    return gone


class TwoHosts:
    """Namespaces ``<prefix>-<pid>-a`` / ``-b`` joined by veth ``g2h<pid>a`` / ``g2h<pid>b``
    (addresses ``SUBNET.1`` / ``SUBNET.2``); :meth:`start` runs a command inside one of them.
    """

    def __init__(self, prefix: str = PREFIX, log_dir: str | Path = ".") -> None:
        tag = str(os.getpid())
        self.names = {side: f"{prefix}-{tag}-{side}" for side in "ab"}
        self.links = {side: f"g2h{tag}{side}" for side in "ab"}
        self.address = {"a": f"{SUBNET}.1", "b": f"{SUBNET}.2"}
        self.log_dir = Path(log_dir)
        self.procs: list[tuple[str, subprocess.Popen, Path]] = []

    def __enter__(self) -> TwoHosts:
        try:
            self._create()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _create(self) -> None:
        a, b = self.links["a"], self.links["b"]
        for side in "ab":
            _ip("netns", "add", self.names[side])
        _ip("link", "add", a, "type", "veth", "peer", "name", b)
        for side in "ab":
            ns, link = self.names[side], self.links[side]
            _ip("link", "set", link, "netns", ns)
            _ip("-n", ns, "addr", "add", f"{self.address[side]}/24", "dev", link)
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "link", "set", link, "up", "multicast", "on")
            _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", link)

    def start(self, side: str, name: str, argv: list, env: dict[str, str]) -> subprocess.Popen:
        """Run ``argv`` in namespace ``side`` ("a" or "b") with ``env`` plus :data:`DDS_ENV`,
        in its own process group, output to ``<log_dir>/<name>.log``."""
        log = self.log_dir / f"{name}.log"
        with log.open("w") as fh:
            p = subprocess.Popen(["ip", "netns", "exec", self.names[side], *map(str, argv)],
                                 stdout=fh, stderr=subprocess.STDOUT, start_new_session=True,
                                 env={**env, **DDS_ENV})
        self.procs.append((name, p, log))
        return p

    def rx_bytes(self, side: str) -> int:
        """Bytes received so far on this side's veth end."""
        out = _ip("-j", "-s", "-n", self.names[side], "link", "show", "dev", self.links[side])
        return int(json.loads(out.stdout)[0]["stats64"]["rx"]["bytes"])

    def stop(self, p: subprocess.Popen, timeout: float = 10.0) -> int | None:
        """SIGINT to ``p``'s group, then SIGKILL after ``timeout`` s; its exit status."""
        for sig in (signal.SIGINT, signal.SIGKILL):
            if p.poll() is not None:
                break
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                break
            try:
                p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                continue
        return p.poll()

    def close(self) -> None:
        for _, p, _ in reversed(self.procs):
            self.stop(p, timeout=5.0)
        for side in "ab":
            if self.names[side] in namespaces():
                delete_namespace(self.names[side])
        _ip("link", "del", self.links["a"], check=False)  # only if it never left the host
