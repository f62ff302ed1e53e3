"""Lock-step timing of two versions of the engine: old against new, in one run, in turns.

    python benchmarks/lockstep.py [--old REV] [--new REV|worktree] [--cases tray-1k,tray-32k]
                                  [--threads 1,2] [--periods 2] [--pieces 20]

Each version runs in its own worker process (its own ``PYTHONPATH``: ``git archive REV src``
unpacked into a temporary folder, or this working tree for ``worktree``). For each case the
old version builds, settles and warms the bed (``bench.warm_bed``: five periods, past the
transient) and saves its state; both workers load that state, so they step the same seeds
through the same phases of the vibration. Then they take turns: a piece of a period (one
``--pieces``-th) by one, the same piece by the other, the first of each pair alternating,
for ``--periods`` whole periods. Only one worker runs at a time, so they never compete for
the cores, and a slow spell of this shared machine falls on both. Printed per case and
thread count: the seconds of each, the ratio new/old over everything and per period, and
whether the two ended on the same bits (positions, velocities and every contact spring).

This is the harness behind every "lock-step" figure quoted in ``docs/performance.md`` and
``docs/decisions.md``; its numbers are timings, so they belong there, never in tests.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------------------------- worker
def _worker() -> None:  # pragma: no cover - runs in a subprocess
    """Read one JSON command per line from stdin, answer one JSON line on stdout."""
    import numba
    import numpy as np

    try:
        from vibroseed.studies.bench import warm_bed  # 0.2 and later
    except ImportError:
        from vibroseed.bench import warm_bed  # 0.1
    from vibroseed.engine import Engine

    eng = None
    for line in sys.stdin:
        cmd = json.loads(line)
        op = cmd["op"]
        if op == "warm":
            n, st, period = warm_bed(cmd["case"], log=lambda m: None)
            np.savez(cmd["path"], **{k: np.asarray(v) for k, v in st.items()})
            reply = {"seeds": n, "period": period}
        elif op == "load":
            numba.set_num_threads(cmd["threads"])
            with np.load(cmd["path"]) as f:
                st = {k: (f[k].item() if f[k].ndim == 0 else f[k]) for k in f.files}
            eng = Engine.from_state(st)
            eng.run(cmd["steps"])  # compiled for this thread count, and a piece of warm-up
            reply = {}
        elif op == "run":
            t0 = time.perf_counter()
            eng.run(cmd["steps"])
            reply = {"seconds": time.perf_counter() - t0}
        elif op == "digest":
            h = hashlib.sha256()
            for a in (eng.pos, eng.vel, eng.omega, eng.contact, eng.wall_xi):
                h.update(np.ascontiguousarray(a).tobytes())
            reply = {"digest": h.hexdigest()}
        else:
            reply = {"error": f"unknown op {op}"}
        print(json.dumps(reply), flush=True)


class Worker:
    """One version of vibroseed in a subprocess, driven line by line."""

    def __init__(self, label: str, src: Path):
        env = dict(os.environ, PYTHONPATH=str(src))
        self.label = label
        self.proc = subprocess.Popen(
            [sys.executable, __file__, "--worker"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env
        )

    def ask(self, **cmd) -> dict:
        self.proc.stdin.write(json.dumps(cmd) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the {self.label} worker stopped (see its messages above)")
        reply = json.loads(line)
        if "error" in reply:
            raise RuntimeError(f"{self.label} worker: {reply['error']}")
        return reply

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def _tree(rev: str, into: Path) -> Path:
    """The ``src`` folder of revision ``rev`` (``worktree``: this working tree's)."""
    if rev == "worktree":
        return REPO / "src"
    archive = into / f"{rev.replace('/', '_')}.tar"
    subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", "-o", str(archive), rev, "src"], check=True)
    dest = into / rev.replace("/", "_")
    with tarfile.open(archive) as tar:
        tar.extractall(dest, filter="data")
    return dest / "src"


def lockstep(old: Worker, new: Worker, state: Path, period: int, threads: int, periods: int, pieces: int) -> dict:
    """Time ``periods`` periods of both workers in alternating pieces; returns the sums and ratios."""
    piece = max(1, period // pieces)
    for w in (old, new):
        w.ask(op="load", path=str(state), threads=threads, steps=piece)
    t_old = [0.0] * periods
    t_new = [0.0] * periods
    k = 0
    for p in range(periods):
        for _ in range(pieces):
            order = (old, new) if k % 2 == 0 else (new, old)
            for w in order:
                dt = w.ask(op="run", steps=piece)["seconds"]
                (t_old if w is old else t_new)[p] += dt
            k += 1
    same = old.ask(op="digest")["digest"] == new.ask(op="digest")["digest"]
    return {
        "old_s": sum(t_old),
        "new_s": sum(t_new),
        "ratio": sum(t_new) / sum(t_old),
        "per_period": [b / a for a, b in zip(t_old, t_new)],
        "same_bits": same,
        "steps": periods * pieces * piece,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", default="HEAD", help="git revision of the old version (default HEAD)")
    ap.add_argument("--new", default="worktree", help="git revision of the new version, or 'worktree' (default)")
    ap.add_argument("--cases", default="tray-1k,tray-32k")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--periods", type=int, default=2, help="vibration periods timed per case and thread count")
    ap.add_argument("--pieces", type=int, default=20, help="turns per period")
    ap.add_argument("--json", type=Path, help="also write the results to this JSON file")
    a = ap.parse_args(argv)
    threads = [int(t) for t in a.threads.split(",")]
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        old = Worker(f"old ({a.old})", _tree(a.old, tmp))
        new = Worker(f"new ({a.new})", _tree(a.new, tmp))
        try:
            print(f"{'case':9s} {'threads':>7s} {'old s':>8s} {'new s':>8s} {'new/old':>8s}  per period   same bits")
            for case in a.cases.split(","):
                state = tmp / f"{case}.npz"
                info = old.ask(op="warm", case=case, path=str(state))
                for th in threads:
                    r = lockstep(old, new, state, info["period"], th, a.periods, a.pieces)
                    r.update(case=case, seeds=info["seeds"], threads=th)
                    results.append(r)
                    per = " ".join(f"{x:.3f}" for x in r["per_period"])
                    print(
                        f"{case:9s} {th:7d} {r['old_s']:8.2f} {r['new_s']:8.2f} {r['ratio']:8.3f}  {per:11s}"
                        f"  {'yes' if r['same_bits'] else 'NO'}",
                        flush=True,
                    )
        finally:
            old.close()
            new.close()
    if a.json:
        a.json.write_text(json.dumps({"old": a.old, "new": a.new, "results": results}, indent=2))
    return 0 if all(r["same_bits"] for r in results) else 1


if __name__ == "__main__":
    if "--worker" in sys.argv:
        _worker()
    else:
        sys.exit(main())
