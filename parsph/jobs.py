"""Batch-system helpers for jobs/chain.sh: the next job of a chain asks for
what the current one was given.

Slurm does not hand a job the sbatch command line it came from, but
``scontrol show job -o`` reports the resources the job holds: tasks, nodes,
time limit, partition, account, QOS, memory, constraints, log paths. The next
job is submitted with all of those, so options given on the command line
survive the chain as well as the script header's. The one thing Slurm does
not report is ``--signal``: the lead of the warning is taken from
PARSPH_SIGNAL_LEAD, else from how early the warning actually came (when it
came close enough to the end to be the time limit's), else from the script's
own header; it is capped at half the time limit, so that every job of the
chain gets work done.

Use (from chain.sh):  scontrol show job -o ID | python -m parsph.jobs slurm-next ...
"""
from __future__ import annotations

import argparse
import math
import re
import shlex
import sys
from datetime import datetime
from pathlib import Path

#: a field of ``scontrol show job -o``: Key=value, values may hold spaces (paths)
_KEY = re.compile(r"(?:^|\s)([A-Za-z][A-Za-z0-9_:/]*)=")
_NULL = {"", "(null)", "N/A", "None", "0", "*"}
#: a warning that leaves more than this fraction of the time limit came by hand
#: (scancel --signal), not from the time limit
_TIME_WARNING_FRACTION = 0.5
#: s; a longer lead than the header's is recognised up to twice this
_LONGEST_LEAD = 600.0


def parse_scontrol(text: str) -> dict[str, str]:
    """The fields of one job in ``scontrol show job -o`` output."""
    text = text.strip()
    marks = list(_KEY.finditer(text))
    fields: dict[str, str] = {}
    for k, m in enumerate(marks):
        end = marks[k + 1].start() if k + 1 < len(marks) else len(text)
        fields.setdefault(m.group(1), text[m.end():end].strip())
    return fields


def slurm_seconds(spec: str) -> float:
    """Seconds of a Slurm duration: [D-]HH:MM:SS, MM:SS, or UNLIMITED (inf)."""
    if spec in ("UNLIMITED", "INFINITE", "Partition_Limit", ""):
        return math.inf
    days, _, rest = spec.rpartition("-")
    parts = [float(x) for x in rest.split(":")]
    while len(parts) < 3:
        parts.insert(0, 0.0)
    return (float(days or 0) * 24 + parts[0]) * 3600 + parts[1] * 60 + parts[2]


def header_signal_lead(script: Path) -> float | None:
    """The lead in seconds of the script header's ``#SBATCH --signal=...@N``."""
    try:
        lines = script.read_text(errors="replace").splitlines()
    except OSError:
        return None
    for line in lines:
        m = re.match(r"#SBATCH\s+--signal[= ]\S*?@(\d+)", line.strip())
        if m:
            return float(m.group(1))
    return None


def signal_lead(fields: dict[str, str], warned_at: float | None, given: float | None) -> int:
    """Seconds before the time limit at which the next job is warned."""
    limit = slurm_seconds(fields.get("TimeLimit", ""))
    header = header_signal_lead(Path(fields.get("Command", "")))
    lead = given
    if lead is None and warned_at is not None and "EndTime" in fields:
        try:
            left = datetime.fromisoformat(fields["EndTime"]).timestamp() - warned_at
        except ValueError:
            left = math.inf
        # a warning this close to the end came from the time limit; an earlier one
        # was sent by hand (scancel --signal) and says nothing about the lead
        if 0 < left < min(_TIME_WARNING_FRACTION * limit, 2 * max(header or 0, _LONGEST_LEAD)):
            lead = 10 * math.ceil(left / 10)  # the scheduler's checks come late, not early
    if lead is None:
        lead = header or 300.0
    if math.isfinite(limit):
        lead = min(lead, limit / 2)
    return max(int(lead), 1)


def _with_pattern(path: str, job_id: str) -> str:
    """A log path of this job back to its pattern (%j for the job ID)."""
    folder, _, name = path.rpartition("/")
    if not job_id or job_id not in name:
        return path
    head, _, tail = name.rpartition(job_id)  # the last one: %x-%j.log, slurm-%j.out
    return (folder + "/" if folder else "") + head + "%j" + tail


def _memory(fields: dict[str, str]) -> list[str]:
    if fields.get("MinMemoryCPU", "0") not in _NULL:
        return [f"--mem-per-cpu={fields['MinMemoryCPU']}"]
    if fields.get("MinMemoryNode", "0") not in _NULL:
        return [f"--mem={fields['MinMemoryNode']}"]
    return []


def _limit(fields: dict[str, str]) -> list[str]:
    limit = slurm_seconds(fields.get("TimeLimit", ""))
    if not math.isfinite(limit):
        return []
    return [f"--time={int(limit // 60)}:{int(limit % 60):02d}"]


def slurm_next(fields: dict[str, str], job_id: str, lead: int,
               export: str = "ALL") -> list[str]:
    """The sbatch arguments of the next job: this job's resources, its script."""
    f = fields
    args = [f"--job-name={f.get('JobName', 'parsph')}"]
    simple = (("NumTasks", "--ntasks"), ("NumNodes", "--nodes"), ("CPUs/Task", "--cpus-per-task"),
              ("Partition", "--partition"), ("Account", "--account"), ("QOS", "--qos"),
              ("Reservation", "--reservation"), ("Features", "--constraint"),
              ("Licenses", "--licenses"), ("ReqNodeList", "--nodelist"),
              ("ExcNodeList", "--exclude"), ("MailUser", "--mail-user"),
              ("MailType", "--mail-type"), ("WorkDir", "--chdir"))
    for key, opt in simple:
        value = f.get(key, "")
        # a job asked for by nodes alone reports one task: do not pin it to one
        if value not in _NULL and not (key == "NumTasks" and value == "1" and
                                       f.get("NumNodes") not in _NULL):
            args.append(f"{opt}={value}")
    per_node = f.get("NtasksPerN:B:S:C", "0").split(":")[0]
    if per_node not in _NULL:
        args.append(f"--ntasks-per-node={per_node}")
    gres = f.get("TresPerNode", "")
    if gres not in _NULL:
        args.append("--gres=" + re.sub(r"(^|,)gres[:/]", r"\1", gres))
    if f.get("OverSubscribe") == "NO":
        args.append("--exclusive")
    if f.get("Requeue") == "0":
        args.append("--no-requeue")
    args += _memory(f) + _limit(f)
    out, err = f.get("StdOut", ""), f.get("StdErr", "")
    if out:
        args.append("--output=" + _with_pattern(out, job_id))
    if err and err != out:
        args.append("--error=" + _with_pattern(err, job_id))
    args += ["--open-mode=append", f"--signal=B:USR1@{lead}",
             f"--export={export},PARSPH_SIGNAL_LEAD={lead}", f.get("Command", "")]
    return args


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parsph.jobs")
    sub = ap.add_subparsers(dest="command", required=True)
    nxt = sub.add_parser("slurm-next", help="print the sbatch arguments of the next job, "
                         "one per line, from `scontrol show job -o` on standard input")
    nxt.add_argument("--job-id", required=True)
    nxt.add_argument("--warned-at", type=float, default=None,
                     help="epoch seconds at which the warning signal arrived")
    nxt.add_argument("--lead", type=float, default=None, help="PARSPH_SIGNAL_LEAD, if set")
    nxt.add_argument("--shell", action="store_true", help="one shell-quoted line instead")
    args = ap.parse_args(argv)
    fields = parse_scontrol(sys.stdin.read())
    if not fields.get("Command") or not Path(fields["Command"]).is_file():
        print("parsph.jobs: Slurm does not say which script this job runs (submitted from "
              "standard input?): submit the file jobs/slurm.sh", file=sys.stderr)
        return 2
    lead = signal_lead(fields, args.warned_at, args.lead)
    out = slurm_next(fields, args.job_id, lead)
    print(shlex.join(out) if args.shell else "\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
