"""Process helpers shared by the node benchmarks (amcl_node_cpu.py, slam_node_cpu.py; found because
bench/, the running script's directory, is first on the path): a process's CPU seconds and peak
RSS from /proc, the python node inside a wrapper's process tree, and a roscore on its own port
with the processes started in it.

Needs ROS (rosgraph) only when a Graph is made, so that the scripts' --help works without it.
"""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import time

CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (all its threads) [s]."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def peak_rss(pid: int) -> float:
    """Peak resident set size (VmHWM) [MiB] of a process."""
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmHWM")


def python_child(pid: int, word: str) -> int:
    """The first python process in pid's tree (pid itself if it is one) with ``word`` in an
    argument, else pid: the node run under a wrapper (a profiler)."""
    key = word.encode()
    todo = [pid]
    while todo:
        p = todo.pop(0)
        try:
            with open(f"/proc/{p}/cmdline", "rb") as f:
                argv = f.read().split(b"\0")
            if argv and b"python" in os.path.basename(argv[0]) and any(key in a for a in argv):
                return p
            with open(f"/proc/{p}/task/{p}/children") as f:
                todo += [int(c) for c in f.read().split()]
        except OSError:
            continue
    return pid


def port_free(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) != 0


def wait_master(master, timeout: float = 30.0) -> None:
    """Wait until ``master`` (a rosgraph.Master) answers; SystemExit after ``timeout`` s."""
    deadline = time.time() + timeout
    while True:
        try:
            master.getPid()
            return
        except Exception:  # noqa: BLE001 (connection refused until it is up)
            if time.time() > deadline:
                raise SystemExit("roscore did not come up")
            time.sleep(0.2)


class Graph:
    """A roscore on its own port and the processes started in it (ended by pid).

    ``env``: the processes' environment (default os.environ), ROS_MASTER_URI set to the port's;
    their output goes to ``log`` (an open file or subprocess.DEVNULL) if given, else to one file
    per process in ``log_dir``; ``caller``: the caller id of ``master`` (a rosgraph.Master).
    """

    def __init__(self, port: int, log_dir: str = None, env: dict = None, log=None,
                 caller: str = "/node_proc") -> None:
        self.uri = f"http://localhost:{port}"
        self.env = dict(os.environ if env is None else env, ROS_MASTER_URI=self.uri)
        self.log_dir = log_dir
        self.log = log
        self.procs = []
        if not port_free(port):
            raise SystemExit(f"port {port} is in use: pick another --port")
        self.core = self.start("roscore", ["roscore", "-p", str(port)])
        try:
            import rosgraph
            self.master = rosgraph.Master(caller, master_uri=self.uri)
            wait_master(self.master)
        except BaseException:
            self.close()      # not a roscore left behind
            raise

    def start(self, name: str, argv, env=None) -> subprocess.Popen:
        log = self.log if self.log is not None else open(os.path.join(self.log_dir, f"{name}.log"), "w")
        proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=env or self.env,
                                start_new_session=True)
        proc.log_path = getattr(log, "name", None)
        self.procs.append(proc)
        return proc

    def stop(self, proc: subprocess.Popen, timeout: float = 10.0) -> None:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()

    def close(self) -> None:
        for proc in reversed(self.procs):
            self.stop(proc)
