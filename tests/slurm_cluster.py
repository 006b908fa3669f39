"""A private single-node Slurm for the job-script tests: munged, slurmctld and
slurmd from Debian's packages, with their own key, config, spool, logs and
ports under one temporary folder, stopped by PID at the end.

Nothing outside that folder is touched: the daemons never read /etc/slurm or
/etc/munge, and clients find the cluster through SLURM_CONF in ``env``.
"""
from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

DAEMONS = ("munged", "slurmctld", "slurmd", "sbatch", "squeue", "scontrol", "scancel", "srun")
#: more CPUs than the machine has, so that the scenarios' 2-task jobs run side
#: by side (slurmd accepts the overstatement with config_overrides)
NODE_CPUS = 8


def unavailable() -> str | None:
    """Why a private Slurm cannot run here, or None."""
    if os.geteuid() != 0:
        return "the private Slurm runs its daemons as root"
    missing = [d for d in DAEMONS if shutil.which(d) is None]
    if missing:
        return "Slurm is not installed (" + ", ".join(missing) + "): tools/slurm_packages.sh"
    return None


def _free_ports(n: int) -> list[int]:
    socks = [socket.socket() for _ in range(n)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


class PrivateSlurm:
    """``with PrivateSlurm(folder) as slurm:`` submit with ``env=slurm.env``."""

    def __init__(self, folder: Path) -> None:
        self.dir = Path(folder)
        self.host = socket.gethostname()
        self.pids: list[int] = []
        self.env = dict(os.environ)

    # --- set-up -----------------------------------------------------------------
    def _write_config(self) -> Path:
        d = self.dir
        for sub in ("munge", "state", "spool", "log", "pmix"):
            (d / sub).mkdir(parents=True, exist_ok=True)
        os.chmod(d / "munge", 0o711)  # munged wants the socket's folder searchable
        key = d / "munge" / "munge.key"
        key.write_bytes(os.urandom(1024))
        os.chmod(key, 0o400)
        ctld_port, slurmd_port = _free_ports(2)
        sock = d / "munge" / "munge.socket"
        conf = d / "slurm.conf"
        conf.write_text(f"""\
ClusterName=parsphtest
SlurmctldHost={self.host}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmdPort={slurmd_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={sock}
StateSaveLocation={d / 'state'}
SlurmdSpoolDir={d / 'spool'}
SlurmctldPidFile={d / 'slurmctld.pid'}
SlurmdPidFile={d / 'slurmd.pid'}
SlurmctldLogFile={d / 'log' / 'slurmctld.log'}
SlurmdLogFile={d / 'log' / 'slurmd.log'}
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
MpiDefault=none
ReturnToService=2
KillWait=10
MinJobAge=600
InactiveLimit=0
SchedulerParameters=sched_min_interval=100000
NodeName={self.host} NodeAddr=127.0.0.1 CPUs={NODE_CPUS} State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
""")
        # PMIx's per-step folders default to /tmp/spmix_appdir_<uid>_<job>.<step>; a step
        # that is killed leaves its folder behind, and the next cluster's job of that
        # number then fails to start ("File exists")
        (d / "mpi.conf").write_text(f"PMIxCliTmpDirBase={d / 'pmix'}\n")
        self.env.update(SLURM_CONF=str(conf))
        for k in [k for k in self.env if k.startswith(("SLURM_", "SBATCH_", "SRUN_"))]:
            if k != "SLURM_CONF":
                del self.env[k]
        return conf

    def _start(self, argv: list[str], pidfile: Path) -> None:
        subprocess.run(argv, check=True, env=self.env, cwd=self.dir, capture_output=True,
                       timeout=60)
        for _ in range(100):
            if pidfile.exists() and pidfile.read_text().strip():
                self.pids.append(int(pidfile.read_text().split()[0]))
                return
            time.sleep(0.1)
        raise RuntimeError(f"{argv[0]} wrote no PID file: see {self.dir / 'log'}")

    def start(self) -> "PrivateSlurm":
        conf = self._write_config()
        m = self.dir / "munge"
        self._start(["munged", "--force", f"--socket={m / 'munge.socket'}",
                     f"--key-file={m / 'munge.key'}", f"--pid-file={m / 'munged.pid'}",
                     f"--log-file={self.dir / 'log' / 'munged.log'}",
                     f"--seed-file={m / 'munged.seed'}"], m / "munged.pid")
        self._start(["slurmctld", "-f", str(conf)], self.dir / "slurmctld.pid")
        self._start(["slurmd", "-f", str(conf)], self.dir / "slurmd.pid")
        self.wait_node_idle()
        return self

    def wait_node_idle(self, timeout: float = 60.0) -> None:
        t0 = time.monotonic()
        state = ""
        while time.monotonic() - t0 < timeout:
            r = subprocess.run(["sinfo", "-h", "-N", "-o", "%T"], env=self.env,
                               capture_output=True, text=True)
            state = r.stdout.strip()
            if state.startswith("idle"):
                return
            time.sleep(0.5)
        raise RuntimeError(f"the private Slurm node is '{state}', not idle: "
                           f"see {self.dir / 'log'}")

    def stop(self) -> None:
        """Cancel every job, stop the daemons, then end whatever a job left running."""
        if self.pids:
            self.run("scancel", "--full", *self.run("squeue", "-h", "-o", "%i").stdout.split())
            t0 = time.monotonic()
            while self.run("squeue", "-h").stdout.strip() and time.monotonic() - t0 < 30:
                time.sleep(0.5)
        self._stop_daemons()
        self._kill_leftovers()

    def _kill_leftovers(self) -> None:
        """Job steps outlive slurmd: end every process started with this cluster's SLURM_CONF."""
        mark = f"SLURM_CONF={self.env.get('SLURM_CONF', '')}".encode()
        for proc in Path("/proc").iterdir():
            if not proc.name.isdigit() or int(proc.name) == os.getpid():
                continue
            try:
                found = mark in (proc / "environ").read_bytes().split(b"\0")
            except OSError:
                continue
            if found:
                try:
                    os.kill(int(proc.name), signal.SIGKILL)
                except ProcessLookupError:
                    pass

    def _stop_daemons(self) -> None:
        for pid in reversed(self.pids):
            try:
                os.kill(pid, signal.SIGTERM)
            except ProcessLookupError:
                continue
            for _ in range(100):
                try:
                    os.kill(pid, 0)
                except ProcessLookupError:
                    break
                time.sleep(0.1)
            else:
                os.kill(pid, signal.SIGKILL)
        self.pids.clear()

    def __enter__(self) -> "PrivateSlurm":
        try:
            return self.start()
        except BaseException:
            self.stop()
            raise

    def __exit__(self, *exc) -> None:
        self.stop()

    # --- use ------------------------------------------------------------------------
    def run(self, *argv: str, **kw) -> subprocess.CompletedProcess:
        kw.setdefault("env", self.env)
        return subprocess.run(list(argv), capture_output=True, text=True, timeout=60, **kw)

    def jobs(self, name: str) -> list[str]:
        """IDs of the queued or running jobs called ``name``."""
        r = self.run("squeue", "-h", "-n", name, "-o", "%i")
        return r.stdout.split()

    def log_tail(self, n: int = 40) -> str:
        out = []
        for f in sorted((self.dir / "log").glob("*.log")):
            lines = f.read_text(errors="replace").splitlines()[-n:]
            out.append(f"--- {f.name}\n" + "\n".join(lines))
        return "\n".join(out)
